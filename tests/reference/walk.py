"""The random walk, both observation models and the room generator, in pure
Python, draw for draw as ``docs/simulation.md`` states them."""

from __future__ import annotations

import numpy as np

from context_discovery.errors import InvalidTypeError, WorldError
from context_discovery.validation import check_seed
from context_discovery.worlds.grids import MOVES, GridWorld
from context_discovery.worlds.rooms import RoomsWorld
from context_discovery.worlds.simulation import Trajectory, check_walk

from .rng import Xoshiro256StarStar

__all__ = ["MOVES", "neighborhood_code", "generate_room", "simulate"]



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
