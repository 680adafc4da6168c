"""``context-discovery reproduce``: which experiments there are and which
runner runs each (:mod:`~context_discovery.reproduction.runners`), the
checks made before any output, and the loop that runs the experiments and
writes each one's ``report.json`` (:mod:`~context_discovery.reproduction.report`)
beside its figures.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

from ..errors import InvalidParameterError
from ..files import write_json
from . import runners, suite
from .baselines import check_dependencies

# the names the command line (cli/) and the report page of the docs take from
# here; they are documented where they are defined
from .console import Console, draw, fmt  # noqa: F401
from .report import PROG, Report, ReportSeconds, environment, versions  # noqa: F401
from .runners import HEATMAP_STEPS, test_room_walks  # noqa: F401

__all__ = ["EXPERIMENTS", "SUITE_EXPERIMENTS", "run", "reproduce", "check_selection"]

#: ``reproduce`` experiments, in the order ``all`` runs them.
EXPERIMENTS: tuple[str, ...] = ("fourrooms", "fourrooms-partial", "rooms", "rooms-alt",
                                "continuous")

#: Experiments beyond the paper, run only when named (``all`` leaves them out:
#: the full suite takes about an hour on two cores).
SUITE_EXPERIMENTS: tuple[str, ...] = ("suite", "peers")

_RUNNERS: dict[str, Callable[[Path, bool, int, Console, int], Report]] = {
    "fourrooms": runners.fourrooms_report,
    "fourrooms-partial": runners.fourrooms_partial_report,
    "rooms": runners.rooms_report,
    "rooms-alt": runners.rooms_alt_report,
    "continuous": runners.continuous_report,
}

_SUITE_RUNNERS: dict[str, Callable[[Path, bool, int, Console, int, suite.SuiteSelection],
                                   Report]] = {"suite": runners.suite_report,
                                               "peers": runners.peers_report}


def run(experiment: str, out: Path, quick: bool = False, seed: int = 0,
        console: Console | None = None, n_jobs: int = 1,
        selection: suite.SuiteSelection | None = None) -> Report:
    """Run one experiment, write its figures into ``out`` (an existing
    directory) and return its report (not written). ``n_jobs``: the
    experiment's independent runs at once (rooms, rooms-alt, continuous;
    :func:`~context_discovery.reproduction.sweep.sweep`), the same report
    whatever it is. ``selection``: the methods and worlds of ``suite`` and
    ``peers`` (None: all of them).

    Raises
    ------
    InvalidParameterError
        For a ``selection`` given to an experiment that is not of the suite.
    """
    console = console or Console(quiet=True)
    check_selection([experiment], selection)
    if experiment in _SUITE_RUNNERS:
        return _SUITE_RUNNERS[experiment](out, quick, seed, console, n_jobs,
                                          selection or suite.SuiteSelection())
    return _RUNNERS[experiment](out, quick, seed, console, n_jobs)


#: The methods ``suite`` and ``peers`` run when ``--methods`` is not given.
_DEFAULT_METHODS: dict[str, tuple[str, ...]] = {"suite": suite.SUITE_METHODS,
                                                "peers": suite.PEER_METHODS}


def check_selection(names: Sequence[str], selection: suite.SuiteSelection | None) -> None:
    """The checks ``reproduce`` makes before any output: raise
    :class:`~context_discovery.errors.InvalidParameterError` when
    ``selection`` selects something and an experiment of ``names`` is not
    of the suite, or when a method the suite experiments of ``names`` would
    run needs an optional dependency that is not installed (hmmlearn)."""
    selected = selection is not None and selection != suite.SuiteSelection()
    others = [n for n in names if n not in _SUITE_RUNNERS]
    if selected and others:
        raise InvalidParameterError(
            f"--methods and --worlds select within {' and '.join(SUITE_EXPERIMENTS)}, not "
            f"{', '.join(others)}")
    for name in names:
        if name not in _SUITE_RUNNERS:
            continue
        if selection is not None and selection.methods is not None:
            check_dependencies(selection.methods, "--methods")
        else:
            check_dependencies(_DEFAULT_METHODS[name], f"reproduce {name}, default method(s)")


def reproduce(names: Sequence[str], root: Path, quick: bool, seed: int,
              console: Console, n_jobs: int = 1,
              selection: suite.SuiteSelection | None = None) -> list[Path]:
    """Run the experiments ``names`` and write ``root/<name>/report.json``
    and the figures, making ``root`` and its per-experiment directories
    (``selection``: see :func:`run`). Returns the reports written."""
    check_selection(names, selection)
    written = []
    t_all = time.perf_counter()
    with console.bar(len(names), "reproduce", unit="experiment") as update:
        for name in names:
            out = root / name
            out.mkdir(parents=True, exist_ok=True)
            t0 = time.perf_counter()
            report = run(name, out, quick, seed, console, n_jobs, selection)
            report.seconds.total = time.perf_counter() - t0
            path = write_json(out / "report.json", report.to_json())
            written.append(path)
            console.say(f"{name}: {report.headline} ({report.seconds.total:.1f} s) -> {path}")
            update(1)
    if len(names) > 1:
        console.say(f"all done in {time.perf_counter() - t_all:.1f} s -> {root}")
    return written
