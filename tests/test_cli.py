"""The command line: ``reproduce --quick`` end to end (files, report fields and
values), the simulate / fit / evaluate / plot round trip, and user errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import context_discovery as cd
from context_discovery.cli import commands, main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

FIGURES = {
    "fourrooms": ["fourrooms_full.png"],
    "fourrooms-partial": ["fourrooms_partial.png", "hierarchy_top_units.png"],
    "rooms": ["test_rooms.png", "heatmaps_default.png", "heatmaps_paper.png",
              "top_level_default.png", "top_level_paper.png", "levels.png"],
}
FIGURES["rooms-alt"] = FIGURES["rooms"]


@pytest.fixture(scope="module")
def quick(quick_results: Path) -> Path:
    """``reproduce --quick`` of every experiment (conftest.py)."""
    return quick_results


def _report(root: Path, name: str) -> dict:
    return json.loads((root / name / "report.json").read_text())


def _is_png(path: Path) -> bool:
    return path.is_file() and path.stat().st_size > 5_000 and path.read_bytes()[:8] == PNG_MAGIC


def _in_unit(x: object) -> bool:
    return isinstance(x, float) and 0.0 <= x <= 1.0


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_reproduce_quick_files_and_common_fields(quick, name):
    import scipy
    import sklearn

    report = _report(quick, name)
    for fig in FIGURES[name]:
        assert _is_png(quick / name / fig), fig
    assert sorted(report["figures"].values()) == sorted(FIGURES[name])
    assert report["experiment"] == name
    assert report["quick"] is True and report["seed"] == 0
    assert report["package_version"] == cd.__version__
    v = report["versions"]
    assert (v["numpy"], v["scipy"], v["scikit-learn"]) == (
        np.__version__, scipy.__version__, sklearn.__version__)
    assert report["configuration"]["n_steps"] > 0
    assert report["counts"]["unique_observations"] > 0
    assert report["counts"]["unique_transitions"] >= report["counts"]["unique_observations"]
    secs = report["seconds"]
    assert secs["total"] >= secs["experiment"] > 0 and secs["figures"] > 0
    assert secs["stages"] and all(s >= 0 for s in secs["stages"].values())
    assert report["metrics"]  # the experiment's complete output


def test_reproduce_quick_fourrooms_values(quick):
    report = _report(quick, "fourrooms")
    assert report["counts"]["unique_observations"] == 104  # one per free cell
    # the paper's Fig. 1: four clean clusters. At quick scale the default
    # embedding already recovers the rooms exactly.
    assert report["summary"]["ari_states"] >= 0.95
    assert all(-1.0 <= a <= 1.0 for a in report["summary"]["variants"].values())


def test_reproduce_quick_fourrooms_partial_values(quick):
    report = _report(quick, "fourrooms-partial")
    s = report["summary"]
    # the paper's Fig. 2: flat clustering of the observations misses the rooms
    assert s["flat_ari"]["njw"] < 0.3
    assert _in_unit(s["hierarchy_top_accuracy"])
    # the hierarchy does better than flat clustering
    assert s["hierarchy_top_ari"] > s["flat_ari"]["njw"]
    events = report["counts"]["events_per_level"]
    assert events == sorted(events, reverse=True) and events[0] > 0


@pytest.mark.parametrize("experiment", ["rooms", "rooms-alt"])
def test_reproduce_quick_rooms_values(quick, experiment):
    report = _report(quick, experiment)
    counts = report["counts"]
    assert 20 <= counts["unique_observations"] <= 512
    assert counts["paper"]["n_observations"] == 46 and counts["paper"]["n_transitions"] == 376
    for name in ("default", "paper"):
        summary = report["summary"][name]
        for key in ("top_accuracy_informed", "top_accuracy_inroom"):
            stats = summary[key]
            assert _in_unit(stats["min"]) and stats["min"] <= stats["median"] <= stats["max"]
        for run in report["metrics"]["configs"][name]["runs"]:
            for level in run["levels"]:
                # None: a level with no event in the short test walk (the
                # paper's settings at quick scale); the defaults score at all
                for key in ("accuracy_informed", "accuracy_inroom"):
                    assert _in_unit(level[key]) or (name == "paper" and level[key] is None)
                assert level["bits"]["flat"] > 0 and level["bits"]["conditioned"] > 0
        for events in counts["events_per_level"][name]:
            # the levels' events decrease (the defaults' last entry: their
            # context layer, which reads level 3's unit changes)
            levels = events[:-1] if name == "default" else events
            assert levels == sorted(levels, reverse=True)
    # the defaults tell the room types apart even at quick scale (200k steps),
    # well above chance (0.5)
    assert report["summary"]["default"]["top_accuracy_informed"]["median"] >= 0.75
    shapes = report["configuration"]["object_sets"]
    expected = cd.experiments.ALTERNATIVE_OBJECT_SETS if experiment == "rooms-alt" else None
    assert shapes == {k: list(v) for k, v in (expected or cd.worlds.DEFAULT_OBJECT_SETS).items()}
    heat = report["configuration"]["heatmaps"]
    assert heat["walk_steps"] > 0


def test_round_trip_simulate_fit_evaluate_plot(tmp_path, capsys):
    tr, te = tmp_path / "train.npz", tmp_path / "test.npz"
    assert main(["simulate", "rooms", "--steps", "150_000", "--seed", "3", "--out", str(tr)]) == 0
    assert main(["simulate", "rooms", "--steps", "5e4", "--seed", "4", "--out", str(te),
                 "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "150,000 steps" in captured.out
    assert captured.err == ""  # stderr is not a terminal here: no progress bar
    model = tmp_path / "model.npz"
    assert main(["fit", str(tr), "--out", str(model), "--n-clusters", "20,20,20,2",
                 "--quiet"]) == 0
    fitted = cd.HierarchicalTransitionModel.load(model)
    assert fitted.n_levels_ == 4
    ev = tmp_path / "ev"
    assert main(["evaluate", str(model), str(te), "--train", str(tr), "--out", str(ev)]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].split()[:3] == ["level", "units", "changes"]
    metrics = json.loads((ev / "metrics.json").read_text())
    # four levels, then the context layer (and the line saying why it has that many)
    assert metrics["n_steps"] == 50_000 and len(metrics["levels"]) == fitted.n_levels_ + 1 == 5
    assert metrics["contexts_found"] == fitted.n_contexts_ == metrics["levels"][-1]["n_units"]
    assert f"contexts (last row): {fitted.context_selection_.reason}" in out
    assert f"levels: {fitted.depth_reason_}" in out and "whole schedule" in out
    assert metrics["depth_reason"] == fitted.depth_reason_
    top = metrics["levels"][fitted.n_levels_ - 1]
    assert top["n_units"] == 2
    assert _in_unit(top["accuracy"]) and _in_unit(top["accuracy_informed"])
    assert top["bits"]["flat"] > 0
    pl = tmp_path / "pl"
    assert main(["plot", str(model), str(te), "--out", str(pl), "--steps", "20000",
                 "--levels", "0,-1", "--quiet"]) == 0
    for name in ("heatmaps_trajectory.png", "test_rooms.png", "heatmaps.png",
                 "heatmaps_top.png"):
        assert _is_png(pl / name), name


def test_fit_paper_settings(tmp_path):
    tr = tmp_path / "t.npz"
    assert main(["simulate", "fourrooms", "--steps", "20000", "--out", str(tr), "--quiet"]) == 0
    assert main(["fit", str(tr), "--out", str(tmp_path / "m"), "--paper", "--n-clusters",
                 "8,4", "--seed", "5", "--quiet"]) == 0
    model = cd.HierarchicalTransitionModel.load(tmp_path / "m.npz")
    assert model.embedding == "paper" and tuple(model.n_clusters) == (8, 4)
    assert model.random_state == 5


def test_figures_are_deterministic(tmp_path):
    from context_discovery.reproduction import figures as plots

    traj = cd.simulate(cd.FourRooms(), 5_000, seed=1, observation="position")
    a = plots.fourrooms_figure(traj, tmp_path / "a.png")
    b = plots.fourrooms_figure(traj, tmp_path / "b.png")
    assert a.read_bytes() == b.read_bytes()


def test_reproduce_on_two_workers_writes_the_same_report_and_figures(quick, tmp_path):
    assert main(["reproduce", "rooms", "--quick", "--jobs", "2", "--out", str(tmp_path),
                 "--quiet"]) == 0
    got, expected = _report(tmp_path, "rooms"), _report(quick, "rooms")
    for field in ("configuration", "counts", "metrics"):
        assert _without_timings(got[field]) == _without_timings(expected[field]), field
    for name in FIGURES["rooms"]:
        assert (tmp_path / "rooms" / name).read_bytes() == (quick / "rooms" / name).read_bytes()


def _without_timings(data: object) -> object:
    if isinstance(data, dict):
        return {k: _without_timings(v) for k, v in data.items() if "seconds" not in k}
    if isinstance(data, list):
        return [_without_timings(v) for v in data]
    return data


def _error(args: list[str], capsys) -> str:
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("context-discovery: error: ")
    assert "Traceback" not in err
    return lines[0]


def test_error_unknown_world(tmp_path, capsys):
    msg = _error(["simulate", "marsworld", "--out", str(tmp_path / "x.npz")], capsys)
    assert "unknown world 'marsworld'" in msg
    assert not (tmp_path / "x.npz").exists()


def test_error_bad_ascii_map(tmp_path, capsys):
    bad = tmp_path / "map.txt"
    bad.write_text("#####\n#...\n#####\n")
    assert "rows must be of equal length" in _error(
        ["simulate", str(bad), "--out", str(tmp_path / "x.npz")], capsys)


@pytest.mark.parametrize("value", ["abc", "-5", "0", "1.5", "nan"])
def test_error_bad_number(tmp_path, capsys, value):
    msg = _error(["simulate", "fourrooms", "--steps", value, "--out", str(tmp_path / "x.npz")],
                 capsys)
    assert "--steps" in msg


@pytest.mark.parametrize("value", ["0", "-2", "1025", "10000000000000000000"])
def test_error_bad_jobs(tmp_path, capsys, value):
    # an absurd count was a 67-line OverflowError traceback from joblib's workers
    msg = _error(["reproduce", "suite", "--quick", "--jobs", value, "--out",
                  str(tmp_path / "r")], capsys)
    assert "--jobs" in msg and "expected an integer from 1 to 1024 or -1" in msg
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("args", [["--seed", "-1"], ["--seed", "x"], ["--n-clusters", "3,a"],
                                  ["--n-clusters", ","]])
def test_error_bad_number_fit(tmp_path, capsys, args):
    # the option is refused (by the parser, before the missing trajectory matters)
    msg = _error(["fit", str(tmp_path / "t.npz"), "--out", str(tmp_path / "m.npz"), *args],
                 capsys)
    assert args[0] in msg and "no trajectory file" not in msg


def test_error_missing_files(tmp_path, capsys):
    assert "no trajectory file" in _error(
        ["fit", str(tmp_path / "nope.npz"), "--out", str(tmp_path / "m.npz")], capsys)
    tr = tmp_path / "t.npz"
    cd.simulate(cd.FourRooms(), 1_000, seed=0).save(tr)
    assert "no model file" in _error(["evaluate", str(tmp_path / "nope.npz"), str(tr)], capsys)
    assert "no model file" in _error(["plot", str(tmp_path / "nope.npz"), str(tr)], capsys)


def test_error_corrupt_or_swapped_model(tmp_path, capsys):
    tr = tmp_path / "t.npz"
    cd.simulate(cd.FourRooms(), 1_000, seed=0).save(tr)
    bad = tmp_path / "m.npz"
    bad.write_bytes(b"PK\x03\x04 this is not a model")
    assert "not a readable model file" in _error(["evaluate", str(bad), str(tr)], capsys)
    assert ("is a trajectory, not a model: the order is context-discovery evaluate MODEL.npz "
            "TRAJECTORY.npz") in _error(["evaluate", str(tr), str(tr)], capsys)


def test_error_too_little_data(tmp_path, capsys):
    tr = tmp_path / "t.npz"
    cd.simulate(cd.FourRooms(), 1, seed=0).save(tr)
    assert "at least 2 observations" in _error(
        ["fit", str(tr), "--out", str(tmp_path / "m.npz")], capsys)
    assert not (tmp_path / "m.npz").exists()


def test_error_unknown_experiment_and_command(capsys):
    assert "invalid choice" in _error(["reproduce", "everything"], capsys)
    assert "invalid choice" in _error(["frobnicate"], capsys)


def test_help_of_every_subcommand(capsys):
    for cmd in ([], ["reproduce"], ["simulate"], ["fit"], ["evaluate"], ["plot"]):
        assert main([*cmd, "--help"]) == 0
        out = capsys.readouterr().out
        assert out.startswith("usage: context-discovery")
        if cmd:
            assert "--seed" in out and "--out" in out and "--quiet" in out


def test_console_entry_point_exit_status(tmp_path):
    """As a process: exit status 2 and one line on stderr, no traceback."""
    proc = subprocess.run(
        [sys.executable, "-m", "context_discovery.cli", "fit", str(tmp_path / "missing.npz"),
         "--out", str(tmp_path / "m.npz")],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"context-discovery: error: no trajectory file at {tmp_path / 'missing.npz'}"
    ]
    assert proc.stdout == ""


# ------------------------------------------------------------ issue 8 items
def _fit_small(tmp_path: Path, traj: Path) -> Path:
    model = tmp_path / "model.npz"
    assert main(["fit", str(traj), "--out", str(model), "--n-clusters", "10,2", "--quiet"]) == 0
    return model


def test_evaluate_informed_steps_use_the_worlds_type_specific_observations(tmp_path):
    world = cd.RoomsWorld()
    train, test = tmp_path / "train.npz", tmp_path / "test.npz"
    assert main(["simulate", "rooms", "--steps", "60000", "--seed", "5", "--out", str(train),
                 "--quiet"]) == 0
    assert main(["simulate", "rooms", "--steps", "20000", "--seed", "6", "--out", str(test),
                 "--quiet"]) == 0
    walk = cd.Trajectory.load(test)
    mask = cd.worlds.informed_mask(walk, world.type_specific_observations())
    # the walk's own view of the specific observations differs here, so the
    # test tells the two definitions apart
    assert not np.array_equal(mask, cd.worlds.informed_mask(walk))
    model = _fit_small(tmp_path, train)
    assert main(["evaluate", str(model), str(test), "--out", str(tmp_path), "--quiet"]) == 0
    report = json.loads((tmp_path / "metrics.json").read_text())
    in_room = np.count_nonzero(walk.context >= 0)
    assert report["informed_fraction"] == float(mask.sum() / in_room)
    contexts = cd.HierarchicalTransitionModel.load(model).predict(walk.observations)
    assert report["levels"][-1]["accuracy_informed"] == cd.metrics.context_accuracy(
        contexts, walk.context.astype(np.int64), mask)


def test_single_context_warns_in_simulate_and_evaluate(tmp_path, capsys):
    room = tmp_path / "map.txt"
    room.write_text("#######\n#.....#\n#.....#\n#######\n")
    traj = tmp_path / "t.npz"
    assert main(["simulate", str(room), "--steps", "3000", "--out", str(traj), "--quiet"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("context-discovery: warning: ")
    assert "single context" in err[0] and "meaningless" in err[0] and "letter" in err[0]
    model = _fit_small(tmp_path, traj)
    assert main(["evaluate", str(model), str(traj), "--out", str(tmp_path), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err.count("single context") == 1
    assert captured.out.startswith("level")  # the table still prints


def test_no_warning_for_a_walk_through_both_room_types(tmp_path, capsys):
    assert main(["simulate", "rooms", "--steps", "50000", "--out", str(tmp_path / "t.npz"),
                 "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_fit_checks_its_output_before_fitting(tmp_path, monkeypatch, capsys):
    traj = tmp_path / "t.npz"
    cd.simulate(cd.FourRooms(), 2_000, seed=0).save(traj)
    fitted = []
    monkeypatch.setattr(cd.HierarchicalTransitionModel, "fit",
                        lambda self, *a, **k: fitted.append(1) or self)
    for out in ("/proc/m.npz", "/nonexistent/dir/m.npz", str(tmp_path)):
        assert main(["fit", str(traj), "--out", out]) == 2
        assert "--out" in capsys.readouterr().err
    assert fitted == []
    assert not Path("/nonexistent").exists()


def test_output_directories_are_made(tmp_path):
    traj = tmp_path / "t.npz"
    cd.simulate(cd.RoomsWorld(), 30_000, seed=0).save(traj)
    model = _fit_small(tmp_path, traj)
    ev, pl = tmp_path / "a" / "ev", tmp_path / "b" / "pl"
    assert main(["evaluate", str(model), str(traj), "--out", str(ev), "--quiet"]) == 0
    assert main(["plot", str(model), str(traj), "--out", str(pl), "--steps", "0",
                 "--quiet"]) == 0
    assert (ev / "metrics.json").is_file() and (pl / "heatmaps_trajectory.png").is_file()


def test_simulate_rooms_alt_records_its_shapes(tmp_path):
    out = tmp_path / "alt.npz"
    assert main(["simulate", "rooms-alt", "--steps", "5000", "--out", str(out), "--quiet"]) == 0
    traj = cd.Trajectory.load(out)
    world = commands.world_of(traj)
    assert isinstance(world, cd.RoomsWorld)
    assert world.object_sets == cd.experiments.ALTERNATIVE_OBJECT_SETS
    assert traj.world.startswith("rooms {")


def test_simulate_custom_object_sets_and_evaluate_with_them(tmp_path):
    spec = "a=##/##;b=#.#/.#./#.#,###"
    train, test = tmp_path / "train.npz", tmp_path / "test.npz"
    for path, steps, seed in ((train, "60000", "1"), (test, "20000", "2")):
        assert main(["simulate", "rooms", "--object-sets", spec, "--n-objects", "8",
                     "--room-size", "20", "--steps", steps, "--seed", seed, "--out", str(path),
                     "--quiet"]) == 0
    walk = cd.Trajectory.load(test)
    world = commands.world_of(walk)
    assert isinstance(world, cd.RoomsWorld)
    assert world.object_sets == {"a": ("##\n##",), "b": ("#.#\n.#.\n#.#", "###")}
    assert (world.n_objects, world.size) == (8, 20)
    # the walk is the one of that world
    again = cd.simulate(world, 20_000, seed=2)
    assert np.array_equal(again.observations, walk.observations)
    model = _fit_small(tmp_path, train)
    assert main(["evaluate", str(model), str(test), "--out", str(tmp_path), "--quiet"]) == 0
    report = json.loads((tmp_path / "metrics.json").read_text())
    mask = cd.worlds.informed_mask(walk, world.type_specific_observations())
    assert report["informed_fraction"] == float(mask.sum() / np.count_nonzero(walk.context >= 0))
    assert report["world"] == walk.world


def test_default_rooms_trajectory_keeps_the_plain_name(tmp_path):
    out = tmp_path / "t.npz"
    assert main(["simulate", "rooms", "--steps", "100", "--out", str(out), "--quiet"]) == 0
    assert cd.Trajectory.load(out).world == "rooms"


def test_a_walk_larger_than_memory_is_one_line_naming_the_request(capsys):
    # the CapacityError's message reaches the user (not a generic "no memory")
    assert main(["simulate", "fourrooms", "--steps", "5e9", "--out", "never.npz"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("context-discovery: error: n_steps=5000000000 needs 55.0 GB")
    assert len(err.strip().splitlines()) == 1


def test_reproduce_suite_and_peers_run_the_selection_only(tmp_path: Path) -> None:
    args = ["--quick", "--quiet", "--out", str(tmp_path)]
    assert main(["reproduce", "suite", "--methods", "defaults,flat-spectral",
                 "--worlds", "chains-2,chain-1", *args]) == 0
    report = _report(tmp_path, "suite")
    runs = report["metrics"]["runs"]
    assert [(r["world"], r["method"]) for r in runs] == [
        ("chains-2", "defaults"), ("chains-2", "flat-spectral"),
        ("chain-1", "defaults"), ("chain-1", "flat-spectral")]
    assert all((r["n_levels"] is None) == (r["method"] == "flat-spectral") for r in runs)
    assert set(report["summary"]) == {"chains-2", "chain-1"}
    # the sample-efficiency curve belongs to the whole suite: not run on a selection
    assert "sample_efficiency" not in report["metrics"] and report["figures"] == {}
    assert report["command"] == ("context-discovery reproduce suite --quick --methods "
                                 "defaults,flat-spectral --worlds chains-2,chain-1")
    assert main(["reproduce", "peers", "--methods", "defaults", "--worlds", "chain-1",
                 *args]) == 0
    peers = _report(tmp_path, "peers")["metrics"]["runs"]
    assert [(r["world"], r["method"], r["n_contexts_found"]) for r in peers] == [
        ("chain-1", "defaults", 1)]


def test_map_file_with_a_byte_order_mark(tmp_path, capsys):
    # a BOM (Windows editors) made line 1 one character longer than line 2
    room = tmp_path / "map.txt"
    room.write_bytes(b"\xef\xbb\xbf#######\r\n#aa.bb#\r\n#######\r\n")
    traj = tmp_path / "t.npz"
    assert main(["simulate", str(room), "--steps", "500", "--out", str(traj), "--quiet"]) == 0
    assert cd.Trajectory.load(traj).world == "map"


def test_map_file_is_checked_against_memory_before_it_is_read(tmp_path, capsys, monkeypatch):
    # 10 MB of newlines took 1.25 GB while the whole file was read and split
    big = tmp_path / "big.txt"
    big.write_bytes(b"\n" * 1_000_000)
    monkeypatch.setenv("CONTEXT_DISCOVERY_MEMORY_LIMIT", str(10**7))
    read = []
    monkeypatch.setattr(Path, "read_bytes", lambda self: read.append(self) or b"")
    msg = _error(["simulate", str(big), "--steps", "1000", "--out", str(tmp_path / "t.npz")],
                 capsys)
    assert f"the size of {big}=1000000 needs 18.0 MB (18 bytes per byte of a map file" in msg
    assert not read


@pytest.mark.parametrize(("world", "observation"), [("fourrooms", "neighborhood"),
                                                     ("fourrooms", "position")])
def test_evaluate_warns_on_a_trajectory_of_another_world(tmp_path, capsys, world,
                                                        observation):
    # a rooms model on a four-rooms or position walk printed its table without a word
    train, other = tmp_path / "train.npz", tmp_path / "other.npz"
    assert main(["simulate", "rooms", "--steps", "30000", "--out", str(train), "--quiet"]) == 0
    assert main(["simulate", world, "--observation", observation, "--steps", "20000",
                 "--seed", "1", "--out", str(other), "--quiet"]) == 0
    model = _fit_small(tmp_path, train)
    capsys.readouterr()
    assert main(["evaluate", str(model), str(train), "--out", str(tmp_path / "e1"), "--quiet"]) == 0
    assert "never saw" not in capsys.readouterr().err
    assert main(["evaluate", str(model), str(other), "--out", str(tmp_path / "e2"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.count("context-discovery: warning: ") == 1, err
    assert f"of the steps of {other} are observations the model never saw in training" in err
    assert f"({world}, {observation})" in err
