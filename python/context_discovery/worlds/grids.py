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
from ..memory import check_memory
from ..validation import as_bool_array, as_int_array, check_array_range

__all__ = [
    "GridWorld",
    "FourRooms",
    "OBSERVATION_MODELS",
    "MOVES",
    "parse_shape",
    "neighborhood_codes",
    "MAP_BYTES_PER_CHAR",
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


#: Bytes of memory :meth:`GridWorld.from_ascii` takes per character of a map
#: of only ``#``, ``.``, letters, spaces, tabs and line breaks, at its peak,
#: the world's arrays included (tracemalloc: 10.0 on a 4000 x 4000 map, 13.8
#: on a map of 3 columns, the narrowest one; 4.0 on blank lines), checked
#: before parsing.
MAP_BYTES_PER_CHAR = 16

#: The same for any other map, parsed row by row in Python (for the messages
#: that name the line and cell of a mistake): per character, and per line
#: (tracemalloc: 3.4 per character on a 1000 x 1000 map, 85 per character on
#: 30000 x 3, i.e. about 4 per character and 330 per line).
MAP_BYTES_PER_CHAR_SLOW, MAP_BYTES_PER_LINE_SLOW = 4, 400

# byte classes of the vectorised parser (any other byte: the row-by-row one)
_OTHER, _BREAK, _BLANK, _CELL = 0, 1, 2, 3
_CLASS = np.zeros(256, dtype=np.uint8)
_CLASS[[ord("\n"), ord("\r")]] = _BREAK
_CLASS[[ord(" "), ord("\t")]] = _BLANK
_CLASS[[ord(c) for c in WALL + FREE + string.ascii_letters]] = _CELL

#: Cells per chunk where a whole-map pass would take 8 bytes per cell.
_CHUNK = 1 << 20

_MAP_HINT = ("use '#' for a wall, '.' for a free cell and a letter for the free cells of a "
             "named room")


def _single_line(row: str) -> WorldError:
    return WorldError(f"map has a single line, {row!r}; a map needs a wall row above "
                      "and below (to read a file: GridWorld.from_ascii(path.read_text()))")


def _map_chars(text: str, checked: bool = True) -> np.ndarray:
    """The cells of an ASCII map as a 2-D array of character codes (uint8),
    with the checks and messages of :func:`_ascii_rows` and
    :func:`_check_characters` (a map of any other character goes through
    them, row by row). ``checked``: check the memory first (not for the
    package's own maps)."""
    if checked:
        check_memory("len(map)", len(text), len(text) * MAP_BYTES_PER_CHAR,
                     f"{MAP_BYTES_PER_CHAR} bytes per character to parse it")
    raw = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    cls = _CLASS[raw]
    if raw.size and cls.min() == _OTHER:
        # a character the vectorised rules do not cover (an unknown one, a
        # vertical tab, ...): Python's own splitlines and strip, as before
        n_lines = text.count("\n") + text.count("\r") + text.count("\v") + 1
        check_memory("len(map)", len(text),
                     len(text) * MAP_BYTES_PER_CHAR_SLOW + n_lines * MAP_BYTES_PER_LINE_SLOW,
                     f"{MAP_BYTES_PER_CHAR_SLOW} bytes per character and "
                     f"{MAP_BYTES_PER_LINE_SLOW} per line ({n_lines} lines) to parse a map "
                     "with characters other than '#', '.', letters and whitespace")
        del raw, cls
        return _map_chars_by_row(text)
    # "\r\n" is one line break, as for splitlines: its "\r" is a blank
    cls[:-1][(raw[:-1] == ord("\r")) & (raw[1:] == ord("\n"))] = _BLANK
    cell = cls == _CELL
    if not cell.any():
        raise WorldError("map is empty")
    first = int(np.argmax(cell))
    last = cell.size - 1 - int(np.argmax(cell[::-1]))
    del cell
    lines_before = int(np.count_nonzero(cls[:first] == _BREAK))  # line of row 0, minus 1
    core_cls, core = cls[first:last + 1], raw[first:last + 1]
    kept = core_cls != _BLANK
    seq_cls = core_cls[kept]  # the rows' cells and the breaks between them
    breaks = seq_cls == _BREAK
    double = breaks[:-1] & breaks[1:]
    if double.any():
        k = int(np.count_nonzero(breaks[:int(np.argmax(double))]))
        raise WorldError(f"map: line {lines_before + k + 2} is blank; the rows of a map or "
                         "shape must follow one another")
    # a row is one run of cells: a blank between two cells of a row is an
    # unknown character, for the row-by-row messages
    run_starts = (core_cls == _CELL) & np.r_[True, core_cls[:-1] != _CELL]
    if int(np.count_nonzero(run_starts)) != int(np.count_nonzero(breaks)) + 1:
        del raw, cls, core_cls, core, kept, seq_cls, breaks, double, run_starts
        return _map_chars_by_row(text)
    ends = np.flatnonzero(breaks)
    lengths = np.diff(np.r_[-1, ends, breaks.size]) - 1
    if lengths.size == 1:
        raise _single_line(core.tobytes().decode("ascii"))
    wrong = np.flatnonzero(lengths != lengths[0])
    if wrong.size:
        k = int(wrong[0])
        raise WorldError(f"map: line {lines_before + k + 1} has {int(lengths[k])} characters, "
                         f"line {lines_before + 1} has {int(lengths[0])} (rows must be of "
                         "equal length)")
    return core[kept][~breaks].reshape(lengths.size, int(lengths[0]))


def _map_chars_by_row(text: str) -> np.ndarray:
    """:func:`_map_chars` in Python, row by row (any character)."""
    rows = _ascii_rows(text, "map")
    if len(rows) == 1:
        raise _single_line(rows[0][1])
    _check_characters(rows, "map", ROOM_LETTERS | {WALL, FREE}, _MAP_HINT)
    return np.array([np.frombuffer(row.encode("ascii"), dtype=np.uint8) for _, row in rows])


def _parse_map(text: str, checked: bool = True
               ) -> tuple[np.ndarray, np.ndarray | None, tuple[str, ...]]:
    """An ASCII map as ``(layout, contexts, context_names)``: the contexts of
    its room letters (in alphabetical order), or None and ``()`` for a map of
    only ``#`` and ``.``. A leading byte-order mark (``\ufeff``) is dropped.
    ``checked``: as for :func:`_map_chars`."""
    if isinstance(text, PurePath):
        raise InvalidTypeError(f"map must be the text of a map, got the path {str(text)!r}; "
                               "read it first: GridWorld.from_ascii(path.read_text())")
    if not isinstance(text, str):
        raise InvalidTypeError(f"map must be a str of '#' and '.' rows, got "
                               f"{type(text).__name__}")
    chars = _map_chars(text.removeprefix("\ufeff"), checked)
    layout = chars == ord(WALL)
    if int(chars.max()) < ord("A"):  # '#' and '.' only: the letters all come after
        return layout, None, ()
    present = np.zeros(256, dtype=bool)
    flat = chars.ravel()
    for start in range(0, flat.size, _CHUNK):  # indexing takes 8 bytes per index
        present[flat[start:start + _CHUNK]] = True
    letters = tuple(c for c in sorted(ROOM_LETTERS) if present[ord(c)])
    lookup = np.full(256, -1, dtype=np.int8)
    lookup[[ord(c) for c in letters]] = np.arange(len(letters), dtype=np.int8)
    return layout, lookup[chars], letters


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
        # int8 throughout when no contexts are given (a map's size in bytes, not 8 times it)
        ctx = np.where(layout, np.int8(-1),
                       np.int8(0) if contexts is None else _checked_contexts(contexts, layout))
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
        the first row of the map, whichever line it is on). A leading
        byte-order mark (``"\ufeff"``, as Windows editors write) is dropped.

        A map of only those characters, spaces, tabs and line breaks is
        parsed with numpy, in tens of nanoseconds per cell; any other
        character sends it through the row-by-row parser that names it. The
        memory either takes (:data:`MAP_BYTES_PER_CHAR` bytes per character
        of ``text``) is checked before anything is allocated.

        Parameters
        ----------
        text : str
            The map.
        contexts : array_like of int, shape (H, W), optional
            Explicit contexts (as in :class:`GridWorld`), for a map without
            room letters.
        name : str, default "grid"
            A label used in reports.

        Raises
        ------
        WorldError
            For a map that breaks a rule above, naming the line.
        CapacityError
            When parsing ``text`` would take more memory than is available.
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
        # the package's own 13 x 13 map: not sized by the user, so no memory check
        layout, contexts, _ = _parse_map(text, checked=False)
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
