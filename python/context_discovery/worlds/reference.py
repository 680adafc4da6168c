"""Pure-Python reference implementation of the simulator and of the counting.

Everything the Rust core (:mod:`context_discovery._native`) computes, written
again for clarity, with plain Python loops over Python ints: the generator
(:class:`SplitMix64`, :class:`Xoshiro256StarStar`), the random walk in a
:class:`~context_discovery.worlds.GridWorld` (and so :class:`FourRooms`) and in
the :class:`~context_discovery.worlds.RoomsWorld` (room generation included),
both observation models, and the transition counting of
:mod:`context_discovery.counting`.

It follows ``docs/simulation.md`` draw for draw, so that for one seed
:func:`simulate` here and :func:`context_discovery.simulate` give identical
trajectories; the tests check that. numpy is used only to read the inputs and
to build the output arrays, never inside the loops. It is slow (a few
microseconds per step) and meant for cross-checking, not for experiments.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse

from ..errors import InvalidParameterError, InvalidTypeError, SequenceError, WorldError
from ..validation import as_int_array, check_seed
from .grids import GridWorld
from .rooms import RoomsWorld
from .simulation import Trajectory, check_walk

__all__ = [
    "SplitMix64",
    "Xoshiro256StarStar",
    "neighborhood_code",
    "generate_room",
    "simulate",
    "transitions",
    "lookup_transitions",
    "transition_counts",
    "run_length",
]

_MASK64 = (1 << 64) - 1

#: Largest symbol the counting functions accept (as the Rust core: 2**32 - 1).
_MAX_SYMBOL = (1 << 32) - 1

#: The moves, in the order they are listed: up, down, left, right.
MOVES: tuple[tuple[int, int], ...] = ((-1, 0), (1, 0), (0, -1), (0, 1))


# --------------------------------------------------------------------------------------
# Generator
# --------------------------------------------------------------------------------------


class SplitMix64:
    """SplitMix64 (Steele, Lea & Flood 2014), used to seed xoshiro256**.

    >>> hex(SplitMix64(0).next())
    '0xe220a8397b1dcdaf'
    """

    def __init__(self, seed: int) -> None:
        self.state = check_seed(seed)

    def next(self) -> int:
        """The next 64-bit output."""
        self.state = (self.state + 0x9E3779B97F4A7C15) & _MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
        return z ^ (z >> 31)


def _rotl(x: int, k: int) -> int:
    """Rotate the 64-bit word ``x`` left by ``k`` bits."""
    return ((x << k) | (x >> (64 - k))) & _MASK64


class Xoshiro256StarStar:
    """xoshiro256** (Blackman & Vigna 2018), its state seeded by four successive
    :class:`SplitMix64` outputs of ``seed``."""

    def __init__(self, seed: int) -> None:
        splitmix = SplitMix64(seed)
        self.s = [splitmix.next() for _ in range(4)]

    def next(self) -> int:
        """The next 64-bit output."""
        s = self.s
        result = (_rotl((s[1] * 5) & _MASK64, 7) * 9) & _MASK64
        t = (s[1] << 17) & _MASK64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = _rotl(s[3], 45)
        return result

    def bounded(self, n: int) -> int:
        """An integer in ``[0, n)`` from exactly one :meth:`next` draw: Lemire's
        multiply-shift without rejection, ``((next() >> 32) * n) >> 32``, for
        ``1 <= n <= 2**32``."""
        if not 1 <= n <= 1 << 32:
            raise InvalidParameterError(f"bounded(n) needs 1 <= n <= 2**32, got {n}")
        return ((self.next() >> 32) * n) >> 32


# --------------------------------------------------------------------------------------
# Maps and observations
# --------------------------------------------------------------------------------------

#: A map as nested lists: ``occupied[r][c]`` is True for a wall or an object.
Grid = list[list[bool]]


def neighborhood_code(occupied: Grid, r: int, c: int) -> int:
    """The ``"neighborhood"`` observation at ``(r, c)``: bit ``3 * (dr + 1) + (dc + 1)``
    is set when cell ``(r + dr, c + dc)`` is occupied or outside the map."""
    height, width = len(occupied), len(occupied[0])
    code = 0
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            rr, cc = r + dr, c + dc
            if not (0 <= rr < height and 0 <= cc < width) or occupied[rr][cc]:
                code |= 1 << (3 * (dr + 1) + (dc + 1))
    return code


def _free_moves(occupied: Grid, r: int, c: int) -> list[tuple[int, int]]:
    """The free cells reachable in one move, in the order up, down, left, right."""
    height, width = len(occupied), len(occupied[0])
    cells = []
    for dr, dc in MOVES:
        rr, cc = r + dr, c + dc
        if 0 <= rr < height and 0 <= cc < width and not occupied[rr][cc]:
            cells.append((rr, cc))
    return cells


def _step(rng: Xoshiro256StarStar, occupied: Grid, r: int, c: int) -> tuple[int, int]:
    """One move of the uniform policy: always exactly one draw."""
    cells = _free_moves(occupied, r, c)
    if not cells:
        rng.bounded(1)  # no free neighbour: the draw is still made, the robot stays
        return r, c
    return cells[rng.bounded(len(cells))]


# --------------------------------------------------------------------------------------
# Start cell (the type and sign checks are context_discovery.simulation's)
# --------------------------------------------------------------------------------------


def _free_start(occupied: Grid, r: int, c: int) -> tuple[int, int]:
    """Check that a given start ``(r, c)`` is a free cell of the map."""
    height, width = len(occupied), len(occupied[0])
    if not (0 <= r < height and 0 <= c < width):
        raise WorldError(f"start (row {r}, column {c}) is outside the {height}x{width} map")
    if occupied[r][c]:
        raise WorldError(f"start (row {r}, column {c}) is not a free cell")
    return r, c


# --------------------------------------------------------------------------------------
# Rooms world: room generation
# --------------------------------------------------------------------------------------


class _Shape:
    """An object shape: its height, width and occupied cells in row-major order."""

    def __init__(self, shape: np.ndarray) -> None:
        rows: list[list[bool]] = shape.tolist()
        self.height, self.width = len(rows), len(rows[0])
        self.cells = [
            (dr, dc)
            for dr in range(self.height)
            for dc in range(self.width)
            if rows[dr][dc]
        ]


def _place_objects(
    world: RoomsWorld, room_type: int, rng: Xoshiro256StarStar, shapes: list[list[_Shape]]
) -> Grid:
    """Place ``world.n_objects`` objects of ``room_type`` as ``docs/simulation.md``
    says; return the object cells as an ``S`` x ``S`` grid (True = object)."""
    size = world.size
    objects = [[False] * size for _ in range(size)]
    choices = shapes[room_type]
    for i in range(world.n_objects):
        shape = choices[rng.bounded(len(choices))]
        for _ in range(world.max_attempts):
            r0 = 2 + rng.bounded(size - 3 - shape.height)
            c0 = 2 + rng.bounded(size - 3 - shape.width)
            if _fits(objects, shape, r0, c0):
                for dr, dc in shape.cells:
                    objects[r0 + dr][c0 + dc] = True
                break
        else:
            raise WorldError(
                f"could not place object {i + 1} of {world.n_objects} in a room of type "
                f"{room_type} ({world.room_types[room_type]!r}) after {world.max_attempts} "
                f"attempts: the object set does not fit in a room of size {world.size} (use "
                "fewer or smaller objects, a larger room, or more attempts)"
            )
    return objects


def _fits(objects: Grid, shape: _Shape, r0: int, c0: int) -> bool:
    """True when no shape cell at ``(r0, c0)`` has a placed object cell in its 3x3
    neighbourhood (no overlap, no touching)."""
    for dr, dc in shape.cells:
        r, c = r0 + dr, c0 + dc
        for ar in (-1, 0, 1):
            for ac in (-1, 0, 1):
                if objects[r + ar][c + ac]:
                    return False
    return True


def _parsed_shapes(world: RoomsWorld) -> list[list[_Shape]]:
    return [[_Shape(s) for s in type_shapes] for type_shapes in world.shapes]


def _room_map(base: Grid, objects: Grid) -> Grid:
    """The map with a room's objects: the base layout plus the object cells."""
    size = len(objects)
    occupied = [row[:] for row in base]
    for r in range(size):
        for c in range(size):
            if objects[r][c]:
                occupied[r][c] = True
    return occupied


def generate_room(world: RoomsWorld, room_type: int | str, seed: int) -> np.ndarray:
    """The map of one generated room of ``room_type``: ``bool`` (H, W), True = occupied.

    The generator is seeded with ``seed`` and, with no room-type draw, the
    objects are placed exactly as during a walk. This mirrors the native
    generator behind :meth:`RoomsWorld.sample_room` (whose layout is the first
    ``size`` rows of this map, with the door walled up).
    """
    if not isinstance(world, RoomsWorld):
        raise InvalidTypeError(f"world must be a RoomsWorld, got {type(world).__name__}")
    type_index = world.type_index(room_type)
    rng = Xoshiro256StarStar(check_seed(seed))
    objects = _place_objects(world, type_index, rng, _parsed_shapes(world))
    return np.array(_room_map(world.base_layout().tolist(), objects), dtype=bool)


# --------------------------------------------------------------------------------------
# The walk
# --------------------------------------------------------------------------------------


def _check_position_ids(n_ids: int) -> None:
    if n_ids > 1 << 16:
        raise WorldError(
            f'the "position" observation needs {n_ids} ids, more than fit in uint16 (65536)'
        )


def _walk_grid(
    world: GridWorld,
    n_steps: int,
    rng: Xoshiro256StarStar,
    observation: str,
    start: tuple[int, int] | None,
) -> tuple[list[int], list[tuple[int, int]], list[int], list[int]]:
    occupied: Grid = world.layout.tolist()
    contexts: list[list[int]] = world.contexts.tolist()
    height, width = world.shape
    free = [(r, c) for r in range(height) for c in range(width) if not occupied[r][c]]
    rank = {cell: i for i, cell in enumerate(free)}
    if observation == "position":
        _check_position_ids(len(free))
    if start is None:
        r, c = free[rng.bounded(len(free))]  # the first draw
    else:
        r, c = _free_start(occupied, *start)  # used as is: no draw

    obs, pos, ctx, rooms = [], [], [], []
    for _ in range(n_steps):
        if observation == "position":
            obs.append(rank[(r, c)])
        else:
            obs.append(neighborhood_code(occupied, r, c))
        pos.append((r, c))
        ctx.append(contexts[r][c])
        rooms.append(0)
        r, c = _step(rng, occupied, r, c)
    return obs, pos, ctx, rooms


def _walk_rooms(
    world: RoomsWorld,
    n_steps: int,
    rng: Xoshiro256StarStar,
    observation: str,
    start: tuple[int, int] | None,
) -> tuple[list[int], list[tuple[int, int]], list[int], list[int]]:
    size = world.size
    height, width = world.shape
    base: Grid = world.base_layout().tolist()
    shapes = _parsed_shapes(world)
    door = world.door
    corridor = world.default_start  # the first corridor cell, just below the door
    if observation == "position":
        _check_position_ids(height * width)

    def new_room() -> tuple[int, Grid]:
        room_type = rng.bounded(len(shapes))
        return room_type, _room_map(base, _place_objects(world, room_type, rng, shapes))

    # The first room (id 0) is generated before step 0; a given start must be
    # free in it.
    room_type, occupied = new_room()
    room_id = 0
    r, c = corridor if start is None else _free_start(occupied, *start)

    obs, pos, ctx, rooms = [], [], [], []
    for _ in range(n_steps):
        if observation == "position":
            obs.append(r * width + c)
        else:
            obs.append(neighborhood_code(occupied, r, c))
        pos.append((r, c))
        inside = 1 <= r <= size - 2 and 1 <= c <= size - 2
        ctx.append(room_type if inside else -1)
        rooms.append(room_id)
        nr, nc = _step(rng, occupied, r, c)
        if (r, c) == door and (nr, nc) == corridor:
            room_type, occupied = new_room()
            room_id += 1
        r, c = nr, nc
    return obs, pos, ctx, rooms


def simulate(
    world: GridWorld | RoomsWorld,
    n_steps: int,
    seed: int = 0,
    observation: str = "neighborhood",
    start: tuple[int, int] | None = None,
) -> Trajectory:
    """Walk ``n_steps`` steps of the uniform random policy in ``world``.

    The same contract, arguments, checks and result as
    :func:`context_discovery.simulate` (see ``docs/simulation.md``), in pure
    Python.

    Parameters
    ----------
    world : GridWorld or RoomsWorld
        The world (a :class:`FourRooms` is a :class:`GridWorld`).
    n_steps : int
        Number of recorded steps, at least 1.
    seed : int
        Generator seed in ``[0, 2**64 - 1]``.
    observation : {"neighborhood", "position"}
        The observation model.
    start : (row, column), optional
        The start cell; by default a uniformly drawn free cell of a
        :class:`GridWorld`, the first corridor cell of a :class:`RoomsWorld`.
    """
    n_steps, seed, observation, start = check_walk(world, n_steps, seed, observation, start)
    rng = Xoshiro256StarStar(seed)
    if isinstance(world, RoomsWorld):
        obs, pos, ctx, rooms = _walk_rooms(world, n_steps, rng, observation, start)
    else:
        obs, pos, ctx, rooms = _walk_grid(world, n_steps, rng, observation, start)
    return Trajectory(
        observations=np.array(obs, dtype=np.uint16),
        positions=np.array(pos, dtype=np.int16).reshape(n_steps, 2),
        context=np.array(ctx, dtype=np.int8),
        room_ids=np.array(rooms, dtype=np.int32),
        observation=observation,
        seed=seed,
        world=getattr(world, "name", type(world).__name__),
    )


# --------------------------------------------------------------------------------------
# Counting
# --------------------------------------------------------------------------------------


def _as_int_list(values: Any, what: str) -> list[int]:
    """A 1-D integer array as a list of Python ints in ``[0, 2**32 - 1]``."""
    ints = [int(v) for v in as_int_array(values, what).tolist()]
    for t, v in enumerate(ints):
        if not 0 <= v <= _MAX_SYMBOL:
            raise SequenceError(
                f"{what}: symbols must be integers in [0, 2**32 - 1]; element {t} is {v}"
            )
    return ints


def _sequence(seq: Any, starts: Any) -> tuple[list[int], list[bool]]:
    """Flatten ``seq`` to its values and an episode-start mask (True where an
    episode starts), with the input rules of :mod:`context_discovery.counting`:
    a non-empty list or tuple whose items are all 1-D is a list of episodes
    (then ``starts`` must be None); anything else is one 1-D sequence, and
    ``starts`` an optional bool mask of its shape."""
    if isinstance(seq, list | tuple) and seq and all(np.ndim(e) == 1 for e in seq):
        if starts is not None:
            raise SequenceError("give either a list of episodes or a starts mask, not both")
        values: list[int] = []
        mask: list[bool] = []
        for i, episode in enumerate(seq):
            part = _as_int_list(episode, f"episode {i}")
            mask.extend(t == 0 for t in range(len(part)))
            values.extend(part)
        return values, mask
    values = _as_int_list(seq, "seq")
    if starts is None:
        return values, [False] * len(values)
    starts_array = np.asarray(starts)
    if starts_array.dtype != bool or starts_array.shape != (len(values),):
        # One class for dtype and shape, as the native counting.
        raise SequenceError(
            f"starts must be a bool array of the sequence's shape ({len(values)},), got "
            f"{starts_array.dtype} {starts_array.shape}"
        )
    return values, [bool(v) for v in starts_array.tolist()]


def transitions(seq: Any, starts: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """The transition (``seq[t] -> seq[t + 1]``) taken at each step, as node ids.

    Returns ``(nodes, pairs)``: ``nodes`` int64 ``(n - 1,)``, the row of
    ``pairs`` holding ``(seq[t], seq[t + 1])``, or -1 where ``seq[t + 1]``
    starts a new episode; ``pairs`` int64 ``(m, 2)``, the unique pairs in
    lexicographic order. ``seq`` is a 1-D integer array or a list of them
    (episodes); ``starts`` an optional bool mask, True where an episode starts.
    """
    values, mask = _sequence(seq, starts)
    seen: set[tuple[int, int]] = set()
    for t in range(len(values) - 1):
        if not mask[t + 1]:
            seen.add((values[t], values[t + 1]))
    pairs = sorted(seen)
    ids = {pair: i for i, pair in enumerate(pairs)}
    nodes = []
    for t in range(len(values) - 1):
        nodes.append(-1 if mask[t + 1] else ids[(values[t], values[t + 1])])
    return (
        np.array(nodes, dtype=np.int64),
        np.array(pairs, dtype=np.int64).reshape(len(pairs), 2),
    )


def _pair_table(pairs: Any) -> list[tuple[int, int]]:
    """An (m, 2) integer table as a list of pairs of Python ints, checked to be
    in ``[0, 2**32 - 1]`` and strictly increasing in lexicographic order."""
    array = np.asarray(pairs)
    if array.ndim != 2 or array.shape[1] != 2:
        raise SequenceError(f"pairs must have shape (m, 2), got shape {array.shape}")
    if array.size and not np.issubdtype(array.dtype, np.integer):
        raise InvalidTypeError(f"pairs must hold integers, got dtype {array.dtype}")
    rows = [(int(a), int(b)) for a, b in array.tolist()]
    for i, (a, b) in enumerate(rows):
        if not (0 <= a <= _MAX_SYMBOL and 0 <= b <= _MAX_SYMBOL):
            raise SequenceError(
                f"pairs must hold integers in [0, 2**32 - 1]; row {i} ({a}, {b}) is out of "
                "range"
            )
        if i and rows[i - 1] >= (a, b):
            raise SequenceError(
                f"pairs must be strictly increasing in lexicographic order; row {i} "
                f"({a}, {b}) does not come after row {i - 1} {rows[i - 1]}"
            )
    return rows


def lookup_transitions(seq: Any, pairs: Any, starts: Any = None) -> np.ndarray:
    """The row of ``pairs`` holding ``(seq[t], seq[t + 1])`` at each step, int64
    ``(n - 1,)``; -1 where no row does or ``seq[t + 1]`` starts a new episode.
    ``pairs`` is an (m, 2) integer table, strictly increasing in lexicographic
    order (as the ``pairs`` of :func:`transitions`); ``seq`` and ``starts`` as
    in :func:`transitions`."""
    values, mask = _sequence(seq, starts)
    ids = {pair: i for i, pair in enumerate(_pair_table(pairs))}
    nodes = []
    for t in range(len(values) - 1):
        nodes.append(-1 if mask[t + 1] else ids.get((values[t], values[t + 1]), -1))
    return np.array(nodes, dtype=np.int64)


def transition_counts(nodes: Any, n_nodes: int) -> scipy.sparse.csr_array:
    """Counts of ``nodes[t] -> nodes[t + 1]`` for the ``t`` where both are ``>= 0``
    (-1 marks a gap): a canonical ``(n_nodes, n_nodes)`` int64 CSR array."""
    if isinstance(n_nodes, bool) or not isinstance(n_nodes, int | np.integer) or n_nodes < 0:
        # A ValueError for any type, as the native counting says.
        raise InvalidParameterError(f"n_nodes must be a non-negative integer, got {n_nodes!r}")
    n_nodes = int(n_nodes)
    ids = [int(v) for v in as_int_array(nodes, "nodes").tolist()]
    for t, v in enumerate(ids):
        if not -1 <= v < n_nodes:
            raise SequenceError(
                f"node ids must be in [-1, {n_nodes - 1}] (n_nodes = {n_nodes}); "
                f"element {t} is {v}"
            )
    counts: dict[tuple[int, int], int] = {}
    for t in range(len(ids) - 1):
        a, b = ids[t], ids[t + 1]
        if a >= 0 and b >= 0:
            counts[(a, b)] = counts.get((a, b), 0) + 1
    indptr = [0] * (n_nodes + 1)
    indices: list[int] = []
    data: list[int] = []
    for (a, b), count in sorted(counts.items()):
        indptr[a + 1] += 1
        indices.append(b)
        data.append(count)
    for a in range(n_nodes):
        indptr[a + 1] += indptr[a]
    return scipy.sparse.csr_array(
        (
            np.array(data, dtype=np.int64),
            np.array(indices, dtype=np.int64),
            np.array(indptr, dtype=np.int64),
        ),
        shape=(n_nodes, n_nodes),
    )


def run_length(seq: Any, starts: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Collapse repeats: the value of each maximal run and the index of its first
    element, both int64. A run also breaks where an episode starts."""
    values, mask = _sequence(seq, starts)
    run_values: list[int] = []
    run_starts: list[int] = []
    for t, v in enumerate(values):
        if t == 0 or mask[t] or v != values[t - 1]:
            run_values.append(v)
            run_starts.append(t)
    return np.array(run_values, dtype=np.int64), np.array(run_starts, dtype=np.int64)

