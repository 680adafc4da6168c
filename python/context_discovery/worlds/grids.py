"""Static grid worlds: any ASCII map and the four-room world.

A world is plain data (numpy arrays and shapes); the walk itself runs in the
Rust core (:func:`context_discovery.simulate`) or, for cross-checking, in the
pure-Python reference of the tests (``tests/reference/``). ``docs/simulation.md``
gives the exact rules both implement.

Conventions: a cell is ``(row, column)``, row 0 at the top. ``layout`` is a
``bool`` array of shape ``(H, W)``, ``True`` where the cell is occupied (a
wall). ``contexts`` is an ``int8`` array of the same shape: the ground-truth
context of each free cell, -1 for cells that belong to no context (hallways,
corridors) and for walls. An ASCII map can set the contexts itself with room
letters (:meth:`GridWorld.from_ascii`).
"""

from __future__ import annotations

import string
from collections.abc import Sequence
from importlib import resources
from pathlib import PurePath

import numpy as np

from .. import _native
from ..errors import InvalidParameterError, InvalidTypeError, WorldError
from ..validation import as_bool_array, as_int_array, check_array_range

__all__ = [
    "GridWorld",
    "FourRooms",
    "OBSERVATION_MODELS",
    "MOVES",
    "parse_shape",
    "neighborhood_codes",
]

#: The observation models every world supports.
OBSERVATION_MODELS = ("neighborhood", "position")

#: The moves, in the order the walk lists them (the action numbers of the
#: environments): up, down, left, right, as (row, column) offsets.
MOVES: tuple[tuple[int, int], ...] = ((-1, 0), (1, 0), (0, -1), (0, 1))

#: Largest map side the native core accepts (positions are stored as int16).
MAX_SIDE: int = _native.MAX_SIDE

#: A wall and a free cell of no named room in an ASCII map or shape.
WALL, FREE = "#", "."

#: The characters that mark the free cells of a named room in an ASCII map.
ROOM_LETTERS = frozenset(string.ascii_letters)


def _ascii_rows(text: object, what: str) -> list[tuple[int, str]]:
    """The rows of an ASCII drawing, each with its line number counted from 1.

    Blank lines before and after the drawing are dropped and each row is
    stripped of the whitespace around it (indentation); a blank line between
    rows, rows of unequal length or an empty drawing raise WorldError.
    """
    if not isinstance(text, str):
        raise InvalidTypeError(f"{what} must be a str of '#' and '.' rows, got "
                               f"{type(text).__name__}")
    lines = [(number, line.strip()) for number, line in enumerate(text.splitlines(), 1)]
    rows = [(number, row) for number, row in lines if row]
    if not rows:
        raise WorldError(f"{what} is empty")
    for number, row in lines[rows[0][0] - 1 : rows[-1][0]]:
        if not row:
            raise WorldError(f"{what}: line {number} is blank; the rows of a map or shape must "
                             "follow one another")
    first, width = rows[0][0], len(rows[0][1])
    for number, row in rows:
        if len(row) != width:
            raise WorldError(f"{what}: line {number} has {len(row)} characters, line {first} "
                             f"has {width} (rows must be of equal length)")
    return rows


def _check_characters(rows: list[tuple[int, str]], what: str, allowed: frozenset[str],
                      hint: str) -> None:
    """Name the first character outside ``allowed``, by line (from 1) and by
    cell (row and column of the map, from 0)."""
    for map_row, (number, row) in enumerate(rows):
        for column, char in enumerate(row):
            if char not in allowed:
                raise WorldError(f"{what}: line {number} has unknown character {char!r} at cell "
                                 f"(row {map_row}, column {column}); {hint}")


def parse_shape(text: str) -> np.ndarray:
    """Parse an object shape into a bool array (True = occupied).

    ``#`` is an occupied cell and ``.`` a free one; rows are separated by
    newlines or by ``/``, so ``"#.#/.#./.#."`` is the y shape. Messages count
    lines from 1. At least one cell must be occupied.

    >>> parse_shape("#.#/.#.").astype(int).tolist()
    [[1, 0, 1], [0, 1, 0]]
    """
    what = f"object shape {text!r}"
    rows = _ascii_rows(text.replace("/", "\n") if isinstance(text, str) else text, what)
    _check_characters(rows, what, frozenset(WALL + FREE),
                      "use '#' for occupied and '.' for free")
    shape = np.array([[char == WALL for char in row] for _, row in rows], dtype=bool)
    if not shape.any():
        raise WorldError(f"{what} has no occupied ('#') cell")
    return shape


def _parse_map(text: str) -> tuple[np.ndarray, np.ndarray | None, tuple[str, ...]]:
    """An ASCII map as ``(layout, contexts, context_names)``: the contexts of
    its room letters (in alphabetical order), or None and ``()`` for a map of
    only ``#`` and ``.``."""
    if isinstance(text, PurePath):
        raise InvalidTypeError(f"map must be the text of a map, got the path {str(text)!r}; "
                               "read it first: GridWorld.from_ascii(path.read_text())")
    rows = _ascii_rows(text, "map")
    if len(rows) == 1:
        raise WorldError(f"map has a single line, {rows[0][1]!r}; a map needs a wall row above "
                         "and below (to read a file: GridWorld.from_ascii(path.read_text()))")
    _check_characters(rows, "map", ROOM_LETTERS | {WALL, FREE},
                      "use '#' for a wall, '.' for a free cell and a letter for the free "
                      "cells of a named room")
    chars = np.array([list(row) for _, row in rows])
    layout = chars == WALL
    letters = tuple(sorted(set(chars.ravel().tolist()) & ROOM_LETTERS))
    if not letters:
        return layout, None, ()
    contexts = np.full(chars.shape, -1, dtype=np.int8)
    for k, letter in enumerate(letters):
        contexts[chars == letter] = k
    return layout, contexts, letters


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
    layout = as_bool_array(layout, "layout", ndim=2)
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
        The ground-truth context of each free cell, in ``[-1, 127]`` (``-1``
        for none); ignored on walls. Defaults to 0 for every free cell: a
        single context.
    name : str, optional
        A label used in reports.
    context_names : sequence of str, optional
        ``context_names[k]`` names context ``k``; one name at least for each
        context value used. Defaults to ``"0"``, ``"1"``, ...

    Attributes
    ----------
    layout : ndarray of bool, shape (H, W)
        Read-only copy of ``layout``.
    contexts : ndarray of int8, shape (H, W)
        Read-only; -1 on walls.
    context_names : tuple of str
        One name per context value ``0 .. max(contexts)``.
    """

    def __init__(
        self,
        layout: np.ndarray,
        contexts: np.ndarray | None = None,
        name: str = "grid",
        context_names: Sequence[str] | None = None,
    ) -> None:
        layout = as_bool_array(layout, "layout", ndim=2)
        if not isinstance(name, str):
            raise InvalidTypeError(f"name must be a str, got {type(name).__name__} {name!r}")
        ctx = np.where(layout, -1, 0 if contexts is None else _checked_contexts(contexts, layout))
        ctx = np.ascontiguousarray(ctx, dtype=np.int8)
        # the geometry rules (size, walls all around, a free cell) are the core's
        _native.validate_grid(np.ascontiguousarray(layout), ctx)
        # Copies, so that freezing them below never touches the caller's arrays.
        self.layout: np.ndarray = np.array(layout, order="C")
        self.contexts: np.ndarray = ctx
        self.name = name
        self.context_names = _checked_context_names(context_names, int(self.contexts.max()))
        self.layout.flags.writeable = False
        self.contexts.flags.writeable = False

    @classmethod
    def from_ascii(
        cls, text: str, contexts: np.ndarray | None = None, name: str = "grid"
    ) -> GridWorld:
        """Build a world from an ASCII map.

        The map format, one character per cell:

        * ``#`` a wall;
        * a letter (``a``-``z``, ``A``-``Z``) a free cell of the room of that
          name;
        * ``.`` a free cell of no room (a hallway, a corridor: context -1).

        The rooms' contexts are numbered in alphabetical order of their
        letters (``A`` before ``a``), and ``context_names`` holds the
        letters: a map of rooms ``a``, ``b`` and ``c`` has contexts 0, 1 and
        2, named ``("a", "b", "c")``. A map of only ``#`` and ``.`` has one
        context, 0, for every free cell. Rows must have equal lengths and
        follow one another; blank lines before and after the map and the
        whitespace around each row are ignored. Every border cell must be a
        wall.

        Messages name a line of ``text`` counted from 1, as an editor does,
        and a cell by its (row, column) in the map, counted from 0 (row 0 is
        the first row of the map, whichever line it is on).

        Parameters
        ----------
        text : str
            The map.
        contexts : array_like of int, shape (H, W), optional
            Explicit contexts (as in :class:`GridWorld`), for a map without
            room letters.
        name : str, default "grid"
            A label used in reports.
        """
        layout, letter_contexts, letters = _parse_map(text)
        if letter_contexts is None:
            return cls(layout, contexts=contexts, name=name)
        if contexts is not None:
            raise InvalidParameterError(
                f"contexts: the map names its rooms with letters {''.join(letters)!r}; give "
                "either room letters or a contexts array, not both"
            )
        return cls(layout, contexts=letter_contexts, name=name, context_names=letters)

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
        """The map as text rows that :meth:`from_ascii` reads back: ``#`` a
        wall and, when every context is named by a letter (a map read with
        room letters), each free cell's letter or ``.`` for context -1;
        otherwise ``.`` for every free cell."""
        lettered = all(n in ROOM_LETTERS for n in self.context_names) and self.context_names
        chars = np.where(self.layout, WALL, FREE)
        if lettered:
            for k, letter in enumerate(self.context_names):
                chars[self.contexts == k] = letter
        return "\n".join("".join(row) for row in chars.tolist())

    def __repr__(self) -> str:
        h, w = self.shape
        return f"{type(self).__name__}(name={self.name!r}, shape=({h}, {w}), n_free={self.n_free})"


class FourRooms(GridWorld):
    """The classic 13x13 four-room world (104 free cells, Sutton et al. 1999).

    Contexts are the rooms, numbered in row-major order of their first cell
    (0 top-left, 1 top-right, 2 bottom-left, 3 bottom-right; see
    ``context_names``); the four hallway cells :attr:`HALLWAYS` have
    context -1.
    """

    #: The hallway cells (row, column).
    HALLWAYS: tuple[tuple[int, int], ...] = ((3, 6), (6, 2), (7, 9), (10, 6))

    #: The names of contexts 0 to 3.
    ROOM_NAMES: tuple[str, ...] = ("top-left", "top-right", "bottom-left", "bottom-right")

    def __init__(self) -> None:
        # The map's rooms are the letters a-d, in the order of ROOM_NAMES.
        text = resources.files(__package__ or "").joinpath("maps/fourrooms.txt").read_text()
        layout, contexts, _ = _parse_map(text)
        super().__init__(layout, contexts=contexts, name="fourrooms",
                         context_names=self.ROOM_NAMES)

    def __repr__(self) -> str:
        return "FourRooms()"


def _checked_contexts(contexts: object, layout: np.ndarray) -> np.ndarray:
    """``contexts`` as an integer array of the layout's shape in ``[-1, 127]``."""
    ctx = as_int_array(contexts, "contexts", ndim=2)
    if ctx.shape != layout.shape:
        raise InvalidParameterError(
            f"contexts must have the layout's shape {layout.shape}, got {ctx.shape}"
        )
    check_array_range("contexts", ctx, -1, 127)
    return ctx


def _checked_context_names(names: object, max_context: int) -> tuple[str, ...]:
    """One name per context ``0 .. max_context``: ``names`` checked, or
    ``"0"``, ``"1"``, ... by default."""
    if names is None:
        return tuple(str(k) for k in range(max_context + 1))
    if isinstance(names, str) or not isinstance(names, Sequence) \
            or not all(isinstance(n, str) for n in names):
        raise InvalidTypeError(f"context_names must be a sequence of str, got {names!r}")
    if len(names) <= max_context:
        raise InvalidParameterError(
            f"context_names has {len(names)} names, the contexts go up to {max_context}"
        )
    return tuple(names)
