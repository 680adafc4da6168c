"""The paper's rooms world: rooms of two (or more) types, told apart only by
the objects inside them, behind a door and a corridor."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .. import _native
from ..errors import InvalidParameterError, InvalidTypeError, WorldError
from ..validation import check_int, check_seed
from .grids import GridWorld, neighborhood_codes, parse_shape

__all__ = ["RoomsWorld", "DEFAULT_OBJECT_SETS"]


#: The default object sets: a "y" shape for y-rooms and an "s" shape for s-rooms.
DEFAULT_OBJECT_SETS: dict[str, tuple[str, ...]] = {
    "y": ("#.#\n.#.\n.#.",),
    "s": (".##\n##.",),
}


class RoomsWorld:
    """The paper's world: rooms of two (or more) types, told apart only by the
    objects inside them, behind a door and a corridor.

    A room is ``size`` x ``size`` tiles including its walls, with a door in the
    middle of its south wall leading into a dead-end corridor of
    ``corridor_length`` cells. Each time the robot steps from the door into the
    corridor, a new room is generated: its type is drawn uniformly, and
    ``n_objects`` objects drawn uniformly from that type's set are placed
    uniformly at random, not overlapping and not touching (8-neighbourhood)
    one another or a wall. ``docs/simulation.md`` has the exact procedure.

    Parameters
    ----------
    object_sets : mapping of str to sequence of str, optional
        Room type name -> ASCII object shapes (``#`` occupied, ``.`` free,
        rows separated by newlines or ``/``: ``"#.#/.#./.#."``), a list of
        them or one str. Room types are numbered in the mapping's order; that
        number is the trajectory's ``context``. Defaults to
        :data:`DEFAULT_OBJECT_SETS`.
    n_objects : int, default 20
        Objects per room. More than could fit in a room however they were
        placed (``docs/simulation.md``) raise
        :class:`~context_discovery.errors.WorldError` at once.
    size : int, default 50
        Side of a room, walls included.
    corridor_length : int, default 3
        Free corridor cells below the door.
    max_attempts : int, default 1000
        Placement attempts per object before room generation fails.
    """

    def __init__(
        self,
        object_sets: Mapping[str, Sequence[str]] | None = None,
        n_objects: int = 20,
        size: int = 50,
        corridor_length: int = 3,
        max_attempts: int = 1000,
    ) -> None:
        if object_sets is None:
            object_sets = DEFAULT_OBJECT_SETS
        if not isinstance(object_sets, Mapping):
            raise InvalidTypeError(
                "object_sets must be a mapping from room type name to a list of ASCII shapes, "
                f"got {type(object_sets).__name__}"
            )
        self.size = check_int("size", size)
        self.n_objects = check_int("n_objects", n_objects)
        self.corridor_length = check_int("corridor_length", corridor_length)
        self.max_attempts = check_int("max_attempts", max_attempts)
        self.object_sets: dict[str, tuple[str, ...]] = {}
        self.shapes: list[list[np.ndarray]] = []
        for name, texts in object_sets.items():
            texts = _shape_texts(name, texts)
            self.object_sets[name] = texts
            self.shapes.append([parse_shape(t) for t in texts])
        # the value and geometry rules (ranges, objects that fit) are the core's
        _native.validate_rooms(self.size, self.corridor_length, self.shapes,
                               list(self.object_sets), self.n_objects, self.max_attempts)
        for name, parsed in zip(self.object_sets, self.shapes, strict=True):
            _check_room_area(name, parsed, self.n_objects, self.size)
        self.name = "rooms"

    @property
    def room_types(self) -> tuple[str, ...]:
        """Room type names; index = context value."""
        return tuple(self.object_sets)

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` of the whole map: the room, the corridor and its end wall."""
        return (self.size + self.corridor_length + 1, self.size)

    @property
    def door(self) -> tuple[int, int]:
        """The door cell (row, column) in the room's south wall."""
        return (self.size - 1, self.size // 2)

    @property
    def default_start(self) -> tuple[int, int]:
        """The first corridor cell, just below the door."""
        return (self.size, self.size // 2)

    def base_layout(self) -> np.ndarray:
        """The map without objects: ``bool`` (H, W), True = wall."""
        h, w = self.shape
        layout = np.ones((h, w), dtype=bool)
        layout[1 : self.size - 1, 1 : self.size - 1] = False
        door_r, door_c = self.door
        layout[door_r : door_r + self.corridor_length + 1, door_c] = False
        return layout

    def base_contexts(self, room_type: int = 0) -> np.ndarray:
        """Contexts of the map for a room of ``room_type``: ``int8`` (H, W)."""
        h, w = self.shape
        ctx = np.full((h, w), -1, dtype=np.int8)
        ctx[1 : self.size - 1, 1 : self.size - 1] = room_type
        return ctx

    def sample_room(self, room_type: int | str, seed: int = 0) -> GridWorld:
        """One generated room of the given type, as a closed :class:`GridWorld`
        (door walled up, corridor removed): the paper's fixed "test rooms".

        The objects are placed exactly as during a walk, with a generator seeded
        by ``seed``.
        """
        type_index = self.type_index(room_type)
        full = self.furnished_layout(type_index, seed)
        layout = full[: self.size].copy()
        door_r, door_c = self.door
        layout[door_r, door_c] = True
        ctx = self.base_contexts(type_index)[: self.size]
        return GridWorld(layout, contexts=ctx, name=f"{self.room_types[type_index]}-room",
                         context_names=self.room_types)

    def furnished_layout(self, room_type: int | str, seed: int = 0) -> np.ndarray:
        """The whole map (room, door, corridor) with a room of ``room_type``
        furnished by a generator seeded with ``seed`` (no room-type draw), as
        during a walk: ``bool`` (H, W), True = occupied. A room that cannot be
        furnished raises ValueError."""
        return _native.generate_room(
            self.size,
            self.corridor_length,
            [list(shapes) for shapes in self.shapes],
            list(self.room_types),
            self.n_objects,
            self.max_attempts,
            self.type_index(room_type),
            check_seed(seed),
        )

    def type_specific_observations(
        self, n_rooms: int = 100, seed: int = 0
    ) -> dict[int, np.ndarray]:
        """The room-type-specific ``"neighborhood"`` observations, from the
        world itself (not from any walk).

        For each room type, ``n_rooms`` rooms are generated with
        :meth:`sample_room` (seeds ``seed, seed + 1, ...``) and the
        observations of all their interior free cells collected. An
        observation is specific to a type when it occurs in that type's rooms
        and in no other type's. With 100 rooms of 20 objects per type, every
        observation that the objects can produce with a reasonable
        probability is found.

        Returns
        -------
        dict of int to ndarray of int64
            Room type index -> its sorted specific observations.
        """
        n_rooms = check_int("n_rooms", n_rooms, 1)
        seed = check_seed(seed)
        check_seed(seed + n_rooms - 1, name="seed + n_rooms - 1 (the last room's seed)")
        seen: list[set[int]] = []
        for k in range(len(self.room_types)):
            obs: set[int] = set()
            for i in range(n_rooms):
                room = self.sample_room(k, seed=seed + i)
                codes = neighborhood_codes(room.layout)
                interior = (~room.layout) & (room.contexts >= 0)
                obs.update(np.unique(codes[interior]).tolist())
            seen.append(obs)
        out = {}
        for k, own in enumerate(seen):
            others = set().union(*(s for j, s in enumerate(seen) if j != k))
            out[k] = np.array(sorted(own - others), dtype=np.int64)
        return out

    def type_index(self, room_type: int | str) -> int:
        """The index (context value) of a room type given by name or index."""
        if isinstance(room_type, str):
            if room_type not in self.object_sets:
                raise InvalidParameterError(
                    f"unknown room type {room_type!r}; this world has {list(self.object_sets)}"
                )
            return self.room_types.index(room_type)
        return check_int("room_type", room_type, 0, len(self.object_sets) - 1)

    def __repr__(self) -> str:
        return (
            f"RoomsWorld(object_sets={self.object_sets!r}, n_objects={self.n_objects}, "
            f"size={self.size}, corridor_length={self.corridor_length}, "
            f"max_attempts={self.max_attempts})"
        )


def _shape_texts(name: object, texts: object) -> tuple[str, ...]:
    """The shapes of one room type as a non-empty tuple of str (one str is one
    shape)."""
    if not isinstance(name, str):
        raise InvalidTypeError(f"object_sets: room type names must be str, got "
                               f"{type(name).__name__} {name!r}")
    if isinstance(texts, str):
        return (texts,)
    if not isinstance(texts, Sequence) or not all(isinstance(t, str) for t in texts):
        raise InvalidTypeError(f"object_sets[{name!r}] must be a list of ASCII shapes (str), "
                               f"got {texts!r}")
    if not texts:
        raise WorldError(f"room type {name!r} has no object shape")
    return tuple(texts)


def _check_room_area(name: str, shapes: list[np.ndarray], n_objects: int, size: int) -> None:
    """Refuse ``n_objects`` objects that cannot all fit in a room however they
    are placed.

    Objects may not touch, so the cells of each object grown by one cell to
    the right, below and diagonally below-right are disjoint from those of
    every other object, and they all lie in the ``(size - 3)``-square that
    holds the placement area. Even the smallest shape then needs that much
    room per object.
    """
    grown = min(_grown_area(shape) for shape in shapes)
    if n_objects * grown > (size - 3) ** 2:
        raise WorldError(
            f"n_objects={n_objects} objects of room type {name!r} cannot fit in a room of size "
            f"{size}: each needs at least {grown} of its {(size - 3) ** 2} cells (objects may "
            "not touch); use fewer or smaller objects or a larger room"
        )


def _grown_area(shape: np.ndarray) -> int:
    """Cells of ``shape`` (bool, (h, w)) grown by one cell right, down and
    down-right."""
    h, w = shape.shape
    grown = np.zeros((h + 1, w + 1), dtype=bool)
    for dr in (0, 1):
        for dc in (0, 1):
            grown[dr : dr + h, dc : dc + w] |= shape
    return int(grown.sum())
