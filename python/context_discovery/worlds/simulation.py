"""The random walk, run in the Rust core, and the trajectories it produces.

Each step the robot records its observation and picks one of its valid moves
(up, down, left, right into a free cell) uniformly. ``docs/simulation.md``
states every draw; a pure-Python reference in the repository's tests
(``tests/reference/``) implements the same and the tests check that both
agree exactly.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from .. import _native
from ..errors import FileFormatError, InvalidParameterError, InvalidTypeError
from ..files import atomic_write, npz_array, npz_int, npz_target, read_npz
from ..memory import check_memory
from ..validation import check_bool, check_choice, check_int, check_seed, is_integer
from .grids import MAX_SIDE, OBSERVATION_MODELS, GridWorld
from .rooms import RoomsWorld

__all__ = ["Trajectory", "World", "simulate", "simulate_many", "check_walk", "check_start",
           "BYTES_PER_STEP"]

#: Anything :func:`simulate` accepts.
World = GridWorld | RoomsWorld

#: Steps per native call: long enough to amortise the call, short enough that
#: progress updates and Ctrl-C answer within a few milliseconds.
CHUNK_STEPS = 1 << 20

#: Output bytes per step: observation (uint16), position (2 x int16), context
#: (int8) and room id (int32).
BYTES_PER_STEP = 2 + 4 + 1 + 4

#: Trajectory files: the format version, and the arrays such a file holds.
_TRAJECTORY_FORMAT = 1
_TRAJECTORY_MEMBERS = ("format_version", "observations", "positions", "context", "room_ids",
                       "observation", "seed", "world")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One walk: what the robot observed and, as ground truth, where it was.

    Attributes
    ----------
    observations : ndarray of uint16, shape (n,)
        The observation at each step (see ``docs/simulation.md``).
    positions : ndarray of int16, shape (n, 2)
        ``(row, column)`` of the robot at each step.
    context : ndarray of int8, shape (n,)
        The true context at each step: the room type in the rooms world, the
        room index in the four-room world, -1 in corridors, doors, hallways.
    room_ids : ndarray of int32, shape (n,)
        The room instance: a new id each time the rooms world generates a
        room (in the corridor, the room the door leads into); 0 in static maps.
    observation : str
        The observation model, ``"neighborhood"`` or ``"position"``.
    seed : int
        The seed that produced the walk.
    """

    observations: np.ndarray
    positions: np.ndarray
    context: np.ndarray
    room_ids: np.ndarray
    observation: str = "neighborhood"
    seed: int = 0
    world: str = field(default="", compare=False)

    def __len__(self) -> int:
        return int(self.observations.shape[0])

    def __repr__(self) -> str:
        return (
            f"Trajectory(n_steps={len(self)}, observation={self.observation!r}, "
            f"seed={self.seed}, world={self.world!r})"
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the trajectory to an ``.npz`` file, atomically (a temporary
        file renamed into place, so an interrupted save leaves nothing half
        written). Returns the path written: ``path``, with ``.npz`` added
        when it has another suffix.

        Raises
        ------
        InvalidParameterError
            When ``path`` names a directory (an existing one, or a path
            ending with a separator).
        """
        path = npz_target(path)
        def write(fh: IO[bytes]) -> None:
            np.savez(
                fh,
                format_version=np.int64(_TRAJECTORY_FORMAT),
                observations=self.observations,
                positions=self.positions,
                context=self.context,
                room_ids=self.room_ids,
                observation=np.str_(self.observation),
                seed=np.uint64(self.seed),
                world=np.str_(self.world),
            )

        atomic_write(path, write)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Trajectory:
        """Read a trajectory written by :meth:`save`.

        The file must hold exactly the arrays :meth:`save` writes:
        ``format_version`` (a 0-d integer, 1), ``observations``,
        ``context``, ``room_ids`` (1-D, of one length ``n``) and
        ``positions`` (shape (n, 2)), each of any integer dtype (``save``
        writes uint16, int8, int32 and int16; observations must be
        non-negative), ``seed`` (a 0-d integer) and ``observation`` and
        ``world`` (0-d strings). Nothing large is read before the file's
        members are checked (:func:`context_discovery.files.read_npz`).

        Raises
        ------
        FileNotFoundError
            When there is no file.
        FileFormatError
            When the file is not a trajectory file of this format version,
            or is truncated or corrupt.
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no trajectory file at {path}")
        hints = {"__metadata__": "it looks like a model: load it with "
                                 "HierarchicalTransitionModel.load"}
        data = read_npz(path, _TRAJECTORY_MEMBERS, "trajectory file", hints)
        where = os.fspath(path)
        version = npz_int(data, "format_version", where, 0)
        if version != _TRAJECTORY_FORMAT:
            raise FileFormatError(f"{where} is a trajectory of format version {version}; this "
                                  f"version of context-discovery reads version "
                                  f"{_TRAJECTORY_FORMAT}")
        obs = npz_array(data, "observations", where, "iu", (None,))
        n = obs.shape[0]
        if n and obs.min() < 0:
            raise FileFormatError(f"{where}: observations must be non-negative, got {obs.min()}")
        texts = {name: str(npz_array(data, name, where, "U", ())) for name in ("observation",
                                                                                "world")}
        return cls(
            observations=obs,
            positions=npz_array(data, "positions", where, "iu", (n, 2)),
            context=npz_array(data, "context", where, "iu", (n,)),
            room_ids=npz_array(data, "room_ids", where, "iu", (n,)),
            observation=texts["observation"],
            seed=npz_int(data, "seed", where, 0),
            world=texts["world"],
        )


def check_walk(
    world: object, n_steps: object, seed: object, observation: object, start: object,
    n_walks: int = 1,
) -> tuple[int, int, str, tuple[int, int] | None]:
    """The arguments of a walk, checked: a world, ``n_steps`` >= 1 whose output
    (for ``n_walks`` walks) fits in the memory available
    (:class:`~context_discovery.errors.CapacityError` otherwise), a seed in
    ``[0, 2**64 - 1]``, a known observation model and a ``(row, column)``
    start (or None). Shared by :func:`simulate`, :func:`simulate_many` and the
    reference."""
    if not isinstance(world, GridWorld | RoomsWorld):
        raise InvalidTypeError(
            f"world must be a GridWorld, FourRooms or RoomsWorld, got {type(world).__name__}"
        )
    n_steps = check_int("n_steps", n_steps, 1)
    walks = "" if n_walks == 1 else f", {n_walks} walks"
    check_memory("n_steps", n_steps, n_walks * n_steps * BYTES_PER_STEP,
                 f"{BYTES_PER_STEP} bytes per step{walks}")
    return (
        n_steps,
        check_seed(seed),
        check_choice("observation", observation, OBSERVATION_MODELS),
        check_start(start),
    )


def check_start(start: object) -> tuple[int, int] | None:
    """A start cell: None, or a ``(row, column)`` pair of integers (a tuple,
    list or 1-D numpy array) within the largest map. Whether the cell is free
    is the world's to say."""
    if start is None:
        return None
    pair = start.tolist() if isinstance(start, np.ndarray) else start
    if not isinstance(pair, tuple | list) or len(pair) != 2 \
            or not all(is_integer(v) for v in pair):
        raise InvalidTypeError(f"start must be a (row, column) pair of integers or None, "
                               f"got {start!r}")
    row, col = int(pair[0]), int(pair[1])
    if not (0 <= row <= MAX_SIDE and 0 <= col <= MAX_SIDE):
        raise InvalidParameterError(f"start (row {row}, column {col}) is outside the map")
    return (row, col)


def _walker(
    world: World, observation: str, start: tuple[int, int] | None, seed: int
) -> _native.Walker:
    if isinstance(world, RoomsWorld):
        return _native.Walker.rooms(
            world.size,
            world.corridor_length,
            world.shapes,
            list(world.room_types),
            world.n_objects,
            world.max_attempts,
            observation,
            start,
            seed,
        )
    return _native.Walker.grid(world.layout, world.contexts, observation, start, seed)


def simulate(
    world: World,
    n_steps: int,
    seed: int = 0,
    observation: str = "neighborhood",
    start: tuple[int, int] | None = None,
    progress: bool = False,
) -> Trajectory:
    """Walk ``n_steps`` steps in ``world`` with a uniformly random policy.

    Parameters
    ----------
    world : GridWorld, FourRooms or RoomsWorld
    n_steps : int
        Number of steps (observations) to record, at least 1.
    seed : int, default 0
        Seed of the generator, in ``[0, 2**64 - 1]``.
    observation : {"neighborhood", "position"}
        The 3x3 occupancy code, or one id per free cell.
    start : (row, column), optional
        The start cell; it must be free. By default a uniformly drawn free
        cell in a static map, the first corridor cell in the rooms world.
    progress : bool, default False
        Show a progress bar (tqdm) while simulating.

    Returns
    -------
    Trajectory
        Arrays of length ``n_steps``. Memory: 11 bytes per step; a walk whose
        arrays would not fit in the memory available raises
        :class:`~context_discovery.errors.CapacityError` before anything is
        allocated.

    The walk runs in the Rust core in chunks of about a million steps with
    the interpreter released; Ctrl-C stops it between chunks.
    """
    n_steps, seed, observation, start = check_walk(world, n_steps, seed, observation, start)
    progress = check_bool("progress", progress)
    walker = _walker(world, observation, start, seed)
    traj = _empty_trajectory(world, n_steps, seed, observation)
    observations, positions, context, room_ids = (traj.observations, traj.positions,
                                                  traj.context, traj.room_ids)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_steps, unit="step", unit_scale=True, desc="simulate", leave=False)
    try:
        for a in range(0, n_steps, CHUNK_STEPS):
            b = min(a + CHUNK_STEPS, n_steps)
            walker.fill(observations[a:b], positions[a:b], context[a:b], room_ids[a:b])
            if bar is not None:
                bar.update(b - a)
    finally:
        if bar is not None:
            bar.close()
    return traj


def _empty_trajectory(world: World, n_steps: int, seed: int, observation: str) -> Trajectory:
    """A trajectory of ``n_steps`` uninitialised steps, for a walker to fill."""
    return Trajectory(
        observations=np.empty(n_steps, dtype=np.uint16),
        positions=np.empty((n_steps, 2), dtype=np.int16),
        context=np.empty(n_steps, dtype=np.int8),
        room_ids=np.empty(n_steps, dtype=np.int32),
        observation=observation,
        seed=seed,
        world=getattr(world, "name", type(world).__name__),
    )


def simulate_many(
    world: World,
    n_steps: int,
    seeds: Sequence[int],
    observation: str = "neighborhood",
    start: tuple[int, int] | None = None,
    n_threads: int | None = None,
) -> list[Trajectory]:
    """Several walks at once, one per seed, on native threads.

    Each walk is bit for bit :func:`simulate` with its own seed; the list of
    their ``observations`` is what :meth:`HierarchicalTransitionModel.fit
    <context_discovery.learning.hierarchy.HierarchicalTransitionModel.fit>`
    takes as episodes.

    Parameters
    ----------
    world, n_steps, observation, start
        As for :func:`simulate` (every walk has ``n_steps`` steps).
    seeds : sequence of int
        One walk per seed, in this order.
    n_threads : int, optional
        Native threads to walk on; default ``os.cpu_count()``.

    Returns
    -------
    list of Trajectory

    Notes
    -----
    Two walkers on two cores fill 10M steps each about 1.8 times faster than
    one after the other (``benches/bench_levels.py``). Memory: 11 bytes per
    step of every walk, checked against the memory available first.
    """
    seeds = [check_seed(s, f"seeds[{i}]") for i, s in enumerate(seeds)]
    if not seeds:
        raise InvalidParameterError("seeds must name at least one walk")
    n_threads = check_int("n_threads", (os.cpu_count() or 1) if n_threads is None else n_threads, 1)
    n_steps, _, observation, start = check_walk(world, n_steps, seeds[0], observation, start,
                                                n_walks=len(seeds))
    walkers = [_walker(world, observation, start, seed) for seed in seeds]
    trajs = [_empty_trajectory(world, n_steps, seed, observation) for seed in seeds]
    _native.fill_many(walkers, [t.observations for t in trajs], [t.positions for t in trajs],
                      [t.context for t in trajs], [t.room_ids for t in trajs], n_threads)
    return trajs
