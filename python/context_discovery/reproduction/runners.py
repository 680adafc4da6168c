"""The runners of ``context-discovery reproduce``: each runs one experiment
(:mod:`~context_discovery.reproduction.experiments`,
:mod:`~context_discovery.reproduction.continuous`,
:mod:`~context_discovery.reproduction.suite`), draws its figures into the
experiment's directory and returns its
:class:`~context_discovery.reproduction.report.Report` (not written).
:mod:`~context_discovery.reproduction.reproduce` says which runner runs which
experiment.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..learning.evaluation import n_rows
from ..learning.hierarchy import HierarchicalTransitionModel
from ..worlds.grids import FourRooms, GridWorld
from ..worlds.rooms import DEFAULT_OBJECT_SETS, RoomsWorld
from ..worlds.simulation import Trajectory, simulate
from ..worlds.suite import SUITE, suite_worlds
from . import continuous as continuous_sensor
from . import experiments, suite
from . import figures as plots
from .console import Console, draw, fmt
from .experiments import StageSeconds
from .report import Report, ReportSeconds

__all__ = ["HEATMAP_STEPS", "HEATMAP_STEPS_QUICK", "fourrooms_report",
           "fourrooms_partial_report", "rooms_report", "rooms_alt_report", "continuous_report",
           "suite_report", "peers_report", "world_title", "test_room_walks"]

#: Steps of each test-room walk behind the heat maps (the paper: 500,000).
HEATMAP_STEPS = 500_000
#: The same with ``--quick``.
HEATMAP_STEPS_QUICK = 50_000


# ------------------------------------------------------------ four rooms
def fourrooms_report(out: Path, quick: bool, seed: int, console: Console, n_jobs: int) -> Report:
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


def fourrooms_partial_report(out: Path, quick: bool, seed: int, console: Console,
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


def rooms_report(out: Path, quick: bool, seed: int, console: Console, n_jobs: int,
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


def rooms_alt_report(out: Path, quick: bool, seed: int, console: Console, n_jobs: int) -> Report:
    return rooms_report(out, quick, seed, console, n_jobs, experiment="rooms-alt")


# ------------------------------------------------------------ continuous sensor
def continuous_report(out: Path, quick: bool, seed: int, console: Console, n_jobs: int) -> Report:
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
def _from_suite_runs(experiment: str, quick: bool, seed: int, runs: list[suite.SuiteRun],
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


def suite_report(out: Path, quick: bool, seed: int, console: Console, n_jobs: int,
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
    report = _from_suite_runs("suite", quick, seed, runs, extra, time.perf_counter() - t0,
                           _defaults_headline(runs), selection)
    if figure is not None:
        report.figures["sample_efficiency"] = figure.name
    return report


def peers_report(out: Path, quick: bool, seed: int, console: Console, n_jobs: int,
               selection: suite.SuiteSelection) -> Report:
    """The defaults and the peers (HMMs, cloned HMM, flat spectral), or the
    methods selected, on every world (or those selected), one seed, 1M
    training steps (the HMMs take minutes at 10M)."""
    t0 = time.perf_counter()
    n, test = (50_000, 50_000) if quick else (1_000_000, 200_000)
    runs = suite.run_suite(selection.world_list(), selection.methods_or(suite.PEER_METHODS),
                           n_steps=n, test_steps=test, seeds=1,
                           progress=console.note if console.progress else None, n_jobs=n_jobs)
    return _from_suite_runs("peers", quick, seed, runs, {}, time.perf_counter() - t0,
                         _defaults_headline(runs), selection)
