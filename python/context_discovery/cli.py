"""The ``context-discovery`` command line.

::

    context-discovery reproduce [fourrooms|fourrooms-partial|rooms|all] [--quick]
    context-discovery simulate WORLD --steps N --out FILE.npz
    context-discovery fit FILE.npz --out MODEL.npz
    context-discovery evaluate MODEL.npz FILE.npz
    context-discovery plot MODEL.npz FILE.npz

Every subcommand takes ``--help``, ``--seed``, ``--out`` and ``--quiet``.
Progress bars (tqdm, on stderr) appear only when stderr is a terminal and
``--quiet`` is not given. A user mistake (unknown world, missing or corrupt
file, bad number) prints one line ``context-discovery: error: ...`` on stderr
and exits with status 2, without a traceback; set the environment variable
``CONTEXT_DISCOVERY_DEBUG=1`` to see the traceback anyway.

``reproduce`` writes, per experiment, ``<out>/<experiment>/report.json`` and
the figures (PNG). The report holds the configuration, the seed, the package
and library versions, the counts (unique observations, unique transitions,
events per level), every metric the experiment computes and the wall time of
each stage. JSON and PNG files are written atomically.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from .files import write_json

__all__ = ["main", "build_parser", "EXPERIMENTS"]

PROG = "context-discovery"

#: ``reproduce`` experiments, in the order ``all`` runs them.
EXPERIMENTS: tuple[str, ...] = ("fourrooms", "fourrooms-partial", "rooms", "rooms-alt")

#: Worlds ``simulate`` knows by name (anything else must be an ASCII map file).
WORLDS: tuple[str, ...] = ("fourrooms", "rooms")

#: Steps of each test-room walk behind the heat maps (the paper: 500,000).
HEATMAP_STEPS = 500_000
HEATMAP_STEPS_QUICK = 50_000


class UserError(Exception):
    """A mistake of the user's: reported in one line, exit status 2."""


class _Exit(Exception):
    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and that never calls
    ``sys.exit`` itself (so :func:`main` can return the status)."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{PROG}: error: {_one_line(message)} (see --help)\n")
        raise _Exit(2)

    def exit(self, status: int = 0, message: str | None = None) -> NoReturn:
        if message:
            sys.stderr.write(message)
        raise _Exit(status)


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


# ------------------------------------------------------------ argument types
def _parse_int(text: str) -> int:
    text = text.strip()
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not math.isfinite(value) or not value.is_integer():
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}")
    return int(value)


def positive_int(text: str) -> int:
    """An integer >= 1 (``10_000_000`` and ``1e7`` are accepted)."""
    value = _parse_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def seed_int(text: str) -> int:
    """A seed: an integer in ``[0, 2**64 - 1]``."""
    value = _parse_int(text)
    if not 0 <= value < 2**64:
        raise argparse.ArgumentTypeError(f"a seed must be in [0, 2**64 - 1], got {text!r}")
    return value


def int_list(text: str) -> tuple[int, ...]:
    """Comma-separated positive integers, e.g. ``30,30,2``."""
    parts = [p for p in text.replace(" ", "").split(",") if p]
    if not parts:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}")
    return tuple(positive_int(p) for p in parts)


# ------------------------------------------------------------ output helpers
class _Console:
    """Messages on stdout and progress bars on stderr, as the flags say."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.progress = (not quiet) and _isatty(sys.stderr)

    def say(self, message: str) -> None:
        if not self.quiet:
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
    def bar(self, total: int, desc: str, unit: str = "it") -> Iterator[Callable[..., None]]:
        if not self.progress:
            yield lambda *a, **k: None
            return
        from tqdm.auto import tqdm

        with tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr) as bar:

            def update(n: int = 1, **postfix: Any) -> None:
                if postfix:
                    bar.set_postfix(**postfix, refresh=False)
                bar.update(n)

            yield update


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _versions() -> dict[str, str]:
    import matplotlib
    import scipy
    import sklearn

    from ._native import __version__

    return {
        "context-discovery": str(__version__),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "scikit-learn": sklearn.__version__,
        "matplotlib": matplotlib.__version__,
    }


def _environment() -> dict[str, Any]:
    return {"platform": platform.platform(), "machine": platform.machine(),
            "cpu_count": os.cpu_count()}


# ------------------------------------------------------------ loading inputs
def _load_trajectory(path: str) -> Any:
    from .worlds.simulation import Trajectory

    p = Path(path)
    if p.is_dir():
        raise UserError(f"{path} is a directory, not a trajectory file")
    return Trajectory.load(p)


def _load_model(path: str) -> Any:
    from .learning.hierarchy import HierarchicalTransitionModel

    return HierarchicalTransitionModel.load(path)


def _world(name: str) -> Any:
    from .worlds import FourRooms, GridWorld, RoomsWorld

    if name == "fourrooms":
        return FourRooms()
    if name == "rooms":
        return RoomsWorld()
    p = Path(name)
    if p.is_file():
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise UserError(f"{name} is not a text file with an ASCII map") from None
        return GridWorld.from_ascii(text, name=p.stem)
    raise UserError(
        f"unknown world {name!r}: use one of {', '.join(WORLDS)} or the path of an ASCII map "
        "file ('#' wall, '.' free)"
    )


# ------------------------------------------------------------ simulate
def cmd_simulate(args: argparse.Namespace) -> int:
    from .worlds.simulation import simulate

    con = _Console(args.quiet)
    world = _world(args.world)
    t0 = time.perf_counter()
    traj = simulate(world, args.steps, seed=args.seed, observation=args.observation,
                    progress=con.progress)
    path = traj.save(args.out)
    con.say(
        f"simulated {len(traj):,} steps in {args.world} ({args.observation}, seed {args.seed}) "
        f"in {time.perf_counter() - t0:.1f} s: {np.unique(traj.observations).size} unique "
        f"observations, {int(traj.room_ids.max()) + 1} room(s) -> {path}"
    )
    return 0


# ------------------------------------------------------------ fit
def _make_model(args: argparse.Namespace) -> Any:
    from .learning.hierarchy import HierarchicalTransitionModel

    if args.paper:
        model = HierarchicalTransitionModel.paper(random_state=int(args.seed % 2**32))
        if args.n_clusters is not None:
            model.set_params(n_clusters=args.n_clusters)
        return model
    model = HierarchicalTransitionModel(random_state=int(args.seed % 2**32))
    if args.n_clusters is not None:
        model.set_params(n_clusters=args.n_clusters)
    return model


def _fit(model: Any, observations: Any, con: _Console, desc: str = "fit") -> Any:
    n_levels = len(tuple(model.get_params()["n_clusters"]))
    with con.bar(n_levels, desc, unit="level") as update:
        model.fit(observations, progress=lambda level, total: update(1))
    return model


def cmd_fit(args: argparse.Namespace) -> int:
    con = _Console(args.quiet)
    traj = _load_trajectory(args.trajectory)
    model = _make_model(args)
    t0 = time.perf_counter()
    _fit(model, traj.observations, con)
    seconds = time.perf_counter() - t0
    path = model.save(args.out)
    events = ", ".join(str(int(v)) for v in model.n_events_)
    con.say(
        f"fitted {model.n_levels_} levels on {len(traj):,} steps in {seconds:.1f} s "
        f"(events per level: {events}) -> {path}"
    )
    return 0


# ------------------------------------------------------------ evaluate
def evaluate_units(
    model: Any, traj: Any, train: Any = None
) -> dict[str, Any]:
    """Per-level metrics of a fitted model on a trajectory: one-to-one context
    accuracy on every step with a context and, in the rooms world, on
    informed in-room steps (:func:`metrics.informed_mask`, type-specific
    observations taken from this trajectory); many-to-one purity; ARI and NMI
    against the context; and, with a training trajectory, bits per step of
    next-observation prediction (flat vs conditioned on the level's unit)."""
    from .learning import metrics

    t0 = time.perf_counter()
    units = model.transform(traj.observations)
    t_transform = time.perf_counter() - t0
    ctx = np.asarray(traj.context, dtype=np.int64)
    in_ctx = ctx >= 0
    rooms_world = np.unique(np.asarray(traj.room_ids)).shape[0] > 1
    informed = metrics.informed_mask(traj) if rooms_world else None
    level_bits = None
    if train is not None:
        level_bits = metrics.score_or_none(
            metrics.bits_per_level, train.observations, model.transform(train.observations),
            traj.observations, units,
        )
    levels = []
    t1 = time.perf_counter()
    for li in range(model.n_levels_):
        u = units[li]
        row: dict[str, Any] = {
            "level": li,
            "n_units": int(model.levels_[li].n_units),
            "n_nodes": int(model.levels_[li].pairs.shape[0]),
            "n_events_fit": int(model.n_events_[li]),
            "n_unit_changes": int(np.count_nonzero(np.diff(u) != 0)
                                  + (u[0] >= 0 if u.size else 0)),
            "coverage": float(np.mean(u >= 0)) if u.size else 0.0,
            "accuracy": metrics.score_or_none(metrics.context_accuracy, u, ctx, in_ctx),
            "purity": metrics.score_or_none(metrics.context_purity, u, ctx, in_ctx),
            "ari": metrics.score_or_none(metrics.adjusted_rand, u, ctx, in_ctx),
            "nmi": metrics.score_or_none(metrics.normalized_mutual_info, u, ctx, in_ctx),
        }
        if informed is not None:
            row["accuracy_informed"] = metrics.score_or_none(
                metrics.context_accuracy, u, ctx, informed
            )
        if train is not None:
            row["bits"] = None if level_bits is None else level_bits[li]
        levels.append(row)
    return {
        "n_steps": len(traj),
        "world": getattr(traj, "world", ""),
        "observation": getattr(traj, "observation", ""),
        "trajectory_seed": int(getattr(traj, "seed", 0)),
        "n_observations": int(np.unique(traj.observations).shape[0]),
        "n_contexts": int(np.unique(ctx[in_ctx]).shape[0]) if in_ctx.any() else 0,
        "informed_fraction": (float(informed.sum() / max(int(in_ctx.sum()), 1))
                              if informed is not None else None),
        "levels": levels,
        "seconds": {"transform": t_transform, "score": time.perf_counter() - t1},
    }


def _fmt(v: Any, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def cmd_evaluate(args: argparse.Namespace) -> int:
    from .learning.persistence import read_metadata

    con = _Console(args.quiet)
    model = _load_model(args.model)
    traj = _load_trajectory(args.trajectory)
    train = _load_trajectory(args.train) if args.train else None
    result = evaluate_units(model, traj, train)
    meta = read_metadata(args.model)
    report = {
        "command": "evaluate",
        "model": os.fspath(args.model),
        "trajectory": os.fspath(args.trajectory),
        "train": args.train,
        "seed": args.seed,
        "model_params": meta.get("params"),
        "versions": _versions(),
        **result,
    }
    Path(args.out).mkdir(parents=True, exist_ok=True)  # atomic_write makes no directories
    path = write_json(Path(args.out) / "metrics.json", report)
    header = f"{'level':>5} {'units':>5} {'changes':>9} {'accuracy':>8} {'informed':>8} " \
             f"{'purity':>6} {'ARI':>6} {'NMI':>6}"
    if train is not None:
        header += f" {'bits flat':>9} {'bits cond':>9}"
    lines = [header]
    for row in result["levels"]:
        line = (f"{row['level']:>5} {row['n_units']:>5} {row['n_unit_changes']:>9} "
                f"{_fmt(row['accuracy']):>8} {_fmt(row.get('accuracy_informed')):>8} "
                f"{_fmt(row['purity']):>6} {_fmt(row['ari']):>6} {_fmt(row['nmi']):>6}")
        if train is not None:
            bits = row.get("bits") or {}
            line += f" {_fmt(bits.get('flat')):>9} {_fmt(bits.get('conditioned')):>9}"
        lines.append(line)
    print("\n".join(lines), flush=True)
    con.say(f"-> {path}")
    return 0


# ------------------------------------------------------------ plot
def _test_rooms(world: Any, seed: int, n_steps: int, con: _Console) -> tuple[list, list]:
    from .worlds.simulation import simulate

    rooms = [world.sample_room(t, seed=seed) for t in range(len(world.room_types))]
    walks = []
    with con.bar(len(rooms) * n_steps, "test-room walks", unit="step") as update:
        for k, room in enumerate(rooms):
            walks.append(simulate(room, n_steps, seed=seed + 1 + k))
            update(n_steps)
    return rooms, walks


def cmd_plot(args: argparse.Namespace) -> int:
    from .reproduction import figures as plots
    from .worlds import FourRooms, RoomsWorld

    con = _Console(args.quiet)
    model = _load_model(args.model)
    traj = _load_trajectory(args.trajectory)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)  # atomic_write makes no directories
    levels = _levels_arg(args.levels, model.n_levels_)
    written = []
    layout = FourRooms().layout if traj.world == "fourrooms" else None
    names = RoomsWorld().room_types if traj.world == "rooms" else None
    with con.bar(1, "plot") as update:
        written.append(plots.trajectory_heatmaps(
            model, traj, out / "heatmaps_trajectory.png", layout=layout, levels=levels,
            units_per_level=args.units_per_level,
            context_names=[f"{n}-rooms" for n in names] if names else None,
            title=f"where the robot is while a unit is active ({Path(args.trajectory).name})",
        ))
        update(1)
    if traj.world == "rooms" and args.steps > 0:
        world = RoomsWorld()
        rooms, walks = _test_rooms(world, args.seed, args.steps, con)
        written.append(plots.test_rooms_figure(rooms, out / "test_rooms.png"))
        written.append(plots.test_room_heatmaps(
            model, walks, rooms, out / "heatmaps.png", levels=levels,
            units_per_level=args.units_per_level,
            title=f"test rooms, {args.steps:,}-step walks: where the robot is while a unit "
                  "is active",
        ))
        written.append(plots.test_room_heatmaps(
            model, walks, rooms, out / "heatmaps_top.png", levels=[model.n_levels_ - 1],
            title="top level: the two units",
        ))
    for p in written:
        con.say(f"-> {p}")
    return 0


def _levels_arg(text: str | None, n_levels: int) -> list[int] | None:
    if text is None:
        return None
    out = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            v = int(part)
        except ValueError:
            raise UserError(f"--levels: expected comma-separated integers, got {text!r}") from None
        if v < 0:
            v += n_levels
        if not 0 <= v < n_levels:
            raise UserError(f"--levels: level {part} does not exist (the model has {n_levels})")
        out.append(v)
    return out or None


# ------------------------------------------------------------ reproduce
def _stage_seconds(result: dict[str, Any]) -> dict[str, float]:
    """Sum the per-stage timings found anywhere in an experiment result:
    ``seconds`` dicts (stage -> seconds, summed over runs), ``seconds_<stage>``
    numbers, and ``seconds`` numbers (named after the entry holding them)."""
    totals: dict[str, float] = {}

    def add(stage: str, sec: Any) -> None:
        if isinstance(sec, int | float) and not isinstance(sec, bool):
            totals[stage] = totals.get(stage, 0.0) + float(sec)

    def visit(node: Any, parent: str) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                key = str(key)
                if key == "seconds" and isinstance(value, dict):
                    for stage, sec in value.items():
                        add(str(stage), sec)
                elif key == "seconds":  # one number for the enclosing entry
                    add(parent or "other", value)
                elif key.startswith("seconds_"):
                    add(key[len("seconds_"):], value)
                else:
                    visit(value, key)
        elif isinstance(node, list):
            for v in node:
                visit(v, parent)

    visit(result, "")
    return totals


def _report(
    experiment: str, args: argparse.Namespace, configuration: dict[str, Any],
    counts: dict[str, Any], summary: dict[str, Any], result: dict[str, Any],
    figures: dict[str, str], seconds: dict[str, Any],
) -> dict[str, Any]:
    return {
        "experiment": experiment,
        "command": " ".join([PROG, "reproduce", experiment]
                            + (["--quick"] if args.quick else [])
                            + ([f"--seed {args.seed}"] if args.seed else [])),
        "quick": bool(args.quick),
        "seed": int(args.seed),
        "package_version": _versions()["context-discovery"],
        "versions": _versions(),
        "environment": _environment(),
        "configuration": configuration,
        "counts": counts,
        "summary": summary,
        "metrics": result,
        "figures": figures,
        "seconds": seconds,
    }


def _run_fourrooms(args: argparse.Namespace, out: Path, con: _Console) -> dict[str, Any]:
    from .reproduction import experiments
    from .reproduction import figures as plots
    from .worlds import FourRooms
    from .worlds.simulation import simulate

    t0 = time.perf_counter()
    result = experiments.fourrooms_full(seed=args.seed, quick=args.quick)
    t_exp = time.perf_counter() - t0
    t1 = time.perf_counter()
    world = FourRooms()
    traj = simulate(world, int(result["n_steps"]), seed=int(result["seed"]),
                    observation="position")
    ari = result.get("default")
    fig = plots.fourrooms_figure(
        traj, out / "fourrooms_full.png", world=world,
        n_components=int(result.get("n_components", 4)),
        title=f"four rooms, fully observable: {traj.observations.max() + 1} states, "
              f"ARI {_fmt(ari)} against the rooms (paper Fig. 1)",
    )
    t_fig = time.perf_counter() - t1
    configuration = {k: result.get(k) for k in ("n_steps", "seed", "n_components", "n_clusters")}
    configuration["observation"] = "position"
    configuration["scored"] = "per state, hallway cells left out"
    counts = {
        "unique_observations": int(np.unique(traj.observations).shape[0]),
        "unique_transitions": int(np.unique(traj.observations[:-1].astype(np.int64) * 1024
                                            + traj.observations[1:]).shape[0]),
        "n_states": result.get("n_states"),
    }
    summary = {"ari_states": ari,
               "variants": {k: v.get("ari_states") for k, v in result.get("variants", {}).items()},
               "paper": result.get("paper")}
    return _report("fourrooms", args, configuration, counts, summary, result,
                   {"fourrooms_full": fig.name},
                   {"experiment": t_exp, "stages": _stage_seconds(result), "figures": t_fig})


def _run_fourrooms_partial(args: argparse.Namespace, out: Path, con: _Console) -> dict[str, Any]:
    from .reproduction import experiments
    from .reproduction import figures as plots
    from .worlds import FourRooms

    fitted: dict[str, Any] = {}

    def keep(model: Any, train: Any, test: Any) -> None:
        fitted.update(model=model, train=train, test=test)

    t0 = time.perf_counter()
    result = experiments.fourrooms_partial(seed=args.seed, quick=args.quick, on_fit=keep)
    t_exp = time.perf_counter() - t0
    t1 = time.perf_counter()
    world = FourRooms()
    seed = int(result["seed"])
    model, train, test = fitted["model"], fitted["train"], fitted["test"]
    flat = result.get("flat", {})
    flat_ari = (flat.get("njw") or {}).get("ari")
    figures = {}
    figures["fourrooms_partial"] = plots.fourrooms_figure(
        train, out / "fourrooms_partial.png", world=world,
        title=f"four rooms, 3x3 observations: {np.unique(train.observations).size} observations, "
              f"flat spectral clustering ARI {_fmt(flat_ari)} (paper Fig. 2)",
    ).name
    hier = result.get("hierarchy", {})
    schedule = tuple(int(k) for k in hier.get("n_clusters", ()))
    events = [int(v) for v in model.n_events_]
    levels = hier.get("levels", [])
    top_ari = levels[-1].get("ari") if levels else None
    figures["hierarchy_top_units"] = plots.trajectory_heatmaps(
        model, test, out / "hierarchy_top_units.png", layout=world.layout,
        levels=[model.n_levels_ - 1], units_per_level=int(schedule[-1]),
        title=f"four rooms, 3x3 observations: the hierarchy's top-level units on a held-out "
              f"walk (ARI {_fmt(top_ari)})",
    ).name
    t_fig = time.perf_counter() - t1
    configuration = {
        "n_steps": result.get("n_steps"), "seed": seed, "test_seed": result.get("test_seed"),
        "observation": "neighborhood", "flat": {"n_components": 4, "n_clusters": 4},
        "hierarchy": {"n_clusters": list(schedule)},
    }
    counts = {
        "unique_observations": int(result["n_observations"]),
        "unique_transitions": int(model.levels_[0].pairs.shape[0]),
        "events_per_level": events,
    }
    levels = hier.get("levels", [])
    summary = {
        "flat_ari": {k: (v or {}).get("ari") for k, v in flat.items()},
        "flat_accuracy": {k: (v or {}).get("accuracy") for k, v in flat.items()},
        "hierarchy_top_ari": levels[-1].get("ari") if levels else None,
        "hierarchy_top_accuracy": levels[-1].get("accuracy") if levels else None,
        "paper": result.get("paper"),
    }
    return _report("fourrooms-partial", args, configuration, counts, summary, result, figures,
                   {"experiment": t_exp, "stages": _stage_seconds(result), "figures": t_fig})


def _run_rooms(args: argparse.Namespace, out: Path, con: _Console,
               experiment: str = "rooms") -> dict[str, Any]:
    """The rooms world; ``rooms-alt`` is the same experiment with the other
    object sets (:data:`context_discovery.experiments.ALTERNATIVE_OBJECT_SETS`),
    to show the defaults are not tuned to the default shapes."""
    from .reproduction import experiments
    from .reproduction import figures as plots
    from .worlds import RoomsWorld

    seeds = [int(s) + int(args.seed) for s in experiments.TRAIN_SEEDS]
    object_sets = experiments.ALTERNATIVE_OBJECT_SETS if experiment == "rooms-alt" else None
    first_models: dict[str, Any] = {}  # the first seed's model of each configuration

    def keep_first(name: str, seed: int, model: Any) -> None:
        first_models.setdefault(name, model)

    t0 = time.perf_counter()
    result = experiments.rooms(seeds=seeds, quick=args.quick, object_sets=object_sets,
                               progress=con.note if con.progress else None, on_fit=keep_first)
    t_exp = time.perf_counter() - t0
    t1 = time.perf_counter()
    world = RoomsWorld(object_sets=result.get("object_sets"))
    configs = result.get("configs", {})
    first_runs = [cfg["runs"][0] for cfg in configs.values() if cfg.get("runs")]
    train_seed = int(first_runs[0]["train_seed"]) if first_runs else seeds[0]
    heat_steps = HEATMAP_STEPS_QUICK if args.quick else HEATMAP_STEPS
    room_seed = int(args.seed)
    rooms, walks = _test_rooms(world, room_seed, heat_steps, con)
    figures = {"test_rooms": plots.test_rooms_figure(rooms, out / "test_rooms.png").name}
    for name, model in first_models.items():
        summ = configs[name].get("summary", {})
        acc = (summ.get("top_accuracy_informed") or {}).get("median")
        n_runs = sum(r.get("top_accuracy_informed") is not None
                     for r in configs[name].get("runs", []))
        label = "defaults" if name == "default" else "paper's settings"
        figures[f"heatmaps_{name}"] = plots.test_room_heatmaps(
            model, walks, rooms, out / f"heatmaps_{name}.png",
            title=f"rooms world, {label}: where the robot is while a unit is active "
                  f"({heat_steps:,}-step walks in each test room)",
        ).name
        figures[f"top_level_{name}"] = plots.test_room_heatmaps(
            model, walks, rooms, out / f"top_level_{name}.png", levels=[model.n_levels_ - 1],
            title=f"rooms world, {label}: the top level's two units in the two test rooms "
                  f"(held-out accuracy {_fmt(acc)}, median of {n_runs} seeds)",
        ).name
    figures["levels"] = plots.level_metrics_figure(
        result, out / "levels.png",
        title="rooms world: per-level context accuracy and bits per step (held-out walks)",
    ).name
    t_fig = time.perf_counter() - t1

    runs_by_cfg = {name: cfg.get("runs", []) for name, cfg in configs.items()}
    first = next((r[0] for r in runs_by_cfg.values() if r), {})
    configuration = {
        "n_steps": result.get("n_steps"),
        "test_steps": result.get("test_steps"),
        "seeds": result.get("seeds"),
        "test_seeds": result.get("test_seeds"),
        "object_sets": result.get("object_sets"),
        "models": {name: (runs[0].get("params") if runs else None)
                   for name, runs in runs_by_cfg.items()},
        "heatmaps": {"test_room_seed": room_seed, "walk_seeds": [room_seed + 1 + k
                                                                 for k in range(len(rooms))],
                     "walk_steps": heat_steps, "model_train_seed": train_seed},
    }
    counts = {
        "unique_observations": first.get("n_observations"),
        "unique_transitions": first.get("n_transitions"),
        "paper": (result.get("paper") or {}),
        "events_per_level": {name: [[lv.get("n_events") for lv in r.get("levels", [])]
                                    for r in runs] for name, runs in runs_by_cfg.items()},
        "nodes_per_level": {name: [[lv.get("n_nodes") for lv in r.get("levels", [])]
                                   for r in runs] for name, runs in runs_by_cfg.items()},
        "per_seed": [{"seed": r.get("train_seed"), "unique_observations": r.get("n_observations"),
                      "unique_transitions": r.get("n_transitions"),
                      "rooms": r.get("n_rooms_train")} for r in next(iter(runs_by_cfg.values()),
                                                                   [])],
    }
    summary = {name: cfg.get("summary") for name, cfg in configs.items()}
    return _report(experiment, args, configuration, counts, summary, result, figures,
                   {"experiment": t_exp, "stages": _stage_seconds(result), "figures": t_fig})


_RUNNERS: dict[str, Callable[[argparse.Namespace, Path, _Console], dict[str, Any]]] = {
    "fourrooms": _run_fourrooms,
    "fourrooms-partial": _run_fourrooms_partial,
    "rooms": _run_rooms,
    "rooms-alt": lambda args, out, con: _run_rooms(args, out, con, experiment="rooms-alt"),
}


def _headline(report: dict[str, Any]) -> str:
    s = report.get("summary", {})
    exp = report["experiment"]
    if exp == "fourrooms":
        return f"ARI {_fmt(s.get('ari_states'))} (paper: four clean clusters)"
    if exp == "fourrooms-partial":
        return (f"flat ARI {_fmt((s.get('flat_ari') or {}).get('njw'))}, hierarchy top-level "
                f"ARI {_fmt(s.get('hierarchy_top_ari'))}")
    parts = []
    for name, summ in s.items():
        acc = ((summ or {}).get("top_accuracy_informed") or {})
        parts.append(f"{name} top-level accuracy {_fmt(acc.get('median'))} "
                     f"[{_fmt(acc.get('min'))}, {_fmt(acc.get('max'))}]")
    return "; ".join(parts)


def cmd_reproduce(args: argparse.Namespace) -> int:
    con = _Console(args.quiet)
    names = list(EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    root = Path(args.out)
    t_all = time.perf_counter()
    with con.bar(len(names), "reproduce", unit="experiment") as update:
        for name in names:
            out = root / name
            out.mkdir(parents=True, exist_ok=True)
            t0 = time.perf_counter()
            report = _RUNNERS[name](args, out, con)
            report["seconds"]["total"] = time.perf_counter() - t0
            path = write_json(out / "report.json", report)
            con.say(f"{name}: {_headline(report)} ({report['seconds']['total']:.1f} s) -> {path}")
            update(1)
    if len(names) > 1:
        con.say(f"all done in {time.perf_counter() - t_all:.1f} s -> {root}")
    return 0


# ------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``context-discovery`` (all subcommands)."""
    from ._native import __version__

    parser = _Parser(
        prog=PROG,
        description="Context discovery with a hierarchical transition model (Hemion 2016): "
                    "redo the paper's experiments, simulate walks, fit, evaluate and plot.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def common(p: argparse.ArgumentParser, seed_help: str) -> None:
        p.add_argument("--seed", type=seed_int, default=0, help=seed_help + " (default 0)")
        p.add_argument("--quiet", action="store_true",
                       help="no progress bars and no status messages (errors and the "
                            "results table of evaluate still print)")

    p = sub.add_parser(
        "reproduce", help="redo the paper's experiments: report.json + figures",
        description="Redo the paper's experiments at the paper's scale (10M training steps in "
                    "the rooms world) and write, per experiment, <out>/<experiment>/report.json "
                    "and the figures (PNG).",
    )
    p.add_argument("experiment", nargs="?", default="all", choices=[*EXPERIMENTS, "all"],
                   help="which experiment (default: all)")
    p.add_argument("--quick", action="store_true",
                   help="the same code at a reduced scale (under a minute), for a first look")
    p.add_argument("--out", default="results", metavar="DIR",
                   help="output directory (default: results/)")
    common(p, "shifts every seed of the experiments by this much; 0 gives the reported numbers")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser(
        "simulate", help="simulate a random walk and save the trajectory (.npz)",
        description="Walk a world with the uniform random policy and save the trajectory "
                    "(observations, positions, contexts, room ids) as .npz.",
    )
    p.add_argument("world", metavar="WORLD",
                   help="fourrooms, rooms, or the path of an ASCII map file ('#' wall, '.' free)")
    p.add_argument("--steps", type=positive_int, default=1_000_000, metavar="N",
                   help="number of steps (default 1,000,000; 1e7 and 10_000_000 are accepted)")
    p.add_argument("--observation", choices=["neighborhood", "position"], default="neighborhood",
                   help="3x3 occupancy code or one id per cell (default neighborhood)")
    p.add_argument("--out", required=True, metavar="FILE.npz", help="trajectory file to write")
    common(p, "seed of the walk")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser(
        "fit", help="fit a hierarchical transition model on a trajectory",
        description="Fit a HierarchicalTransitionModel on the observations of a trajectory and "
                    "save it (.npz, no pickle).",
    )
    p.add_argument("trajectory", metavar="FILE.npz", help="trajectory written by simulate")
    p.add_argument("--out", required=True, metavar="MODEL.npz", help="model file to write")
    p.add_argument("--paper", action="store_true",
                   help="the paper's settings (20, 18, ..., 2 clusters, 3-D embedding of T, "
                        "agglomerative) instead of the defaults")
    p.add_argument("--n-clusters", type=int_list, default=None, metavar="K1,K2,...",
                   help="cluster schedule, one count per level (e.g. 30,30,30,2)")
    common(p, "random_state of the model (k-means, ARPACK)")
    p.set_defaults(func=cmd_fit)

    p = sub.add_parser(
        "evaluate", help="score a model's units against a trajectory's true contexts",
        description="Per level: context accuracy (one-to-one), informed in-room accuracy "
                    "(rooms world), purity, ARI, NMI; with --train, bits per step. Prints a "
                    "table and writes <out>/metrics.json.",
    )
    p.add_argument("model", metavar="MODEL", help="model file written by fit")
    p.add_argument("trajectory", metavar="FILE.npz", help="held-out trajectory")
    p.add_argument("--train", default=None, metavar="TRAIN.npz",
                   help="the training trajectory, to also compute bits per step")
    p.add_argument("--out", default="results", metavar="DIR",
                   help="directory for metrics.json (default: results/)")
    common(p, "recorded in metrics.json (evaluation draws no random numbers)")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser(
        "plot", help="heat maps of where the robot is while each unit is active",
        description="Heat maps of chosen units per level (paper Figs. 4-5) over the trajectory "
                    "(panels per room type in the rooms world) and, for a rooms-world "
                    "trajectory, over walks in two fixed test rooms.",
    )
    p.add_argument("model", metavar="MODEL", help="model file written by fit")
    p.add_argument("trajectory", metavar="FILE.npz", help="trajectory to map the units on")
    p.add_argument("--out", default="results", metavar="DIR",
                   help="directory for the PNG files (default: results/)")
    p.add_argument("--steps", type=_nonneg_int, default=HEATMAP_STEPS, metavar="N",
                   help="steps of each test-room walk (rooms world; default 500,000; 0 skips "
                        "the test rooms)")
    p.add_argument("--levels", default=None, metavar="L1,L2,...",
                   help="levels to show (default all; negative counts from the top)")
    p.add_argument("--units-per-level", type=positive_int, default=2, metavar="K",
                   help="units shown per level (default 2)")
    common(p, "seed of the test rooms and of their walks")
    p.set_defaults(func=cmd_plot)
    return parser


def _nonneg_int(text: str) -> int:
    value = _parse_int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def _error_message(err: BaseException) -> str:
    if isinstance(err, OSError) and err.filename is not None and err.strerror:
        return f"{err.strerror}: {err.filename}"
    return _one_line(str(err)) or type(err).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 2 user error,
    130 interrupted)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.func(args))
    except _Exit as ex:
        return ex.code
    except (UserError, ValueError, OSError) as err:
        if os.environ.get("CONTEXT_DISCOVERY_DEBUG"):
            raise
        sys.stderr.write(f"{PROG}: error: {_error_message(err)}\n")
        return 2
    except MemoryError:
        sys.stderr.write(f"{PROG}: error: not enough memory (try fewer steps)\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG}: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
