"""``context-discovery reproduce``: run each experiment, draw its figures and
build its report (the schema of ``<out>/<experiment>/report.json``).

A report has ``experiment``, ``command``, ``quick``, ``seed``,
``package_version``, ``versions``, ``environment``, ``configuration``,
``counts``, ``summary``, ``metrics`` (the experiment's ``to_json()``),
``figures`` (name -> PNG file in the same directory) and ``seconds``
(``experiment``, ``stages``, ``figures``, ``total``).
"""

from __future__ import annotations

import gc
import os
import platform
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from ..files import write_json
from ..learning.evaluation import n_rows
from ..learning.hierarchy import HierarchicalTransitionModel
from ..worlds.grids import FourRooms, GridWorld
from ..worlds.rooms import DEFAULT_OBJECT_SETS, RoomsWorld
from ..worlds.simulation import Trajectory, simulate
from ..worlds.suite import SUITE, suite_worlds
from . import continuous as continuous_sensor
from . import experiments, suite
from . import figures as plots
from .baselines import check_dependencies
from .experiments import StageSeconds

__all__ = ["EXPERIMENTS", "HEATMAP_STEPS", "HEATMAP_STEPS_QUICK", "Console", "Report",
           "ReportSeconds", "run", "reproduce", "check_selection", "versions", "environment",
           "test_room_walks", "world_title", "fmt", "draw"]

PROG = "context-discovery"

#: ``reproduce`` experiments, in the order ``all`` runs them.
EXPERIMENTS: tuple[str, ...] = ("fourrooms", "fourrooms-partial", "rooms", "rooms-alt",
                                "continuous")

#: Experiments beyond the paper, run only when named (``all`` leaves them out:
#: the full suite takes about an hour on two cores).
SUITE_EXPERIMENTS: tuple[str, ...] = ("suite", "peers")

#: Steps of each test-room walk behind the heat maps (the paper: 500,000).
HEATMAP_STEPS = 500_000
#: The same with ``--quick``.
HEATMAP_STEPS_QUICK = 50_000


class Console:
    """Messages on stdout and progress bars (tqdm) on stderr: messages unless
    ``quiet``, bars only when stderr is a terminal and not ``quiet``."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.progress = (not quiet) and _isatty(sys.stderr)

    def say(self, message: str) -> None:
        if self.quiet:
            return
        if self.progress:
            from tqdm.auto import tqdm

            tqdm.write(message, file=sys.stdout)
        else:
            print(message, flush=True)

    def note(self, message: str) -> None:
        """A progress note on stderr (only on a terminal)."""
        if self.progress:
            from tqdm.auto import tqdm

            tqdm.write(message, file=sys.stderr)

    @contextmanager
    def bar(self, total: int, desc: str, unit: str = "it") -> Iterator[Callable[[int], None]]:
        """A progress bar; yields ``update(n)``."""
        if not self.progress:
            yield _ignore
            return
        from tqdm.auto import tqdm

        with tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr) as bar:
            yield bar.update


def draw(figure: Callable[..., Path], *args: Any, **kwargs: Any) -> Path:
    """``figure(*args, **kwargs)`` with Ctrl-C held until the figure is
    written and its objects are freed, then raised as KeyboardInterrupt.

    Matplotlib's C++ code calls back into Python while it draws: a
    KeyboardInterrupt raised in such a callback comes out as a ValueError
    ("Invalid affine transformation matrix"). A figure is also cyclic garbage
    whose weak-reference callbacks run whenever the collector happens to free
    it; a KeyboardInterrupt raised in one is printed as "Exception ignored"
    and dropped. Hence the collection here, while Ctrl-C is still held.
    Outside the main thread, or when SIGINT is not Python's default handler,
    the call is made as is."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        return figure(*args, **kwargs)
    held: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    try:
        path = figure(*args, **kwargs)
        gc.collect()
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if held:
        raise KeyboardInterrupt
    return path


def _ignore(n: int) -> None:
    """The update of a progress bar that is not shown."""


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def versions() -> dict[str, str]:
    """Versions of context-discovery, Python and the libraries behind the numbers."""
    import matplotlib
    import scipy
    import sklearn

    from .._native import __version__

    return {
        "context-discovery": str(__version__), "python": platform.python_version(),
        "numpy": np.__version__, "scipy": scipy.__version__,
        "scikit-learn": sklearn.__version__, "matplotlib": matplotlib.__version__,
    }


def environment() -> dict[str, Any]:
    """Where the numbers were measured: ``platform``, ``machine``, ``cpu_count``."""
    return {"platform": platform.platform(), "machine": platform.machine(),
            "cpu_count": os.cpu_count()}


def fmt(value: float | None, spec: str = ".3f") -> str:
    """A score for a message or title; ``-`` for None."""
    return "-" if value is None else format(value, spec)


@dataclass
class ReportSeconds:
    """Wall time: the experiment, its stages (summed over runs), the figures,
    and everything (set by :func:`reproduce`)."""

    experiment: float
    stages: StageSeconds
    figures: float
    total: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"experiment": self.experiment, "stages": self.stages.to_json(),
                "figures": self.figures, "total": self.total}


@dataclass
class Report:
    """One experiment's ``report.json``."""

    experiment: str
    quick: bool
    seed: int
    configuration: dict[str, Any]
    counts: dict[str, Any]
    summary: dict[str, Any]
    metrics: dict[str, Any]
    figures: dict[str, str]
    seconds: ReportSeconds
    headline: str
    #: More arguments of the command (the suite's ``--methods`` and ``--worlds``).
    arguments: tuple[str, ...] = ()

    @property
    def command(self) -> str:
        """The command that re-runs the experiment."""
        return " ".join([PROG, "reproduce", self.experiment] + (["--quick"] if self.quick else [])
                        + ([f"--seed {self.seed}"] if self.seed else []) + list(self.arguments))

    def to_json(self) -> dict[str, Any]:
        found = versions()
        return {
            "experiment": self.experiment, "command": self.command, "quick": self.quick,
            "seed": self.seed, "package_version": found["context-discovery"],
            "versions": found, "environment": environment(),
            "configuration": self.configuration, "counts": self.counts,
            "summary": self.summary, "metrics": self.metrics, "figures": self.figures,
            "seconds": self.seconds.to_json(),
        }


# ------------------------------------------------------------ four rooms
def _run_fourrooms(out: Path, quick: bool, seed: int, console: Console, n_jobs: int) -> Report:
    t0 = time.perf_counter()
    result = experiments.fourrooms_full(seed=seed, quick=quick)
    t_exp = time.perf_counter() - t0
    t1 = time.perf_counter()
    traj = result.trajectory
    fig = draw(
        plots.fourrooms_figure, traj, out / "fourrooms_full.png", world=FourRooms(),
        n_components=result.n_components,
        title=f"four rooms, fully observable: {traj.observations.max() + 1} states, "
              f"ARI {fmt(result.default)} against the rooms (paper Fig. 1)",
    )
    t_fig = time.perf_counter() - t1
    configuration = {"n_steps": result.n_steps, "seed": result.seed,
                     "n_components": result.n_components, "n_clusters": result.n_clusters,
                     "observation": "position", "scored": "per state, hallway cells left out"}
    counts = {"unique_observations": result.n_observations,
              "unique_transitions": result.n_transitions, "n_states": result.n_states}
    summary = {"ari_states": result.default,
               "variants": {k: v.ari_states for k, v in result.variants.items()},
               "paper": experiments.PAPER_FOURROOMS_FULL}
    return Report("fourrooms", quick, seed, configuration, counts, summary, result.to_json(),
                  {"fourrooms_full": fig.name},
                  ReportSeconds(t_exp, result.stage_seconds(), t_fig),
                  f"ARI {fmt(result.default)} (paper: four clean clusters)")


def _run_fourrooms_partial(out: Path, quick: bool, seed: int, console: Console,
                           n_jobs: int) -> Report:
    t0 = time.perf_counter()
    result = experiments.fourrooms_partial(seed=seed, quick=quick)
    t_exp = time.perf_counter() - t0
    t1 = time.perf_counter()
    world, model, train = FourRooms(), result.model, result.train
    flat_ari = result.flat["njw"].ari
    top = result.levels[-1]
    figures = {
        "fourrooms_partial": draw(
            plots.fourrooms_figure, train, out / "fourrooms_partial.png", world=world,
            title=f"four rooms, 3x3 observations: {np.unique(train.observations).size} "
                  f"observations, flat spectral clustering ARI {fmt(flat_ari)} (paper Fig. 2)",
        ).name,
        "hierarchy_top_units": draw(
            plots.trajectory_heatmaps, model, result.test, out / "hierarchy_top_units.png",
            layout=world.layout, levels=[n_rows(model) - 1],
            units_per_level=result.n_clusters[-1],
            title=f"four rooms, 3x3 observations: the hierarchy's top-level units on a "
                  f"held-out walk (ARI {fmt(top.ari)})",
        ).name,
    }
    t_fig = time.perf_counter() - t1
    configuration = {
        "n_steps": result.n_steps, "seed": result.seed, "test_seed": result.test_seed,
        "observation": "neighborhood", "flat": {"n_components": 4, "n_clusters": 4},
        "hierarchy": {"n_clusters": list(result.n_clusters)},
    }
    counts = {"unique_observations": result.n_observations,
              "unique_transitions": result.levels[0].size.n_nodes,
              "events_per_level": [lv.size.n_events for lv in result.levels]}
    summary = {
        "flat_ari": {k: v.ari for k, v in result.flat.items()},
        "flat_accuracy": {k: v.accuracy for k, v in result.flat.items()},
        "hierarchy_top_ari": top.ari, "hierarchy_top_accuracy": top.accuracy,
        "paper": experiments.PAPER_FOURROOMS_PARTIAL,
    }
    return Report("fourrooms-partial", quick, seed, configuration, counts, summary,
                  result.to_json(), figures, ReportSeconds(t_exp, result.stage_seconds(), t_fig),
                  f"flat ARI {fmt(flat_ari)}, hierarchy top-level ARI {fmt(top.ari)}")


# ------------------------------------------------------------ rooms world
def world_title(world: RoomsWorld) -> str:
    """``rooms world``, naming the room types when the shapes are not the
    default ones, e.g. ``rooms world (t vs l shapes)``."""
    if world.object_sets == {k: tuple(v) for k, v in DEFAULT_OBJECT_SETS.items()}:
        return "rooms world"
    return f"rooms world ({' vs '.join(world.room_types)} shapes)"


def test_room_walks(world: RoomsWorld, seed: int, n_steps: int, console: Console
                    ) -> tuple[list[GridWorld], list[Trajectory]]:
    """One fixed test room per room type (``world.sample_room(type, seed)``)
    and a walk of ``n_steps`` in each (seeds ``seed + 1``, ``seed + 2``, ...)."""
    rooms = [world.sample_room(t, seed=seed) for t in range(len(world.room_types))]
    walks = []
    with console.bar(len(rooms) * n_steps, "test-room walks", unit="step") as update:
        for k, room in enumerate(rooms):
            walks.append(simulate(room, n_steps, seed=seed + 1 + k))
            update(n_steps)
    return rooms, walks


def _rooms_figures(result: experiments.RoomsResult, models: dict[str, HierarchicalTransitionModel],
                   rooms: list[GridWorld], walks: list[Trajectory], out: Path,
                   title: str) -> dict[str, str]:
    """The test rooms, the heat maps of each configuration's first model and
    the per-level scores."""
    n_steps = len(walks[0])
    figures = {"test_rooms": draw(plots.test_rooms_figure, rooms, out / "test_rooms.png").name}
    for name, model in models.items():
        summary = result.configs[name].summary()
        accuracy = summary["top_accuracy_informed"]["median"]
        n_runs = sum(r.top.accuracy_informed is not None for r in result.configs[name].runs)
        label = "defaults" if name == "default" else "paper's settings"
        figures[f"heatmaps_{name}"] = draw(
            plots.test_room_heatmaps, model, walks, rooms, out / f"heatmaps_{name}.png",
            title=f"{title}, {label}: where the robot is while a unit is active "
                  f"({n_steps:,}-step walks in each test room)",
        ).name
        figures[f"top_level_{name}"] = draw(
            plots.test_room_heatmaps, model, walks, rooms, out / f"top_level_{name}.png",
            levels=[n_rows(model) - 1],
            title=f"{title}, {label}: the top level's two units in the two test rooms "
                  f"(held-out accuracy {fmt(accuracy)}, median of {n_runs} seeds)",
        ).name
    figures["levels"] = draw(
        plots.level_metrics_figure, result.to_json(), out / "levels.png",
        title=f"{title}: per-level context accuracy and bits per step (held-out walks)",
    ).name
    return figures


def _rooms_counts(result: experiments.RoomsResult) -> dict[str, Any]:
    configs = result.configs
    first = next(iter(configs.values())).runs
    return {
        "unique_observations": first[0].n_observations,
        "unique_transitions": first[0].n_transitions,
        "paper": experiments.PAPER_ROOMS,
        "events_per_level": {name: [[lv.size.n_events for lv in r.levels] for r in cfg.runs]
                             for name, cfg in configs.items()},
        "nodes_per_level": {name: [[lv.size.n_nodes for lv in r.levels] for r in cfg.runs]
                            for name, cfg in configs.items()},
        "per_seed": [{"seed": r.train_seed, "unique_observations": r.n_observations,
                      "unique_transitions": r.n_transitions, "rooms": r.n_rooms_train}
                     for r in first],
    }


def _run_rooms(out: Path, quick: bool, seed: int, console: Console, n_jobs: int,
               experiment: str = "rooms") -> Report:
    """The rooms world; ``rooms-alt`` is the same experiment with the other
    object sets (:data:`experiments.ALTERNATIVE_OBJECT_SETS`), to show the
    defaults are not tuned to the default shapes."""
    seeds = [s + seed for s in experiments.TRAIN_SEEDS]
    object_sets = experiments.ALTERNATIVE_OBJECT_SETS if experiment == "rooms-alt" else None
    first_models: dict[str, HierarchicalTransitionModel] = {}  # each configuration's first

    def keep_first(name: str, train_seed: int, model: HierarchicalTransitionModel) -> None:
        first_models.setdefault(name, model)

    t0 = time.perf_counter()
    result = experiments.rooms(seeds=seeds, quick=quick, object_sets=object_sets,
                               progress=console.note if console.progress else None,
                               on_fit=keep_first, n_jobs=n_jobs)
    t_exp = time.perf_counter() - t0
    t1 = time.perf_counter()
    world = RoomsWorld(object_sets=result.object_sets)
    heat_steps = HEATMAP_STEPS_QUICK if quick else HEATMAP_STEPS
    rooms, walks = test_room_walks(world, seed, heat_steps, console)
    figures = _rooms_figures(result, first_models, rooms, walks, out, world_title(world))
    t_fig = time.perf_counter() - t1
    configs = result.configs
    configuration = {
        "n_steps": result.n_steps, "test_steps": result.test_steps, "seeds": result.seeds,
        "test_seeds": result.test_seeds, "object_sets": result.object_sets,
        "models": {name: cfg.runs[0].params for name, cfg in configs.items()},
        "heatmaps": {"test_room_seed": seed,
                     "walk_seeds": [seed + 1 + k for k in range(len(rooms))],
                     "walk_steps": heat_steps,
                     "model_train_seed": next(iter(configs.values())).runs[0].train_seed},
    }
    summary = {name: cfg.summary() for name, cfg in configs.items()}
    headline = "; ".join(
        f"{name} top-level accuracy {fmt(s['top_accuracy_informed']['median'])} "
        f"[{fmt(s['top_accuracy_informed']['min'])}, {fmt(s['top_accuracy_informed']['max'])}]"
        for name, s in summary.items())
    return Report(experiment, quick, seed, configuration, _rooms_counts(result), summary,
                  result.to_json(), figures, ReportSeconds(t_exp, result.stage_seconds(), t_fig),
                  headline)


def _run_rooms_alt(out: Path, quick: bool, seed: int, console: Console, n_jobs: int) -> Report:
    return _run_rooms(out, quick, seed, console, n_jobs, experiment="rooms-alt")


# ------------------------------------------------------------ continuous sensor
def _run_continuous(out: Path, quick: bool, seed: int, console: Console, n_jobs: int) -> Report:
    """The range-sensor world through a codebook into the hierarchy (no figure)."""
    t0 = time.perf_counter()
    seeds = [s + seed for s in continuous_sensor.HELD_OUT_SEEDS]
    result = continuous_sensor.continuous(seeds=seeds, quick=quick,
                                          log=console.note if console.progress else None,
                                          n_jobs=n_jobs)
    t_exp = time.perf_counter() - t0
    stages = StageSeconds(fit=sum(r.seconds.get("fit", 0.0) for r in result.runs))
    configuration = {"n_steps": result.n_steps, "test_steps": result.test_steps,
                     "seeds": result.seeds, "test_seeds": result.test_seeds,
                     "configurations": result.configurations}
    counts = {"episodes": {f"{r.configuration} seed {r.seed}": [r.n_train_episodes,
                                                                 r.n_test_episodes]
                           for r in result.runs},
              "codes_used": {f"{r.configuration} seed {r.seed}": r.n_codes_used
                             for r in result.runs}}
    accuracy = result.summary["default"]["accuracy"]
    headline = (f"default top-level accuracy {fmt(accuracy['median'])} "
                f"[{fmt(accuracy['min'])}, {fmt(accuracy['max'])}]")
    return Report("continuous", quick, seed, configuration, counts, result.summary,
                  result.to_json(), {}, ReportSeconds(t_exp, stages, 0.0), headline)


# ------------------------------------------------------------ the world suite
def _suite_report(experiment: str, quick: bool, seed: int, runs: list[suite.SuiteRun],
                  extra: dict[str, Any], seconds: float, headline: str,
                  selection: suite.SuiteSelection) -> Report:
    configuration = {"n_steps": runs[0].n_steps, "test_steps": runs[0].test_steps,
                     "methods": sorted({r.method for r in runs}),
                     # the worlds run (describing every world would draw the whole family)
                     "worlds": {w.name: {"split": w.split, "description": w.description,
                                         "n_contexts": w.n_contexts}
                                for w in suite_worlds(names=list(dict.fromkeys(
                                    r.world for r in runs)))}}
    summary = suite.summarize(runs)
    counts = {"runs": len(runs)}
    metrics = {"runs": [r.to_json() for r in runs], **extra}
    return Report(experiment, quick, seed, configuration, counts, summary, metrics, {},
                  ReportSeconds(seconds, StageSeconds(fit=sum(r.seconds_fit for r in runs)),
                                0.0), headline, selection.arguments())


def _defaults_headline(runs: list[suite.SuiteRun]) -> str:
    """One line on the defaults' runs (or on the runs when the defaults were
    not selected): accuracy over the runs that have one, contexts right."""
    # without the defaults: every method's runs but the reference's (the
    # ceiling), unless the reference is all that ran
    ours = ([r for r in runs if r.method == "defaults"]
            or [r for r in runs if not r.reference] or runs)
    name = ("defaults" if ours[0].method == "defaults"
            else ", ".join(sorted({r.method for r in ours})))
    acc = [r.accuracy for r in ours if r.accuracy is not None]
    right = np.mean([r.n_contexts_found == r.n_contexts_true for r in ours])
    scored = (f"accuracy median {fmt(float(np.median(acc)))} [min {fmt(min(acc))}] over "
              f"worlds x seeds" if acc else "no run with hidden contexts to score")
    return f"{name}: {scored}, contexts found right in {right:.0%} of runs"


def _run_suite(out: Path, quick: bool, seed: int, console: Console, n_jobs: int,
               selection: suite.SuiteSelection) -> Report:
    """The worlds of the suite (defaults, paper, flat spectral, or the
    methods selected) and, over the whole suite with the defaults, the
    sample efficiency on the paper's world."""
    t0 = time.perf_counter()
    say = console.note if console.progress else None
    n, test, seeds = (200_000, 100_000, 1) if quick else (10_000_000, 1_000_000, 5)
    methods = selection.methods_or(suite.SUITE_METHODS)
    runs = suite.run_suite(selection.world_list(), methods, n_steps=n, test_steps=test,
                           seeds=seeds, progress=say, n_jobs=n_jobs)
    extra: dict[str, Any] = {}
    figure = None
    if selection.worlds is None and "defaults" in methods:
        lengths = suite.TRAINING_LENGTHS[:2] if quick else suite.TRAINING_LENGTHS
        efficiency = suite.sample_efficiency(SUITE["paper"], lengths, seeds=seeds,
                                             test_steps=test, progress=say, n_jobs=n_jobs)
        extra["sample_efficiency"] = [r.to_json() for r in efficiency]
        figure = draw(plots.sample_efficiency_figure, [r.n_steps for r in efficiency],
                      [r.accuracy for r in efficiency], out / "sample_efficiency.png",
                      title="the paper's world, defaults: held-out accuracy against training "
                            "length", target=0.95)
    report = _suite_report("suite", quick, seed, runs, extra, time.perf_counter() - t0,
                           _defaults_headline(runs), selection)
    if figure is not None:
        report.figures["sample_efficiency"] = figure.name
    return report


def _run_peers(out: Path, quick: bool, seed: int, console: Console, n_jobs: int,
               selection: suite.SuiteSelection) -> Report:
    """The defaults and the peers (HMMs, cloned HMM, flat spectral), or the
    methods selected, on every world (or those selected), one seed, 1M
    training steps (the HMMs take minutes at 10M)."""
    t0 = time.perf_counter()
    n, test = (50_000, 50_000) if quick else (1_000_000, 200_000)
    runs = suite.run_suite(selection.world_list(), selection.methods_or(suite.PEER_METHODS),
                           n_steps=n, test_steps=test, seeds=1,
                           progress=console.note if console.progress else None, n_jobs=n_jobs)
    return _suite_report("peers", quick, seed, runs, {}, time.perf_counter() - t0,
                         _defaults_headline(runs), selection)


_RUNNERS: dict[str, Callable[[Path, bool, int, Console, int], Report]] = {
    "fourrooms": _run_fourrooms,
    "fourrooms-partial": _run_fourrooms_partial,
    "rooms": _run_rooms,
    "rooms-alt": _run_rooms_alt,
    "continuous": _run_continuous,
}

_SUITE_RUNNERS: dict[str, Callable[[Path, bool, int, Console, int, suite.SuiteSelection],
                                   Report]] = {"suite": _run_suite, "peers": _run_peers}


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
