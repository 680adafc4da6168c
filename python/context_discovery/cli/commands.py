"""What each ``context-discovery`` subcommand does, given its parsed
arguments (:mod:`context_discovery.cli` parses them).

Output paths are checked before any work starts. The only directories made
are the output directories ``reproduce``, ``evaluate`` and ``plot`` are given
(``--out DIR``, and ``reproduce``'s ``DIR/<experiment>``); ``simulate`` and
``fit`` write into an existing directory.

The world of a trajectory is recorded in its ``world`` field:
``fourrooms``, ``rooms`` (the default rooms world), ``rooms`` followed by a
JSON object of the settings that differ from the default rooms world
(``object_sets``, ``n_objects``, ``size``), or the stem of an ASCII map
file. ``evaluate`` and ``plot`` rebuild the world from it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FileFormatError, InvalidParameterError
from ..files import npz_target, to_jsonable, write_json
from ..learning.evaluation import evaluate_levels, n_rows
from ..learning.hierarchy import HierarchicalTransitionModel
from ..memory import check_memory
from ..reproduction import figures as plots
from ..reproduction import reproduce as repro
from ..reproduction.experiments import ALTERNATIVE_OBJECT_SETS
from ..reproduction.suite import SuiteSelection
from ..validation import split_list
from ..worlds import FourRooms, GridWorld, RoomsWorld
from ..worlds.grids import MAP_BYTES_PER_CHAR
from ..worlds.informed import informed_mask
from ..worlds.simulation import Trajectory
from ..worlds.simulation import simulate as simulate_walk

__all__ = ["reproduce", "simulate", "fit", "evaluate", "plot", "output_file", "output_dir",
           "parse_object_sets", "world_name", "world_of"]

PROG = repro.PROG
WORLDS: tuple[str, ...] = ("fourrooms", "rooms", "rooms-alt")


# ------------------------------------------------------------ output paths
def _check_writable(directory: Path, option: str) -> None:
    """Creating a file in ``directory`` works (a real probe: ``os.access``
    says yes to root on a read-only file system)."""
    try:
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError as err:
        raise InvalidParameterError(
            f"{option}: cannot write in directory {directory} ({err.strerror})") from None


def output_file(path: str, option: str = "--out") -> Path:
    """The ``.npz`` file a save of ``path`` writes, checked: not empty, not
    a directory (:func:`~context_discovery.files.npz_target`), in an
    existing writable directory."""
    target = npz_target(path, option)
    parent = target.parent
    if parent.exists() and not parent.is_dir():
        raise InvalidParameterError(f"{option}: {parent} is a file, not a directory")
    if not parent.is_dir():
        raise InvalidParameterError(f"{option}: directory {parent} does not exist")
    _check_writable(parent, option)
    return target


def output_dir(path: str, option: str = "--out") -> Path:
    """Make the output directory ``path`` (and missing parents) after
    checking that it is, or can be, a writable directory."""
    if not path.strip():  # Path("") is "." and would write into the working directory
        raise InvalidParameterError(f"{option} is empty; give a directory, e.g. results")
    p = Path(path)
    existing = p
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise InvalidParameterError(f"{option}: {existing} is a file, not a directory")
    _check_writable(existing, option)
    p.mkdir(parents=True, exist_ok=True)
    return p


# ------------------------------------------------------------ worlds
def parse_object_sets(spec: str) -> dict[str, list[str]]:
    """``'y=#.#/.#./.#.;s=.##/##.'`` -> ``{"y": ["#.#\\n.#.\\n.#."], "s":
    [".##\\n##."]}``: room types separated by ``;``, shapes by ``,``, rows by
    ``/`` (the shapes themselves are checked by :class:`RoomsWorld`)."""
    sets: dict[str, list[str]] = {}
    for part in (p.strip() for p in spec.split(";")):
        if not part:
            continue
        name, sep, shapes = part.partition("=")
        if not sep or not name.strip() or not shapes.strip():
            raise InvalidParameterError(
                f"--object-sets: expected NAME=SHAPE[,SHAPE...] per room type, got {part!r}")
        if name.strip() in sets:
            raise InvalidParameterError(f"--object-sets: room type {name.strip()!r} given twice")
        sets[name.strip()] = [s.strip().replace("/", "\n") for s in shapes.split(",")]
    if not sets:
        raise InvalidParameterError(f"--object-sets: no room type in {spec!r}")
    return sets


def _rooms_settings(world: RoomsWorld) -> dict[str, Any]:
    return {"object_sets": {k: list(v) for k, v in world.object_sets.items()},
            "n_objects": world.n_objects, "size": world.size}


def world_name(world: GridWorld | RoomsWorld) -> str:
    """The ``world`` field of a trajectory walked in ``world``."""
    if not isinstance(world, RoomsWorld):
        return str(world.name)
    default = _rooms_settings(RoomsWorld())
    changed = {k: v for k, v in _rooms_settings(world).items() if v != default[k]}
    return "rooms" + (" " + json.dumps(changed, separators=(",", ":")) if changed else "")


def world_of(trajectory: Trajectory) -> FourRooms | RoomsWorld | None:
    """The world a trajectory was walked in, rebuilt from its ``world``
    field; None for an ASCII map (its file is not recorded)."""
    name = trajectory.world
    if name == "fourrooms":
        return FourRooms()
    if name == "rooms":
        return RoomsWorld()
    if name.startswith("rooms {"):
        try:
            settings = json.loads(name[len("rooms "):])
            return RoomsWorld(**settings)
        except (ValueError, TypeError) as err:
            raise FileFormatError(f"the trajectory's world {name!r} cannot be rebuilt "
                                  f"({err})") from None
    return None


def _world_from_args(args: argparse.Namespace) -> GridWorld | RoomsWorld:
    rooms_options = {"--object-sets": args.object_sets, "--n-objects": args.n_objects,
                     "--room-size": args.room_size}
    if args.world in ("rooms", "rooms-alt"):
        if args.world == "rooms-alt" and args.object_sets is not None:
            raise InvalidParameterError("--object-sets replaces the shapes of rooms-alt: "
                                        "use the world 'rooms' with it")
        sets = (parse_object_sets(args.object_sets) if args.object_sets is not None
                else ALTERNATIVE_OBJECT_SETS if args.world == "rooms-alt" else None)
        settings: dict[str, Any] = {"object_sets": sets}
        if args.n_objects is not None:
            settings["n_objects"] = args.n_objects
        if args.room_size is not None:
            settings["size"] = args.room_size
        return RoomsWorld(**settings)
    given = [option for option, value in rooms_options.items() if value is not None]
    if given:
        raise InvalidParameterError(f"{given[0]} applies to the rooms worlds only, not to "
                                    f"{args.world!r}")
    if args.world == "fourrooms":
        return FourRooms()
    p = Path(args.world)
    if p.is_file():
        return GridWorld.from_ascii(_read_map(p), name=p.stem)
    raise InvalidParameterError(
        f"unknown world {args.world!r}: use one of {', '.join(WORLDS)} or the path of an ASCII "
        "map file ('#' wall, '.' free)")


#: Bytes of memory per byte of an ASCII map file, read and parsed: the
#: file's bytes, their text, and :data:`~context_discovery.worlds.grids.MAP_BYTES_PER_CHAR`
#: for the parse (a map of other characters is checked again by the parser).
MAP_FILE_BYTES_PER_BYTE = 2 + MAP_BYTES_PER_CHAR


def _read_map(path: Path) -> str:
    """The text of an ASCII map file, its size checked against memory
    before it is read; a UTF-8 byte-order mark (Windows editors) is dropped."""
    size = path.stat().st_size
    check_memory(f"the size of {path}", size, size * MAP_FILE_BYTES_PER_BYTE,
                 f"{MAP_FILE_BYTES_PER_BYTE} bytes per byte of a map file, read and parsed")
    try:
        return path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InvalidParameterError(f"{path} is not a text file with an ASCII map") from None


def _warn_single_context(trajectory: Trajectory, path: str) -> None:
    """One line on stderr when every step with a context has the same one."""
    context = np.asarray(trajectory.context)
    if np.unique(context[context >= 0]).size <= 1:
        sys.stderr.write(
            f"{PROG}: warning: {path} has a single context, so its context scores (accuracy, "
            "purity, ARI, NMI) are meaningless; label the rooms of an ASCII map with letters "
            "(one letter per room type) or use the rooms world\n")


#: The share of a trajectory's steps whose observation the model never saw
#: in training above which ``evaluate`` and ``plot`` warn: a held-out walk of
#: the world the model was fitted on has under 1% (0.1-0.5% after 20k steps
#: of rooms training, up to 6% after only 5k), a four-rooms walk 9% for a
#: rooms model, a position walk 80%.
UNSEEN_WARNING = 0.05


def _warn_unseen(model: HierarchicalTransitionModel, trajectory: Trajectory, path: str) -> None:
    """One line on stderr when many of the trajectory's observations are
    outside the model's alphabet (a model of another world or observation
    model: the table would be printed as if it meant something)."""
    observations = np.asarray(trajectory.observations)
    unseen = ~np.isin(observations, model.vocabulary_)
    share = float(unseen.mean()) if unseen.size else 0.0
    if share > UNSEEN_WARNING:
        distinct = np.unique(observations[unseen]).size
        sys.stderr.write(
            f"{PROG}: warning: {share:.0%} of the steps of {path} are observations the model "
            f"never saw in training ({distinct} distinct ones); was it fitted on this world and "
            f"observation model ({trajectory.world}, {trajectory.observation})? If not, its "
            "scores are meaningless\n")


# ------------------------------------------------------------ inputs
def _load_trajectory(path: str) -> Trajectory:
    if Path(path).is_dir():
        raise InvalidParameterError(f"{path} is a directory, not a trajectory file")
    return Trajectory.load(path)


def _is_trajectory(path: str) -> bool:
    try:
        _load_trajectory(path)
    except (ValueError, OSError):
        return False
    return True


def _load_model_and_trajectory(args: argparse.Namespace
                               ) -> tuple[HierarchicalTransitionModel, Trajectory]:
    """Both inputs of ``evaluate`` and ``plot``, telling the user the order
    when the model is a trajectory (e.g. the two are swapped)."""
    if _is_trajectory(args.model):
        raise InvalidParameterError(
            f"{args.model} is a trajectory, not a model: the order is {PROG} "
            f"{args.command} MODEL.npz TRAJECTORY.npz")
    return HierarchicalTransitionModel.load(args.model), _load_trajectory(args.trajectory)


# ------------------------------------------------------------ commands
def reproduce(args: argparse.Namespace) -> int:
    console = repro.Console(args.quiet)
    names = list(repro.EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    selection = SuiteSelection.parse(args.methods, args.worlds)
    repro.check_selection(names, selection)  # before any output is made
    root = output_dir(args.out)
    repro.reproduce(names, root, args.quick, args.seed, console, args.jobs, selection)
    return 0


def simulate(args: argparse.Namespace) -> int:
    console = repro.Console(args.quiet)
    out = output_file(args.out)
    world = _world_from_args(args)
    t0 = time.perf_counter()
    traj = simulate_walk(world, args.steps, seed=args.seed, observation=args.observation,
                         progress=console.progress)
    traj = dataclasses.replace(traj, world=world_name(world))
    path = traj.save(out)
    console.say(
        f"simulated {len(traj):,} steps in {args.world} ({args.observation}, seed {args.seed}) "
        f"in {time.perf_counter() - t0:.1f} s: {np.unique(traj.observations).size} unique "
        f"observations, {int(traj.room_ids.max()) + 1} room(s) -> {path}"
    )
    _warn_single_context(traj, os.fspath(path))
    return 0


def fit(args: argparse.Namespace) -> int:
    console = repro.Console(args.quiet)
    out = output_file(args.out)
    random_state = int(args.seed % 2**32)
    model = (HierarchicalTransitionModel.paper(random_state=random_state) if args.paper
             else HierarchicalTransitionModel(random_state=random_state))
    if args.n_clusters is not None:
        model.set_params(n_clusters=args.n_clusters)
    model.check_params()  # a bad schedule fails before the trajectory is read
    traj = _load_trajectory(args.trajectory)
    t0 = time.perf_counter()
    total = len(model.n_clusters) * model.n_restarts
    with console.bar(total, "fit", unit="level") as bar:
        done = [0]

        def advance(level: int, _total: int) -> None:
            bar(level - done[0])
            done[0] = level

        model.fit(traj.observations, progress=advance)
    seconds = time.perf_counter() - t0
    path = model.save(out)
    events = ", ".join(str(int(v)) for v in model.n_events_)
    found = ("" if model.context_selection_ is None
             else f"; {model.context_selection_.reason}")
    console.say(f"fitted {model.n_levels_} levels on {len(traj):,} steps in {seconds:.1f} s "
                f"(events per level: {events}; {model.depth_reason_}{found}) -> {path}")
    return 0


def _informed_mask(traj: Trajectory, world: FourRooms | RoomsWorld | None) -> np.ndarray | None:
    """The informed steps of a rooms-world trajectory, from its world's
    type-specific observations (the definition of docs/method.md); None elsewhere."""
    if not isinstance(world, RoomsWorld):
        return None
    return informed_mask(traj, world.type_specific_observations())


def _fmt_table(levels: list[dict[str, Any]], bits: bool) -> str:
    f = repro.fmt
    header = (f"{'level':>5} {'units':>5} {'changes':>9} {'accuracy':>8} {'informed':>8} "
              f"{'purity':>6} {'ARI':>6} {'NMI':>6}")
    lines = [header + (f" {'bits flat':>9} {'bits cond':>9}" if bits else "")]
    for row in levels:
        line = (f"{row['level']:>5} {row['n_units']:>5} {row['n_unit_changes']:>9} "
                f"{f(row['accuracy']):>8} {f(row['accuracy_informed']):>8} "
                f"{f(row['purity']):>6} {f(row['ari']):>6} {f(row['nmi']):>6}")
        if bits:
            b = row["bits"] or {}
            line += f" {f(b.get('flat')):>9} {f(b.get('conditioned')):>9}"
        lines.append(line)
    return "\n".join(lines)


def evaluate(args: argparse.Namespace) -> int:
    console = repro.Console(args.quiet)
    model, traj = _load_model_and_trajectory(args)
    train = _load_trajectory(args.train) if args.train else None
    out = output_dir(args.out)
    _warn_single_context(traj, args.trajectory)
    _warn_unseen(model, traj, args.trajectory)
    informed = _informed_mask(traj, world_of(traj))
    result = evaluate_levels(model, traj.observations, traj.context, informed,
                             None if train is None else train.observations)
    context = np.asarray(traj.context)
    in_room = int(np.count_nonzero(context >= 0))
    levels = [lv.to_json() for lv in result.levels]
    report = {
        "command": "evaluate", "model": os.fspath(args.model),
        "trajectory": os.fspath(args.trajectory), "train": args.train, "seed": args.seed,
        "model_params": to_jsonable(model.get_params()), "versions": repro.versions(),
        "n_steps": len(traj), "world": traj.world, "observation": traj.observation,
        "trajectory_seed": int(traj.seed),
        "n_observations": int(np.unique(traj.observations).shape[0]),
        "n_contexts": int(np.unique(context[context >= 0]).shape[0]),
        "informed_fraction": (None if informed is None
                              else float(informed.sum() / max(in_room, 1))),
        "levels": levels,
        "depth_reason": model.depth_reason_,
        "contexts_found": model.n_contexts_,
        "context_selection": (None if model.context_selection_ is None
                              else to_jsonable(dataclasses.asdict(model.context_selection_))),
        "seconds": {"transform": result.seconds_transform, "score": result.seconds_score},
    }
    path = write_json(out / "metrics.json", report)
    print(_fmt_table(levels, train is not None), flush=True)
    print(f"levels: {model.depth_reason_}", flush=True)
    if model.context_selection_ is not None:
        # the last row of the table is the context layer: why it has that many
        print(f"contexts (last row): {model.context_selection_.reason}", flush=True)
    console.say(f"-> {path}")
    return 0


def _levels_arg(text: str | None, n_levels: int, has_contexts: bool = False) -> list[int] | None:
    """The ``--levels`` rows: integers in ``[-n_levels, n_levels)``, made
    non-negative (``n_levels``: the rows drawn, the levels' and the context
    layer's, last, when ``has_contexts``)."""
    if text is None:
        return None
    out = []
    for part in split_list("--levels", text, "integers"):
        try:
            v = int(part)
        except ValueError:
            raise InvalidParameterError(
                f"--levels: expected comma-separated integers, got {text!r}") from None
        if not -n_levels <= v < n_levels:
            rows = (f"{n_levels}: {n_levels - 1} levels and its context layer" if has_contexts
                    else f"{n_levels}")
            raise InvalidParameterError(
                f"--levels: level {part} does not exist (the model has {rows})")
        out.append(v % n_levels)
    return out


def plot(args: argparse.Namespace) -> int:
    console = repro.Console(args.quiet)
    model, traj = _load_model_and_trajectory(args)
    levels = _levels_arg(args.levels, n_rows(model), model.context_layer_ is not None)
    out = output_dir(args.out)
    _warn_unseen(model, traj, args.trajectory)
    world = world_of(traj)
    names = world.room_types if isinstance(world, RoomsWorld) else None
    written = []
    with console.bar(1, "plot") as update:
        written.append(repro.draw(
            plots.trajectory_heatmaps, model, traj, out / "heatmaps_trajectory.png",
            layout=world.layout if isinstance(world, FourRooms) else None, levels=levels,
            units_per_level=args.units_per_level,
            context_names=[f"{n}-rooms" for n in names] if names else None,
            title=f"where the robot is while a unit is active ({Path(args.trajectory).name})",
        ))
        update(1)
    if isinstance(world, RoomsWorld) and args.steps > 0:
        rooms, walks = repro.test_room_walks(world, args.seed, args.steps, console)
        written.append(repro.draw(plots.test_rooms_figure, rooms, out / "test_rooms.png"))
        written.append(repro.draw(
            plots.test_room_heatmaps, model, walks, rooms, out / "heatmaps.png", levels=levels,
            units_per_level=args.units_per_level,
            title=f"test rooms, {args.steps:,}-step walks: where the robot is while a unit "
                  "is active",
        ))
        written.append(repro.draw(
            plots.test_room_heatmaps, model, walks, rooms, out / "heatmaps_top.png",
            levels=[n_rows(model) - 1],
            title="top level: the contexts" if model.n_contexts_ else "top level: its units",
        ))
    for p in written:
        console.say(f"-> {p}")
    return 0
