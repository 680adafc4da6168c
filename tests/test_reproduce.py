"""reproduction.reproduce: the report schema, the figure titles of the
rooms-alt world, and Ctrl-C while figures are drawn (exit 130, nothing
swallowed)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sigint import default_sigint

import context_discovery as cd
from context_discovery.reproduction import experiments, reproduce, runners

# the subprocesses import the package the tests run against (installed or
# on the caller's path), never the source tree by itself
ENV = dict(os.environ)

REPORT_KEYS = ["experiment", "command", "quick", "seed", "package_version", "versions",
               "environment", "configuration", "counts", "summary", "metrics", "figures",
               "seconds"]


def test_report_layout_and_command(tmp_path: Path) -> None:
    report = reproduce.run("fourrooms", tmp_path, quick=True, seed=3)
    data = report.to_json()
    assert list(data) == REPORT_KEYS
    assert data["command"] == "context-discovery reproduce fourrooms --quick --seed 3"
    assert data["metrics"] == report.metrics
    assert list(data["seconds"]) == ["experiment", "stages", "figures", "total"]
    assert set(data["seconds"]["stages"]) == {"simulate", "specific", "cluster", "fit",
                                              "transform", "score"}
    assert data["counts"]["unique_transitions"] == cd.counting.transitions(
        cd.simulate(cd.FourRooms(), 50_000, seed=3, observation="position").observations
    )[1].shape[0]
    assert (tmp_path / data["figures"]["fourrooms_full"]).is_file()


def test_world_title_names_the_shapes() -> None:
    assert runners.world_title(cd.RoomsWorld()) == "rooms world"
    alt = cd.RoomsWorld(object_sets=experiments.ALTERNATIVE_OBJECT_SETS)
    assert runners.world_title(alt) == "rooms world (t vs l shapes)"


@pytest.mark.slow
def test_rooms_alt_figures_are_titled_with_the_shapes(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    titles: list[str] = []

    def record(*args: object, title: str = "", **kwargs: object) -> Path:
        titles.append(title)
        return tmp_path / "figure.png"

    monkeypatch.setattr(runners.plots, "test_room_heatmaps", record)
    monkeypatch.setattr(runners.plots, "level_metrics_figure", record)
    reproduce.run("rooms-alt", tmp_path, quick=True)
    assert len(titles) == 5  # heat maps and top level of both configurations, levels
    assert all(t.startswith("rooms world (t vs l shapes)") for t in titles), titles


# ------------------------------------------------------------ Ctrl-C
DRAW_LOOP = """
import os, random, signal, sys, threading
import context_discovery as cd
from context_discovery.reproduction import figures
from context_discovery.reproduction.console import draw
unraisable = []
sys.unraisablehook = lambda u: unraisable.append(u.exc_type.__name__)
traj = cd.simulate(cd.FourRooms(), 20_000, seed=1, observation="position")
random.seed(0)
outcomes = []
for i in range(int(sys.argv[1])):
    timer = threading.Timer(random.uniform(0.0, 0.3), os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        for k in range(3):
            draw(figures.fourrooms_figure, traj, f"{sys.argv[2]}/f{k}.png", title="x")
        timer.join()
        outcomes.append("finished")
    except KeyboardInterrupt:
        timer.join()
        outcomes.append("interrupted")
    except Exception as err:
        timer.join()
        outcomes.append(type(err).__name__)
print(" ".join(outcomes), "unraisable:", " ".join(unraisable))
"""


@pytest.mark.slow
def test_sigint_while_drawing_always_arrives_as_keyboard_interrupt(tmp_path: Path) -> None:
    """Matplotlib turned a Ctrl-C into a ValueError or dropped it in a
    finalizer ("Exception ignored"); console.draw holds it instead."""
    proc = subprocess.run([sys.executable, "-c", DRAW_LOOP, "12", str(tmp_path)], env=ENV,
                          capture_output=True, text=True, timeout=180, preexec_fn=default_sigint)
    assert proc.returncode == 0, proc.stderr
    outcomes, _, unraisable = proc.stdout.strip().partition(" unraisable:")
    assert outcomes.split() == ["interrupted"] * 12, proc.stdout
    assert unraisable.strip() == "", proc.stdout


FIGURE_STAGE = """
import sys
from context_discovery import cli
from context_discovery.reproduction import runners
real = runners.draw
def announce(*args, **kwargs):
    print("drawing", flush=True)
    return real(*args, **kwargs)
runners.draw = announce
sys.exit(cli.main(["reproduce", "fourrooms-partial", "--quick", "--quiet", "--out", sys.argv[1]]))
"""


@pytest.mark.parametrize("delay", [0.0, *(pytest.param(d, marks=pytest.mark.slow)
                                         for d in (0.05, 0.15, 0.3))])
def test_sigint_in_the_figure_stage_exits_130(tmp_path: Path, delay: float) -> None:
    proc = subprocess.Popen([sys.executable, "-c", FIGURE_STAGE, str(tmp_path)], env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint)
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "drawing"
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err == "context-discovery: interrupted\n"
    assert not (tmp_path / "fourrooms-partial" / "report.json").exists()
