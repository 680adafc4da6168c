"""Paper Figs. 1 and 2: the four-room map, the transition matrix of its states or
observations, and their spectral embedding as pairwise 2-D projections."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ...learning import counting, spectral
from ...worlds.grids import FourRooms
from .canvas import context_colour, draw_map, new_figure, save_png

__all__ = ["coordinate_pairs", "fourrooms_figure"]


def _walk_symbols(trajectory: Any, world: Any) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """The walk as symbol codes ``0..n-1`` with each symbol's room.

    Returns ``(codes, n, room, share)``: states are the free cells (their room
    from the map, ``share`` 1); observations are those seen in the walk, each
    assigned to the room it is made in most often, ``share`` the fraction of
    its steps in that room (0 when only seen in hallways, room -1).
    """
    obs = np.asarray(trajectory.observations, dtype=np.int64)
    ctx = np.asarray(trajectory.context, dtype=np.int64)
    contexts = np.asarray(world.contexts, dtype=np.int64)
    if trajectory.observation == "position":
        cells = world.free_cells
        n = int(world.n_free)
        return obs, n, contexts[cells[:, 0], cells[:, 1]], np.ones(n)
    n_ctx = int(max(contexts.max(), ctx.max())) + 1
    present = np.unique(obs)
    n = int(present.shape[0])
    code = np.searchsorted(present, obs)
    table = np.bincount(code * (n_ctx + 1) + (ctx + 1), minlength=n * (n_ctx + 1))
    table = table.reshape(n, n_ctx + 1)[:, 1:].astype(np.float64)  # drop context -1
    tot = table.sum(axis=1)
    room = np.where(tot > 0, table.argmax(axis=1), -1)
    share = np.where(tot > 0, table.max(axis=1) / np.maximum(tot, 1), 0.0)
    return code, n, room, share


def coordinate_pairs(n_components: int, max_coordinates: int = 4) -> list[tuple[int, int]]:
    """The pairs ``(i, j)``, ``i < j``, of the first ``max_coordinates``
    embedding coordinates, one 2-D panel each (a single coordinate is paired
    with itself, drawn as a strip)."""
    k = min(int(n_components), max_coordinates)
    if k < 2:
        return [(0, 0)]
    return [(i, j) for i in range(k) for j in range(i + 1, k)]


def _eigen_label(index: int, eigenvalue: complex) -> str:
    lam = complex(eigenvalue)
    if np.isnan(lam.real):
        return f"eigenvector {index + 1} (none)"
    value = f"{lam.real:.3f}" if lam.imag == 0 else f"{lam.real:.2f}{lam.imag:+.2f}i"
    return f"eigenvector {index + 1} (λ={value})"


def _draw_embedding(fig: Any, spec: Any, emb: np.ndarray, eigenvalues: np.ndarray,
                    colours: np.ndarray, sizes: float | np.ndarray) -> list[Any]:
    """Small multiples of the embedding: one scatter per coordinate pair."""
    pairs = coordinate_pairs(emb.shape[1])
    ncols = min(len(pairs), 3)
    nrows = -(-len(pairs) // ncols)
    grid = spec.subgridspec(nrows, ncols, wspace=0.42, hspace=0.55)
    axes = []
    for p, (i, j) in enumerate(pairs):
        ax = fig.add_subplot(grid[p // ncols, p % ncols])
        y = emb[:, j] if j != i else np.zeros(emb.shape[0])
        ax.scatter(emb[:, i], y, c=colours, s=sizes, edgecolors="k", linewidths=0.2)
        ax.set_xlabel(_eigen_label(i, eigenvalues[i]), fontsize=7, labelpad=1)
        if j != i:
            ax.set_ylabel(_eigen_label(j, eigenvalues[j]), fontsize=7, labelpad=1)
        ax.tick_params(labelsize=6, length=2, pad=1)
        ax.locator_params(nbins=3)
        axes.append(ax)
    return axes


def fourrooms_figure(
    trajectory: Any,
    path: str | os.PathLike[str],
    world: Any = None,
    n_components: int = 4,
    variant: spectral.Variant = "njw",
    title: str | None = None,
) -> Path:
    """Paper Fig. 1 (``"position"`` walk) or Fig. 2 (``"neighborhood"`` walk).

    Three parts: the map (free cells tinted by room, hallways grey); the
    transition probability matrix ``T`` (rows: from, columns: to) of the
    states, ordered by room, or of the observations seen in the walk, ordered
    by their majority room; the spectral embedding
    (:func:`context_discovery.spectral.embed`, ``n_components`` dimensions)
    as small multiples, one scatter per pair of its first four coordinates
    (:func:`coordinate_pairs`; each axis names its eigenvector and
    eigenvalue), so that clusters apart in any direction of the embedding are
    seen apart. A state is coloured by its room (hallways grey); an
    observation by the room in which it is made most often, lighter the less
    it belongs to that room (the share of its steps in the room: purity),
    with its area growing with its frequency; a caption says so.

    Parameters
    ----------
    trajectory : Trajectory
        A walk in the four-room world.
    path : str or path-like
        Output PNG.
    world : GridWorld, optional
        The map; default :class:`~context_discovery.worlds.FourRooms`.
    n_components : int, default 4
        Embedding dimension (the paper: 4).
    variant : {"njw", "paper"}, default "njw"
        Embedding variant.
    title : str, optional
        Figure title.

    Returns
    -------
    pathlib.Path
    """
    from matplotlib.colors import to_rgb

    world = FourRooms() if world is None else world
    full = trajectory.observation == "position"
    obs, n, room, share = _walk_symbols(trajectory, world)
    counts = counting.symbol_counts(obs, n).toarray()
    freq = counts.sum(axis=1) + counts.sum(axis=0)
    rows = counts.sum(axis=1, keepdims=True)
    trans = np.divide(counts, rows, out=np.zeros_like(counts), where=rows > 0)
    n_rooms = int(room.max()) + 1
    order = np.lexsort((-freq, np.where(room < 0, n_rooms, room)))
    emb, eigenvalues = spectral.embed(counts, n_components, variant=variant,
                                      return_eigenvalues=True)

    fig = new_figure(16.0, 5.3)
    grid = fig.add_gridspec(1, 3, width_ratios=[1.0, 1.15, 1.8], wspace=0.2)
    draw_map(fig.add_subplot(grid[0, 0]), np.asarray(world.layout),
              np.asarray(world.contexts), "the world (rooms tinted, hallways grey)")
    ax_t = fig.add_subplot(grid[0, 1])
    im = ax_t.imshow(trans[np.ix_(order, order)], cmap="Greys", interpolation="nearest",
                     vmin=0, vmax=max(float(trans.max()), 1e-12))
    what = "states" if full else "observations"
    ax_t.set_title(f"transition probabilities T ({n} {what}, ordered by room)", fontsize=9)
    ax_t.set_xlabel(f"to ({what[:-1]} index)")
    ax_t.set_ylabel(f"from ({what[:-1]} index)")
    fig.colorbar(im, ax=ax_t, fraction=0.046, pad=0.04).set_label("P(to | from)", fontsize=8)
    colours = np.array([to_rgb(context_colour(int(c))) for c in room]).reshape(-1, 3)
    light = np.clip(share, 0.25, 1.0)[:, None]  # 1 for states
    colours = colours * light + (1.0 - light)
    sizes = 12.0 if full else 8.0 + 80.0 * np.sqrt(freq / max(freq.max(), 1.0))
    axes = _draw_embedding(fig, grid[0, 2], emb, eigenvalues, colours, sizes)
    axes[min(1, len(axes) - 1)].set_title(
        f"spectral embedding ({n_components}-D '{variant}'): each pair of coordinates",
        fontsize=9)
    caption = ("embedding colours: the room of the state; grey: hallway cells" if full else
               "embedding colours: the room where the observation is made most often; "
               "lighter = lower purity (share of its steps in that room); "
               "larger marker = more frequent")
    fig.text(0.99, 0.015, caption, ha="right", va="bottom", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0.02, right=0.99, bottom=0.16, top=0.86)
    return save_png(fig, path)

