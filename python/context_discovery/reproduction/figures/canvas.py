"""Drawing helpers shared by the figures: a pyplot-free Agg figure, atomic
PNG output without metadata, the context colours and map drawing."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ...files import atomic_write

__all__ = ["CONTEXT_COLOURS", "NONE_COLOUR", "DOOR_COLOUR", "DPI", "new_figure", "save_png",
           "context_colour", "cell_patch", "draw_map"]

#: Colours of the contexts (rooms, room types); -1 (none) is grey.
CONTEXT_COLOURS = ("#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#ff7f0e", "#8c564b")
#: The colour of no context (-1): hallways, doors, corridors.
NONE_COLOUR = "#7f7f7f"
#: The colour that marks a door.
DOOR_COLOUR = "#ff7f0e"
#: Resolution of every figure written, dots per inch.
DPI = 100


def new_figure(width: float, height: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def save_png(fig: Any, path: str | os.PathLike[str]) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically, without metadata."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        path = path.with_suffix(path.suffix + ".png")
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=DPI,
                                              metadata={"Software": None}))
    return path


def context_colour(ctx: int) -> str:
    return NONE_COLOUR if ctx < 0 else CONTEXT_COLOURS[ctx % len(CONTEXT_COLOURS)]


def cell_patch(cell: tuple[int, int], colour: Any) -> Any:
    """A filled square over grid cell ``(row, column)`` of an ``imshow`` map."""
    from matplotlib.patches import Rectangle

    return Rectangle((cell[1] - 0.5, cell[0] - 0.5), 1.0, 1.0, facecolor=colour,
                     edgecolor="none")


def draw_map(ax: Any, layout: np.ndarray, contexts: np.ndarray | None = None,
              title: str = "") -> None:
    """Walls dark, free cells white or tinted by their context."""
    from matplotlib.colors import to_rgb

    h, w = layout.shape
    img = np.ones((h, w, 3))
    if contexts is not None:
        for ctx in np.unique(contexts[~layout]):
            rgb = np.asarray(to_rgb(context_colour(int(ctx))))
            sel = (~layout) & (contexts == ctx)
            img[sel] = 0.55 + 0.45 * rgb if ctx >= 0 else (0.85, 0.85, 0.85)
    img[layout] = (0.15, 0.15, 0.15)
    ax.imshow(img, interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)

