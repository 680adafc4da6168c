"""A rooms world seen through a continuous range sensor.

The robot of :class:`~context_discovery.RoomsWorld` sees a 3x3 occupancy
code; here it reads instead 8 ranges, one along each compass ray, each with
Gaussian noise: a continuous observation vector, to be discretised
(:class:`~context_discovery.learning.discretize.ObservationCodebook`) before
the hierarchy can learn from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidTypeError
from ..memory import check_memory
from ..validation import check_float, check_int, check_seed
from .rooms import RoomsWorld
from .simulation import simulate

__all__ = ["RangeSensorWorld", "SensorEpisodes", "range_table", "RAY_DIRECTIONS",
           "MEAN_VISIT_STEPS"]

#: The 8 rays, in the order of an observation's features: N, NE, E, SE, S,
#: SW, W, NW, as (row, column) steps (row 0 at the top).
RAY_DIRECTIONS: tuple[tuple[int, int], ...] = (
    (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1),
)

#: Mean episode length: the mean number of in-room steps of a room visit in
#: the rooms world, 16.7k and 17.2k over two 10M-step walks (seeds 0, 101).
MEAN_VISIT_STEPS = 16_000

#: Output bytes per step: 8 float32 readings and a (row, column) int16 position.
BYTES_PER_STEP = 8 * 4 + 2 * 2


def range_table(layout: np.ndarray, max_range: int | None = None) -> np.ndarray:
    """The noise-free range readings of every cell of a map.

    Parameters
    ----------
    layout : ndarray of bool, shape (H, W)
        True where a cell is occupied; outside the map counts as occupied.
    max_range : int or None, default None
        The sensor's reach, at least 1: readings are capped at it, exactly
        ``np.minimum(range_table(layout), max_range)``, and the rays are
        followed no further (what :meth:`RangeSensorWorld.episodes` needs,
        at a fraction of the cost). None: uncapped.

    Returns
    -------
    ndarray of float32, shape (H, W, 8)
        ``[r, c, k]``: the free cells between ``(r, c)`` and the nearest
        occupied cell along ray ``k`` of :data:`RAY_DIRECTIONS` (0 when the
        next cell is occupied; 0 on occupied cells too, which the robot never
        visits), at most ``max_range``.
    """
    layout = np.asarray(layout, dtype=bool)
    h, w = layout.shape
    reach = max(h, w)
    steps = reach if max_range is None else min(check_int("max_range", max_range, 1), reach)
    occupied = np.pad(layout, reach, constant_values=True)
    free_here = ~layout
    table = np.zeros((h, w, len(RAY_DIRECTIONS)), dtype=np.float32)
    for k, (dr, dc) in enumerate(RAY_DIRECTIONS):
        # a ray counts the cells at distance 1, 2, ... while every one so far is free
        open_ray = free_here.copy()
        for step in range(1, steps + 1):
            r0, c0 = reach + step * dr, reach + step * dc
            open_ray &= ~occupied[r0 : r0 + h, c0 : c0 + w]
            if not open_ray.any():
                break
            table[:, :, k] += open_ray
    return table


@dataclass(frozen=True, eq=False)
class SensorEpisodes:
    """Episodes of :meth:`RangeSensorWorld.episodes`, one per room visit.

    Attributes
    ----------
    observations : list of ndarray of float32, shape (n_i, 8)
        The range readings of each episode, rays in :data:`RAY_DIRECTIONS` order.
    positions : list of ndarray of int16, shape (n_i, 2)
        ``(row, column)`` of the robot at each step.
    contexts : ndarray of int8, shape (n_episodes,)
        The room type of each episode (the index into the world's
        ``room_types``).
    room_seeds : ndarray of uint64, shape (n_episodes,)
        The seed that furnished each episode's room: the room is
        ``rooms.sample_room(contexts[i], seed=room_seeds[i])``.
    """

    observations: list[np.ndarray]
    positions: list[np.ndarray]
    contexts: np.ndarray
    room_seeds: np.ndarray

    @property
    def lengths(self) -> np.ndarray:
        """Steps per episode: int64, shape (n_episodes,)."""
        return np.array([len(x) for x in self.observations], dtype=np.int64)

    def step_contexts(self) -> np.ndarray:
        """The room type at every step, episodes concatenated: int8, shape (n_steps,)."""
        return np.repeat(self.contexts, self.lengths)

    def first_steps(self) -> np.ndarray:
        """True at the first step of each episode: bool, shape (n_steps,)."""
        starts = np.zeros(int(self.lengths.sum()), dtype=bool)
        starts[np.cumsum(self.lengths)[:-1]] = True
        if starts.size:
            starts[0] = True
        return starts


class RangeSensorWorld:
    """Room visits of the rooms world, observed by 8 noisy range sensors.

    Each episode is a random walk (:func:`~context_discovery.simulate`) in a
    freshly furnished closed room of a uniformly drawn type
    (:meth:`RoomsWorld.sample_room`), started in a uniformly drawn free cell.
    Its observation at each step is :func:`range_table` at the robot's cell
    plus independent Gaussian noise of standard deviation ``noise_std`` (in
    cells; readings are not clipped, so they can be negative). Episode
    lengths are geometric with mean ``mean_visit``.

    Why this is a fair continuous analogue of the rooms world: the room
    types still differ only by the objects inside them, the robot walks the
    same uniformly random policy in rooms of the same size and furnishing,
    and an episode lasts as long as a room visit there. Two things differ.
    The sensor reaches ``max_range`` cells along each ray (2 by default,
    one cell beyond the 3x3 neighbourhood) and reads distances, not
    occupancy bits; and the rooms are closed: instead of a door and a corridor that
    every room type shares, each visit is its own episode (the door walled
    up, no transition counted across episodes), so the model is told where a
    visit ends, which in the discrete world only the corridor's
    observations tell it.

    Parameters
    ----------
    rooms : RoomsWorld, optional
        The rooms (types, objects, size); default ``RoomsWorld()``.
    noise_std : float, default 0.1
        Standard deviation of the noise on each reading, in cells; 0 gives
        the noise-free sensor. The noise-free readings are integers, so at
        0.1 a reading is off by more than half a cell once in about 2
        million readings and the codes hardly ever flip; at 0.2, once in 80.
    max_range : int, default 2
        The sensor's reach: readings are capped at this many free cells
        (a proximity sensor; uncapped, the ranges mostly measure where in
        the room the robot is, not what is near it).
    mean_visit : int, default :data:`MEAN_VISIT_STEPS`
        Mean episode length in steps.
    """

    def __init__(self, rooms: RoomsWorld | None = None, noise_std: float = 0.1,
                 max_range: int = 2, mean_visit: int = MEAN_VISIT_STEPS) -> None:
        if rooms is None:
            rooms = RoomsWorld()
        if not isinstance(rooms, RoomsWorld):
            raise InvalidTypeError(f"rooms must be a RoomsWorld, got {type(rooms).__name__}")
        self.rooms = rooms
        self.noise_std = check_float("noise_std", noise_std, 0.0)
        self.max_range = check_int("max_range", max_range, 1, 2 * rooms.size)
        self.mean_visit = check_int("mean_visit", mean_visit, 1)

    @property
    def room_types(self) -> tuple[str, ...]:
        """Room type names; index = context value."""
        return self.rooms.room_types

    def episodes(self, n_steps: int, seed: int = 0) -> SensorEpisodes:
        """Room visits of ``n_steps`` steps in total (the last one cut short).

        Randomness: one ``numpy.random.default_rng(seed)`` draws, per
        episode and in this order, its length (geometric), its room type
        (uniform), its room's furnishing seed and its walk's seed (uniform
        in ``[0, 2**63)``), then its noise (``normal``, shape ``(n_i, 8)``).
        The same arguments give the same episodes.

        Parameters
        ----------
        n_steps : int
            Total steps, at least 1. Episodes whose arrays would not fit in
            the memory available raise
            :class:`~context_discovery.errors.CapacityError` first.
        seed : int, default 0
            In ``[0, 2**64 - 1]``.
        """
        n_steps = check_int("n_steps", n_steps, 1)
        check_memory("n_steps", n_steps, n_steps * BYTES_PER_STEP,
                     f"{BYTES_PER_STEP} bytes per step")
        rng = np.random.default_rng(check_seed(seed))
        observations, positions, contexts, room_seeds = [], [], [], []
        done = 0
        while done < n_steps:
            length = min(int(rng.geometric(1.0 / self.mean_visit)), n_steps - done)
            room_type = int(rng.integers(len(self.room_types)))
            room_seed, walk_seed = (int(s) for s in rng.integers(0, 2**63, size=2))
            room = self.rooms.sample_room(room_type, seed=room_seed)
            walk = simulate(room, length, seed=walk_seed)
            rows, cols = walk.positions[:, 0], walk.positions[:, 1]
            noise = rng.normal(0.0, self.noise_std, size=(length, len(RAY_DIRECTIONS)))
            ranges = range_table(room.layout, self.max_range)[rows, cols]
            observations.append(ranges + noise.astype(np.float32))
            positions.append(walk.positions)
            contexts.append(room_type)
            room_seeds.append(room_seed)
            done += length
        return SensorEpisodes(observations, positions, np.array(contexts, dtype=np.int8),
                              np.array(room_seeds, dtype=np.uint64))

    def __repr__(self) -> str:
        return (f"RangeSensorWorld(rooms={self.rooms!r}, noise_std={self.noise_std}, "
                f"max_range={self.max_range}, "
                f"mean_visit={self.mean_visit})")
