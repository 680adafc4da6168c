"""Bad inputs of the command line: each row is a command a user could type,
run with ``CONTEXT_DISCOVERY_DEBUG=1`` so the exception itself comes out
(without it the same message is printed as one line with exit status 2)."""

from __future__ import annotations

import functools
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest

import context_discovery as cd
from context_discovery.cli import commands, main
from context_discovery.errors import CapacityError, FileFormatError, InvalidParameterError

TMP = Path(tempfile.mkdtemp(prefix="cd-bad-inputs-"))


@functools.cache
def _files() -> dict[str, str]:
    """A small trajectory, a fitted model, a plain file and a map without
    room labels, made once on first use."""
    traj = cd.simulate(cd.RoomsWorld(), 20_000, seed=0)
    traj.save(TMP / "t.npz")
    cd.HierarchicalTransitionModel(n_clusters=(8, 2), n_restarts=1).fit(
        traj.observations).save(TMP / "m.npz")
    (TMP / "plain.txt").write_text("not a directory\n")
    (TMP / "binary.map").write_bytes(b"\xff\xfe\x00#")
    (TMP / "dir.npz").mkdir(exist_ok=True)
    bad_world = cd.Trajectory(traj.observations, traj.positions, traj.context, traj.room_ids,
                              world="rooms {not json")
    bad_world.save(TMP / "bad_world.npz")
    return {"t": str(TMP / "t.npz"), "m": str(TMP / "m.npz"), "file": str(TMP / "plain.txt"),
            "binary": str(TMP / "binary.map"), "dir": str(TMP / "dir.npz"),
            "bad_world": str(TMP / "bad_world.npz")}


def _run(*args: str) -> int:
    """``main(args)`` with the traceback switch on: a user error raises."""
    before = os.environ.get("CONTEXT_DISCOVERY_DEBUG")
    os.environ["CONTEXT_DISCOVERY_DEBUG"] = "1"
    try:
        return main(["--quiet" if a == "-q" else a for a in args])
    finally:
        if before is None:
            del os.environ["CONTEXT_DISCOVERY_DEBUG"]
        else:
            os.environ["CONTEXT_DISCOVERY_DEBUG"] = before


def f(name: str) -> str:
    return _files()[name]


OUT = str(TMP / "out.npz")

BAD_INPUTS: list[tuple[str, Callable[[], object], type[BaseException], str]] = [
    ("unknown world", lambda: _run("simulate", "marsworld", "--out", OUT),
     InvalidParameterError, r"unknown world 'marsworld'"),
    ("map that is not text", lambda: _run("simulate", f("binary"), "--out", OUT),
     InvalidParameterError, r"is not a text file with an ASCII map"),
    ("object sets for four rooms",
     lambda: _run("simulate", "fourrooms", "--object-sets", "a=##", "--out", OUT),
     InvalidParameterError, r"--object-sets applies to the rooms worlds only"),
    ("objects count for a map", lambda: _run("simulate", f("file"), "--n-objects", "3",
                                             "--out", OUT),
     InvalidParameterError, r"--n-objects applies to the rooms worlds only"),
    ("room size for four rooms",
     lambda: _run("simulate", "fourrooms", "--room-size", "20", "--out", OUT),
     InvalidParameterError, r"--room-size applies to the rooms worlds only"),
    ("object sets replacing rooms-alt",
     lambda: _run("simulate", "rooms-alt", "--object-sets", "a=##", "--out", OUT),
     InvalidParameterError, r"replaces the shapes of rooms-alt"),
    ("object set without '='",
     lambda: _run("simulate", "rooms", "--object-sets", "y#.#", "--out", OUT),
     InvalidParameterError, r"--object-sets: expected NAME=SHAPE"),
    ("object set without a shape",
     lambda: _run("simulate", "rooms", "--object-sets", "y=;s=##", "--out", OUT),
     InvalidParameterError, r"--object-sets: expected NAME=SHAPE.*'y='"),
    ("room type given twice",
     lambda: _run("simulate", "rooms", "--object-sets", "y=##;y=#.#", "--out", OUT),
     InvalidParameterError, r"room type 'y' given twice"),
    ("no room type", lambda: commands.parse_object_sets(" ; "),
     InvalidParameterError, r"--object-sets: no room type"),
    ("shape with an unknown character",
     lambda: _run("simulate", "rooms", "--object-sets", "y=#x#;s=##", "--out", OUT),
     ValueError, r"unknown character"),
    ("shape too large for the room",
     lambda: _run("simulate", "rooms", "--object-sets", "y=" + "#" * 30 + ";s=##",
                  "--room-size", "20", "--out", OUT),
     ValueError, r"does not fit in a room of size 20"),
    ("simulate more steps than memory holds",
     lambda: _run("simulate", "fourrooms", "--steps", "5e9", "--out", OUT), CapacityError,
     r"n_steps=5000000000 needs 55\.0 GB"),
    ("simulate into a missing directory",
     lambda: _run("simulate", "rooms", "--out", str(TMP / "missing" / "t.npz")),
     InvalidParameterError, r"--out: directory .*missing does not exist"),
    ("simulate onto a directory", lambda: _run("simulate", "rooms", "--out", str(TMP)),
     InvalidParameterError, r"--out: .* is a directory; give a file name"),
    ("simulate into a missing directory named with a separator",
     lambda: _run("simulate", "rooms", "--out", str(TMP / "missing") + "/"),
     InvalidParameterError, r"--out: '.*missing/' names a directory; give a file name"),
    ("simulate onto an existing directory named with a separator",
     lambda: _run("simulate", "rooms", "--out", str(TMP) + "/"),
     InvalidParameterError, r"--out: '.*/' names a directory; give a file name"),
    ("simulate to an empty --out", lambda: _run("simulate", "rooms", "--out", ""),
     InvalidParameterError, r"^--out is empty; give a file name"),
    ("fit to a blank --out", lambda: _run("fit", f("t"), "--out", " "),
     InvalidParameterError, r"^--out is empty; give a file name"),
    ("fit onto a directory named like the file",
     lambda: _run("fit", f("t"), "--out", f("dir")),
     InvalidParameterError, r"--out: .*dir\.npz is a directory"),
    ("fit onto a directory without the suffix",
     lambda: _run("fit", f("t"), "--out", f("dir")[:-len(".npz")]),
     InvalidParameterError, r"--out: .*dir\.npz is a directory"),
    ("fit into a missing directory",
     lambda: _run("fit", f("t"), "--out", "/nonexistent/dir/m.npz"),
     InvalidParameterError, r"--out: directory /nonexistent/dir does not exist"),
    ("fit into an unwritable directory", lambda: _run("fit", f("t"), "--out", "/proc/m.npz"),
     InvalidParameterError, r"--out: cannot write in directory /proc"),
    ("fit into a 'directory' that is a file",
     lambda: _run("fit", f("t"), "--out", f("file") + "/m.npz"),
     InvalidParameterError, r"--out: .*plain\.txt is a file, not a directory"),
    ("fit a missing trajectory", lambda: _run("fit", str(TMP / "nope.npz"), "--out", OUT),
     FileNotFoundError, r"no trajectory file"),
    ("fit a directory", lambda: _run("fit", str(TMP), "--out", OUT),
     InvalidParameterError, r"is a directory, not a trajectory file"),
    ("fit a model file", lambda: _run("fit", f("m"), "--out", OUT),
     ValueError, r"not a trajectory file"),
    ("evaluate with the files swapped", lambda: _run("evaluate", f("t"), f("m")),
     InvalidParameterError,
     r"is a trajectory, not a model: the order is context-discovery evaluate MODEL\.npz "
     r"TRAJECTORY\.npz"),
    ("plot with the files swapped", lambda: _run("plot", f("t"), f("m")),
     InvalidParameterError, r"the order is context-discovery plot MODEL\.npz TRAJECTORY\.npz"),
    ("evaluate a missing model", lambda: _run("evaluate", str(TMP / "nope.npz"), f("t")),
     FileNotFoundError, r"no model file"),
    ("evaluate with a missing training walk",
     lambda: _run("evaluate", f("m"), f("t"), "--train", str(TMP / "nope.npz")),
     FileNotFoundError, r"no trajectory file"),
    ("evaluate into a file", lambda: _run("evaluate", f("m"), f("t"), "--out", f("file")),
     InvalidParameterError, r"--out: .*plain\.txt is a file, not a directory"),
    ("evaluate a trajectory whose world cannot be rebuilt",
     lambda: _run("evaluate", f("m"), f("bad_world"), "--out", str(TMP / "ev"), "-q"),
     FileFormatError, r"the trajectory's world 'rooms \{not json' cannot be rebuilt"),
    ("plot under a file", lambda: _run("plot", f("m"), f("t"), "--out", f("file") + "/x"),
     InvalidParameterError, r"--out: .*plain\.txt is a file, not a directory"),
    ("plot a level that does not exist",
     lambda: _run("plot", f("m"), f("t"), "--levels", "0,5", "--out", str(TMP / "pl")),
     InvalidParameterError,
     r"--levels: level 5 does not exist \(the model has 3: 2 levels and its context layer\)"),
    ("plot levels that are not numbers",
     lambda: _run("plot", f("m"), f("t"), "--levels", "top", "--out", str(TMP / "pl")),
     InvalidParameterError, r"--levels: expected comma-separated integers, got 'top'"),
    ("plot an empty list of levels",
     lambda: _run("plot", f("m"), f("t"), "--levels", " , ", "--out", str(TMP / "pl")),
     InvalidParameterError, r"--levels: expected comma-separated integers, got ' , '"),
    ("reproduce into an empty --out", lambda: _run("reproduce", "fourrooms", "--out", ""),
     InvalidParameterError, r"^--out is empty; give a directory"),
    ("reproduce into a file", lambda: _run("reproduce", "fourrooms", "--out", f("file")),
     InvalidParameterError, r"--out: .*plain\.txt is a file, not a directory"),
    ("reproduce into an unwritable directory",
     lambda: _run("reproduce", "fourrooms", "--out", "/proc/results"),
     InvalidParameterError, r"--out: cannot write in directory /proc"),
    ("reproduce a method the suite does not have",
     lambda: _run("reproduce", "suite", "--methods", "defaults,lstm", "--out", str(TMP / "r")),
     InvalidParameterError, r"--methods: unknown name 'lstm'; known: .*chmm"),
    ("reproduce a world the suite does not have",
     lambda: _run("reproduce", "peers", "--worlds", "mars", "--out", str(TMP / "r")),
     InvalidParameterError, r"--worlds: unknown name 'mars'; known: development, held-out"),
    ("reproduce an empty world list",
     lambda: _run("reproduce", "suite", "--worlds", ",", "--out", str(TMP / "r")),
     InvalidParameterError, r"--worlds: expected comma-separated names, got ','"),
    ("select methods of an experiment outside the suite",
     lambda: _run("reproduce", "rooms", "--methods", "defaults", "--out", str(TMP / "r")),
     InvalidParameterError, r"--methods and --worlds select within suite and peers, not rooms"),
]


@pytest.mark.parametrize("case_id, call, error, match", BAD_INPUTS,
                         ids=[row[0] for row in BAD_INPUTS])
def test_bad_input(case_id: str, call: Callable[[], object], error: type[BaseException],
                   match: str) -> None:
    with pytest.raises(error, match=match):
        call()


def test_no_output_is_made_by_a_refused_command() -> None:
    for row in BAD_INPUTS:
        with pytest.raises(row[2]):
            row[1]()
    assert not Path(OUT).exists()
    assert not Path("/nonexistent").exists()
    assert not (TMP / "missing").exists()
    assert not (TMP / "r").exists()  # a refused selection makes no output directory
    assert not [p for p in TMP.iterdir() if p.name.startswith(".")]  # no temporary file
