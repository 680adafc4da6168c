"""Bad model and trajectory files, and bad writes: each raises the documented
error naming the file, before anything large is read."""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import context_discovery as cd
from context_discovery.errors import FileFormatError
from context_discovery.files import atomic_write
from context_discovery.learning.hierarchy import HierarchicalTransitionModel as H

DIR = Path(tempfile.mkdtemp(prefix="cd-bad-files-"))
TRAJ = cd.simulate(cd.FourRooms(), 2_000, seed=0)
TRAJ_PATH = TRAJ.save(DIR / "traj.npz")
MODEL = H(n_clusters=(6, 2), min_count=0, n_restarts=2).fit(TRAJ.observations)
MODEL_PATH = MODEL.save(DIR / "model.npz")


def _members(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def _variant(src: Path, name: str, change: Callable[[dict[str, np.ndarray]], None]) -> Path:
    arrays = _members(src)
    change(arrays)
    out = DIR / name
    np.savez(out, **arrays)  # type: ignore[arg-type]
    return out


def _meta(change: Callable[[dict], None]) -> Callable[[dict[str, np.ndarray]], None]:
    def edit(arrays: dict[str, np.ndarray]) -> None:
        meta = json.loads(str(arrays["__metadata__"]))
        change(meta)
        arrays["__metadata__"] = np.array(json.dumps(meta))
    return edit


def _set(key: str, value: object) -> Callable[[dict[str, np.ndarray]], None]:
    def edit(arrays: dict[str, np.ndarray]) -> None:
        arrays[key] = np.asarray(value)
    return edit


def _with_member(src: Path, name: str, member: str, header_of: np.ndarray,
                 size: int) -> Path:
    """A copy of ``src`` plus a member whose zip entry declares ``size`` bytes
    (a zero-filled stream of that length, written cheaply with ZIP_DEFLATED)."""
    out = DIR / name
    out.write_bytes(src.read_bytes())
    header = _npy_header(header_of)
    with zipfile.ZipFile(out, "a", compression=zipfile.ZIP_DEFLATED) as zf, \
            zf.open(member, "w", force_zip64=True) as fh:
        fh.write(header)
        left, chunk = size - len(header), bytes(1 << 24)
        while left > 0:
            fh.write(chunk[: min(left, len(chunk))])
            left -= len(chunk)
    return out


def _npy_header(arr: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, np.lib.format.header_data_from_array_1_0(arr))
    return buf.getvalue()


def _tiny_huge(src: Path, name: str, member: str) -> Path:
    """A member whose header declares 2**40 float64 elements, holding none."""
    out = DIR / name
    out.write_bytes(src.read_bytes())
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": "<f8", "fortran_order": False, "shape": (2**40,)}
    )
    with zipfile.ZipFile(out, "a") as zf:
        zf.writestr(member, b"\x93NUMPY\x01\x00" + buf.getvalue()[8:])
    return out


CONTEXTS = "arrays/contexts/"
assert MODEL.context_layer_ is not None and MODEL.context_layer_.level == 0
K, V = MODEL.context_layer_.n_contexts, MODEL.context_layer_.n_units


def _emission(more_units: int) -> np.ndarray:
    """Uniform context tables for ``more_units`` more units than level 0 has."""
    v = V + more_units
    return np.full((K, v + 1, v), 1.0 / v)


TEXT = DIR / "notes.txt"
TEXT.write_text("not a trajectory\n")
LEVEL0 = "arrays/level0/"

BAD_INPUTS: list[tuple[str, Callable[[], object], type[BaseException], str]] = [
    # ---- model files
    ("model: text file", lambda: H.load(TEXT), FileFormatError, r"notes.txt is not a model file"),
    ("model: trajectory file", lambda: H.load(TRAJ_PATH), FileFormatError,
     r"looks like a trajectory"),
    ("model: no file", lambda: H.load(DIR / "nope.npz"), FileNotFoundError, r"no model file"),
    ("model: a directory", lambda: H.load(DIR), FileFormatError, r"not a regular file"),
    ("model: version as a string", lambda: H.load(_variant(
        MODEL_PATH, "v-str.npz", _meta(lambda m: m.update(format_version="1")))),
     FileFormatError, r"format_version must be an integer, got '1'"),
    ("model: version 1", lambda: H.load(_variant(
        MODEL_PATH, "v1.npz", _meta(lambda m: m.update(format_version=1)))),
     FileFormatError, r"format version 1 .*reads format version 4 only"),
    ("model: unknown class", lambda: H.load(_variant(
        MODEL_PATH, "cls.npz", _meta(lambda m: m.update({"class": "os:system"})))),
     FileFormatError, r"holds a 'os:system'"),
    ("model: bad parameter", lambda: H.load(_variant(
        MODEL_PATH, "param.npz", _meta(lambda m: m["params"].update(n_clusters="30,2")))),
     FileFormatError, r"invalid parameter: n_clusters"),
    ("model: unknown parameter", lambda: H.load(_variant(
        MODEL_PATH, "param2.npz", _meta(lambda m: m["params"].update(evil=1)))),
     FileFormatError, r"parameters are missing or unknown"),
    ("model: units truncated", lambda: H.load(_variant(
        MODEL_PATH, "trunc.npz", _set(LEVEL0 + "units", MODEL.levels_[0].units[:-1]))),
     FileFormatError, r"level 0: units has shape"),
    ("model: unit 999", lambda: H.load(_variant(
        MODEL_PATH, "u999.npz", _set(LEVEL0 + "units", np.full_like(MODEL.levels_[0].units,
                                                                     999)))),
     FileFormatError, r"level 0: units must lie in \[0, n_units"),
    ("model: units as floats", lambda: H.load(_variant(
        MODEL_PATH, "ufloat.npz", _set(LEVEL0 + "units", MODEL.levels_[0].units * 1.0))),
     FileFormatError, r"units has dtype float64"),
    ("model: unsorted pairs", lambda: H.load(_variant(
        MODEL_PATH, "unsorted.npz", _set(LEVEL0 + "pairs", MODEL.levels_[0].pairs[::-1]))),
     FileFormatError, r"pairs are not strictly increasing"),
    ("model: negative pair", lambda: H.load(_variant(
        MODEL_PATH, "negpair.npz", _set(LEVEL0 + "pairs", -MODEL.levels_[0].pairs))),
     FileFormatError, r"pairs must be a non-empty table"),
    ("model: counts column out of range", lambda: H.load(_variant(
        MODEL_PATH, "col.npz",
        _set(LEVEL0 + "counts/indices", MODEL.levels_[0].counts.indices + 10**6))),
     FileFormatError, r"counts hold a column outside"),
    ("model: counts indptr broken", lambda: H.load(_variant(
        MODEL_PATH, "indptr.npz",
        _set(LEVEL0 + "counts/indptr", MODEL.levels_[0].counts.indptr[::-1]))),
     FileFormatError, r"counts/indptr is not a valid CSR"),
    ("model: embedding of wrong width", lambda: H.load(_variant(
        MODEL_PATH, "emb.npz", _set(LEVEL0 + "embedding", MODEL.levels_[0].embedding[:, :1]))),
     FileFormatError, r"embedding has shape"),
    ("model: n_units as an array", lambda: H.load(_variant(
        MODEL_PATH, "nu.npz", _set(LEVEL0 + "n_units", [1, 2]))),
     FileFormatError, r"n_units has shape \(2,\)"),
    ("model: best restart out of range", lambda: H.load(_variant(
        MODEL_PATH, "best.npz", _set("arrays/best_restart", 7))),
     FileFormatError, r"best_restart is 7"),
    ("model: n_levels wrong", lambda: H.load(_variant(
        MODEL_PATH, "nlev.npz", _set("arrays/n_levels", 5))),
     FileFormatError, r"n_levels is 5, expected \[2, 2\]"),
    ("model: object array", lambda: H.load(_variant(
        MODEL_PATH, "obj.npz", _set("arrays/n_levels", np.array([None], dtype=object)))),
     FileFormatError, r"holds Python objects"),
    ("model: extra 4 GiB member", lambda: H.load(_with_member(
        MODEL_PATH, "extra.npz", "zeros.npy", np.zeros(0, np.uint8), 2**32)),
     FileFormatError, r"unexpected member 'zeros.npy'"),
    ("model: 2**40 elements declared", lambda: H.load(_tiny_huge(
        MODEL_PATH, "huge.npz", "arrays/level9/embedding.npy")),
     FileFormatError, r"is corrupt: member arrays/level9/embedding.npy declares 8796093022208"),
    # ---- the context layer against the levels it was fitted on (issue #26)
    ("model: context emission of fewer units", lambda: H.load(_variant(
        MODEL_PATH, "emis-small.npz", _set(CONTEXTS + "emission", _emission(-1)))),
     FileFormatError, rf"emis-small\.npz: contexts/emission has shape \({K}, {V}, {V - 1}\), "
     rf"expected \({K}, {V + 1}, {V}\)"),
    ("model: context emission of more units", lambda: H.load(_variant(
        MODEL_PATH, "emis-big.npz", _set(CONTEXTS + "emission", _emission(5)))),
     FileFormatError, rf"contexts/emission has shape \({K}, {V + 6}, {V + 5}\)"),
    ("model: context layer on the 2-unit top level", lambda: H.load(_variant(
        MODEL_PATH, "ctx-level.npz", _set(CONTEXTS + "level", 1))),
     FileFormatError, r"contexts/level is 1, but the model's parameters let the layer "
     r"read level 0 only"),
    ("model: context emission not probabilities", lambda: H.load(_variant(
        MODEL_PATH, "emis-neg.npz", _set(CONTEXTS + "emission",
                                         -MODEL.context_layer_.emission))),  # type: ignore[union-attr]
     FileFormatError, r"contexts/emission is not a table of probabilities"),
    ("model: more contexts than max_contexts", lambda: H.load(_variant(
        MODEL_PATH, "ctx-k.npz", _set(CONTEXTS + "transmat", np.eye(7)))),
     FileFormatError, r"contexts/transmat has shape \(7, 7\), but the model's parameters "
     r"allow 1 to 6 context"),
    # ---- trajectory files
    ("trajectory: text file", lambda: cd.Trajectory.load(TEXT), FileFormatError,
     r"notes.txt is not a trajectory file \(not an .npz archive\)"),
    ("trajectory: model file", lambda: cd.Trajectory.load(MODEL_PATH), FileFormatError,
     r"looks like a model"),
    ("trajectory: no file", lambda: cd.Trajectory.load(DIR / "nope.npz"), FileNotFoundError,
     r"no trajectory file"),
    ("trajectory: version as a string", lambda: cd.Trajectory.load(_variant(
        TRAJ_PATH, "t-vstr.npz", _set("format_version", "1"))),
     FileFormatError, r"format_version has dtype <U1"),
    ("trajectory: version 2", lambda: cd.Trajectory.load(_variant(
        TRAJ_PATH, "t-v2.npz", _set("format_version", 2))),
     FileFormatError, r"format version 2"),
    ("trajectory: float observations", lambda: cd.Trajectory.load(_variant(
        TRAJ_PATH, "t-float.npz", _set("observations", TRAJ.observations * 1.5))),
     FileFormatError, r"observations has dtype float64"),
    ("trajectory: negative observations", lambda: cd.Trajectory.load(_variant(
        TRAJ_PATH, "t-neg.npz", _set("observations", -TRAJ.observations.astype(int) - 1))),
     FileFormatError, r"observations must be non-negative"),
    ("trajectory: 2-D observations", lambda: cd.Trajectory.load(_variant(
        TRAJ_PATH, "t-2d.npz", _set("observations", TRAJ.observations.reshape(2, -1)))),
     FileFormatError, r"observations has shape \(2, 1000\)"),
    ("trajectory: lengths differ", lambda: cd.Trajectory.load(_variant(
        TRAJ_PATH, "t-len.npz", _set("context", TRAJ.context[:-1]))),
     FileFormatError, r"context has shape \(1999,\), expected \(2000,\)"),
    ("trajectory: positions not (n, 2)", lambda: cd.Trajectory.load(_variant(
        TRAJ_PATH, "t-pos.npz", _set("positions", TRAJ.positions[:, :1]))),
     FileFormatError, r"positions has shape"),
    ("trajectory: seed as text", lambda: cd.Trajectory.load(_variant(
        TRAJ_PATH, "t-seed.npz", _set("seed", "7"))),
     FileFormatError, r"seed has dtype"),
    ("trajectory: missing member", lambda: cd.Trajectory.load(_variant(
        TRAJ_PATH, "t-miss.npz", lambda a: a.pop("room_ids"))),
     FileFormatError, r"the array room_ids is missing"),
    ("trajectory: 2**40 elements declared", lambda: cd.Trajectory.load(_tiny_huge(
        TRAJ_PATH, "t-huge.npz", "extra.npy")),
     FileFormatError, r"unexpected member 'extra.npy'"),
    ("trajectory: truncated", lambda: cd.Trajectory.load(_truncated(TRAJ_PATH)),
     FileFormatError, r"not a readable trajectory file: truncated or corrupt"),
    # ---- writes
    ("write: missing directory", lambda: atomic_write(DIR / "no" / "such" / "f.bin",
                                                      lambda fh: None),
     FileNotFoundError, r"the directory .*/no/such does not exist"),
    ("write: model into missing directory", lambda: MODEL.save(DIR / "gone" / "m.npz"),
     FileNotFoundError, r"cannot write .*gone/m.npz"),
    ("write: name too long", lambda: atomic_write(DIR / ("x" * 300), lambda fh: None),
     OSError, r"x{300}"),
]


def _truncated(src: Path) -> Path:
    out = DIR / f"truncated-{src.name}"
    data = src.read_bytes()
    out.write_bytes(data[: len(data) // 2])
    return out


@pytest.mark.parametrize(("call", "error", "match"), [row[1:] for row in BAD_INPUTS],
                         ids=[row[0] for row in BAD_INPUTS])
def test_bad_input(call: Callable[[], object], error: type[BaseException], match: str) -> None:
    with pytest.raises(error, match=match):
        call()


def test_long_legal_name_can_be_saved() -> None:
    """A 250-character name used to fail: the temporary name was longer."""
    path = MODEL.save(DIR / ("m" * 246 + ".npz"))
    assert len(path.name) == 250 and H.load(path).n_levels_ == 2


def test_leftover_of_a_dead_process_is_removed_with_a_warning(tmp_path: Path) -> None:
    import subprocess
    import sys

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    pid = int(dead.stdout)
    leftover = tmp_path / f".cd-tmp-{pid}-0123abcd"
    leftover.write_bytes(b"half a model")
    ours = tmp_path / f".cd-tmp-{os.getpid()}-0123abcd"  # a live process's: kept
    ours.write_bytes(b"in progress")
    with pytest.warns(UserWarning, match=f"removed 1 temporary file.*cd-tmp-{pid}"):
        atomic_write(tmp_path / "f.bin", lambda fh: None)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["f.bin", ours.name])


def test_write_error_names_the_target(tmp_path: Path) -> None:
    target = tmp_path / "out.bin"
    target.mkdir()  # os.replace of a file over a directory fails
    with pytest.raises(OSError) as info:
        atomic_write(target, lambda fh: fh.write(b"x"))
    assert str(target) in str(info.value) and ".cd-tmp" not in str(info.value)
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"]
