"""Static grid worlds: any ASCII map and the four-room world.

A world is plain data (numpy arrays and shapes); the walk itself runs in the
Rust core (:func:`context_discovery.simulate`) or, for cross-checking, in
:mod:`context_discovery.worlds.reference`. ``docs/simulation.md`` gives the exact
rules both implement.

Conventions: a cell is ``(row, column)``, row 0 at the top. ``layout`` is a
``bool`` array of shape ``(H, W)``, ``True`` where the cell is occupied (a
wall). ``contexts`` is an ``int8`` array of the same shape: the ground-truth
context of each free cell, -1 for cells that belong to no context (hallways,
corridors) and for walls.
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib import resources

import numpy as np
from scipy import ndimage

__all__ = [
    "GridWorld",
    "FourRooms",
    "OBSERVATION_MODELS",
    "parse_shape",
    "neighborhood_codes",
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
        text = resources.files(__package__ or "").joinpath("maps/fourrooms.txt").read_text()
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
    free = ~layout
    for r, c in hallways:
        free[r, c] = False
    labels, _ = ndimage.label(free)  # 4-connectivity, numbered in row-major order
    return (labels - 1).astype(np.int8)
