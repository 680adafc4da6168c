"""Grid worlds the robot explores: any ASCII map, the four-room world and the
paper's rooms world (y-rooms and s-rooms).

A world is plain data (numpy arrays and shapes); the walk itself runs in the
Rust core (:func:`context_discovery.simulate`) or, for cross-checking, in
:mod:`context_discovery.reference`. ``docs/simulation.md`` gives the exact
rules both implement.

Conventions: a cell is ``(row, column)``, row 0 at the top. ``layout`` is a
``bool`` array of shape ``(H, W)``, ``True`` where the cell is occupied (a
wall). ``contexts`` is an ``int8`` array of the same shape: the ground-truth
context of each free cell, -1 for cells that belong to no context (hallways,
corridors) and for walls.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from importlib import resources

import numpy as np

__all__ = [
    "GridWorld",
    "FourRooms",
    "RoomsWorld",
    "World",
    "OBSERVATION_MODELS",
    "parse_shape",
    "neighborhood_codes",
    "DEFAULT_OBJECT_SETS",
]

#: The observation models every world supports.
OBSERVATION_MODELS = ("neighborhood", "position")

#: Largest map side the native core accepts (positions are stored as int16).
MAX_SIDE = 32767


def _parse_ascii(text: str, what: str) -> np.ndarray:
    """Parse ``#``/``.`` rows into a bool array (True = occupied)."""
    if not isinstance(text, str):
        raise TypeError(f"{what} must be a str of '#' and '.' rows, got {type(text).__name__}")
    rows = [row.strip() for row in text.strip().splitlines()]
    rows = [row for row in rows if row]
    if not rows:
        raise ValueError(f"{what} is empty")
    width = len(rows[0])
    for i, row in enumerate(rows):
        if len(row) != width:
            raise ValueError(
                f"{what}: row {i} has {len(row)} characters, row 0 has {width} (rows must be "
                "of equal length)"
            )
        bad = set(row) - {"#", "."}
        if bad:
            raise ValueError(
                f"{what}: row {i} has unknown character(s) {sorted(bad)!r}; "
                "use '#' for occupied and '.' for free"
            )
    return np.array([[ch == "#" for ch in row] for row in rows], dtype=bool)


def parse_shape(text: str) -> np.ndarray:
    """Parse an object shape (``#`` occupied, ``.`` free) into a bool array.

    >>> parse_shape("#.#\\n.#.").astype(int).tolist()
    [[1, 0, 1], [0, 1, 0]]
    """
    shape = _parse_ascii(text, "object shape")
    if not shape.any():
        raise ValueError(f"object shape {text!r} has no occupied ('#') cell")
    return shape


def neighborhood_codes(layout: np.ndarray) -> np.ndarray:
    """The ``"neighborhood"`` observation of every cell of a map.

    Parameters
    ----------
    layout : ndarray of bool, shape (H, W)
        True where a cell is occupied.

    Returns
    -------
    ndarray of int64, shape (H, W)
        Bit ``3 * (dr + 1) + (dc + 1)`` is set when ``(r + dr, c + dc)`` is
        occupied or outside the map (``docs/simulation.md``).
    """
    layout = np.asarray(layout, dtype=bool)
    occ = np.pad(layout, 1, constant_values=True)
    h, w = layout.shape
    code = np.zeros((h, w), dtype=np.int64)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            bit = 3 * (dr + 1) + (dc + 1)
            code |= occ[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w].astype(np.int64) << bit
    return code


class GridWorld:
    """A static grid world given by its occupancy map.

    Parameters
    ----------
    layout : array_like of bool, shape (H, W)
        ``True`` where the cell is a wall. Every border cell must be a wall and
        at least one cell must be free.
    contexts : array_like of int, shape (H, W), optional
        The ground-truth context of each free cell (``-1`` for none). Defaults
        to 0 for every free cell: a single context.
    name : str, optional
        A label used in reports.
    """

    def __init__(
        self,
        layout: np.ndarray,
        contexts: np.ndarray | None = None,
        name: str = "grid",
    ) -> None:
        layout = np.asarray(layout)
        if layout.ndim != 2:
            raise ValueError(f"layout must be 2-D (H, W), got shape {layout.shape}")
        if layout.dtype != bool:
            raise TypeError(f"layout must be a bool array (True = wall), got dtype {layout.dtype}")
        height, width = layout.shape
        if height < 3 or width < 3:
            raise ValueError(f"layout must be at least 3x3, got {height}x{width}")
        if height > MAX_SIDE or width > MAX_SIDE:
            raise ValueError(f"layout sides must be at most {MAX_SIDE}, got {height}x{width}")
        border = np.concatenate([layout[0], layout[-1], layout[:, 0], layout[:, -1]])
        if not border.all():
            free = np.argwhere(~layout)
            on_border = free[
                (free[:, 0] == 0)
                | (free[:, 0] == height - 1)
                | (free[:, 1] == 0)
                | (free[:, 1] == width - 1)
            ][0]
            raise ValueError(
                f"the map needs walls all around: cell (row {on_border[0]}, column "
                f"{on_border[1]}) on the border is free"
            )
        if layout.all():
            raise ValueError("the map has no free cell")
        if contexts is None:
            ctx = np.where(layout, -1, 0).astype(np.int8)
        else:
            contexts = np.asarray(contexts)
            if contexts.shape != layout.shape:
                raise ValueError(
                    f"contexts must have the layout's shape {layout.shape}, got {contexts.shape}"
                )
            if not np.issubdtype(contexts.dtype, np.integer):
                raise TypeError(f"contexts must be integers, got dtype {contexts.dtype}")
            if contexts.min() < -1 or contexts.max() > 127:
                raise ValueError("contexts must lie in [-1, 127]")
            ctx = np.where(layout, -1, contexts).astype(np.int8)
        # A copy, so that freezing it below never touches the caller's array.
        self.layout: np.ndarray = np.array(layout, order="C")
        self.contexts: np.ndarray = np.ascontiguousarray(ctx)
        self.name = name
        self.layout.flags.writeable = False
        self.contexts.flags.writeable = False

    @classmethod
    def from_ascii(
        cls, text: str, contexts: np.ndarray | None = None, name: str = "grid"
    ) -> GridWorld:
        """Build a world from an ASCII map: ``#`` a wall, ``.`` a free cell."""
        return cls(_parse_ascii(text, "map"), contexts=contexts, name=name)

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``: rows and columns of the map."""
        return (int(self.layout.shape[0]), int(self.layout.shape[1]))

    @property
    def free_cells(self) -> np.ndarray:
        """``(n_free, 2)`` int64 array of free cells in row-major order; row ``i``
        is the cell whose ``"position"`` observation is ``i``."""
        return np.argwhere(~self.layout)

    @property
    def n_free(self) -> int:
        """Number of free cells."""
        return int((~self.layout).sum())

    def to_ascii(self) -> str:
        """The map as ``#``/``.`` rows."""
        return "\n".join("".join("#" if v else "." for v in row) for row in self.layout)

    def __repr__(self) -> str:
        h, w = self.shape
        return f"{type(self).__name__}(name={self.name!r}, shape=({h}, {w}), n_free={self.n_free})"


class FourRooms(GridWorld):
    """The classic 13x13 four-room world (104 free cells, Sutton et al. 1999).

    Contexts are the rooms, numbered in row-major order of their first cell
    (0 top-left, 1 top-right, 2 bottom-left, 3 bottom-right); the four hallway
    cells :attr:`HALLWAYS` have context -1.
    """

    #: The hallway cells (row, column).
    HALLWAYS: tuple[tuple[int, int], ...] = ((3, 6), (6, 2), (7, 9), (10, 6))

    def __init__(self) -> None:
        text = resources.files("context_discovery").joinpath("data/fourrooms.txt").read_text()
        layout = _parse_ascii(text, "fourrooms.txt")
        super().__init__(layout, contexts=_rooms_between_hallways(layout, self.HALLWAYS),
                         name="fourrooms")

    def __repr__(self) -> str:
        return "FourRooms()"


def _rooms_between_hallways(
    layout: np.ndarray, hallways: Sequence[tuple[int, int]]
) -> np.ndarray:
    """Label the 4-connected components of the free cells once the hallway
    cells are removed, in row-major order of each component's first cell."""
    from scipy import ndimage

    free = ~layout
    for r, c in hallways:
        free[r, c] = False
    labels, _ = ndimage.label(free)  # 4-connectivity, numbered in row-major order
    return (labels - 1).astype(np.int8)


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
        Room type name -> ASCII object shapes (``#`` occupied, ``.`` free).
        Room types are numbered in the mapping's order; that number is the
        trajectory's ``context``. Defaults to :data:`DEFAULT_OBJECT_SETS`.
    n_objects : int, default 20
        Objects per room.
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
            raise TypeError(
                "object_sets must be a mapping from room type name to a list of ASCII shapes, "
                f"got {type(object_sets).__name__}"
            )
        if not 1 <= len(object_sets) <= 127:
            raise ValueError(f"object_sets must name 1 to 127 room types, got {len(object_sets)}")
        _check_int("size", size, 7, MAX_SIDE - 64)
        _check_int("n_objects", n_objects, 0, 1_000_000)
        _check_int("corridor_length", corridor_length, 1, 64)
        _check_int("max_attempts", max_attempts, 1, 10_000_000)
        sets: dict[str, tuple[str, ...]] = {}
        shapes: list[list[np.ndarray]] = []
        for name, texts in object_sets.items():
            if isinstance(texts, str):
                texts = (texts,)
            texts = tuple(texts)
            if not texts:
                raise ValueError(f"room type {name!r} has no object shape")
            parsed = [parse_shape(t) for t in texts]
            for text, shape in zip(texts, parsed, strict=True):
                h, w = shape.shape
                if size - 3 - h < 1 or size - 3 - w < 1:
                    raise ValueError(
                        f"object {text!r} of room type {name!r} ({h}x{w}) does not fit in a "
                        f"room of size {size}: objects must keep a free cell to every wall"
                    )
            sets[str(name)] = texts
            shapes.append(parsed)
        self.object_sets = sets
        self.shapes = shapes
        self.n_objects = int(n_objects)
        self.size = int(size)
        self.corridor_length = int(corridor_length)
        self.max_attempts = int(max_attempts)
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
        type_index = self._type_index(room_type)
        full = self.furnished_layout(type_index, seed)
        layout = full[: self.size].copy()
        door_r, door_c = self.door
        layout[door_r, door_c] = True
        ctx = self.base_contexts(type_index)[: self.size]
        return GridWorld(layout, contexts=ctx, name=f"{self.room_types[type_index]}-room")

    def furnished_layout(self, room_type: int | str, seed: int = 0) -> np.ndarray:
        """The whole map (room, door, corridor) with a room of ``room_type``
        furnished by a generator seeded with ``seed`` (no room-type draw), as
        during a walk: ``bool`` (H, W), True = occupied. A room that cannot be
        furnished raises ValueError."""
        from . import _native
        from .simulation import check_seed

        return _native.generate_room(
            self.size,
            self.corridor_length,
            [list(shapes) for shapes in self.shapes],
            self.n_objects,
            self.max_attempts,
            self._type_index(room_type),
            check_seed(seed),
        )

    def _type_index(self, room_type: int | str) -> int:
        if isinstance(room_type, str):
            if room_type not in self.object_sets:
                raise ValueError(
                    f"unknown room type {room_type!r}; this world has {list(self.object_sets)}"
                )
            return self.room_types.index(room_type)
        _check_int("room_type", room_type, 0, len(self.object_sets) - 1)
        return int(room_type)

    def __repr__(self) -> str:
        return (
            f"RoomsWorld(object_sets={self.object_sets!r}, n_objects={self.n_objects}, "
            f"size={self.size}, corridor_length={self.corridor_length})"
        )


#: Anything :func:`context_discovery.simulate` accepts.
World = GridWorld | RoomsWorld


def _check_int(name: str, value: object, low: int, high: int) -> None:
    """Raise TypeError for a non-integer and ValueError outside ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    if not low <= int(value) <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {value}")
