"""Paper Figs. 3-5: the test rooms, and where the robot is while a unit is active."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...learning.evaluation import level_sizes, unit_rows
from .canvas import DOOR_COLOUR, cell_patch, context_colour, draw_map, new_figure, save_png

__all__ = [
    "test_rooms_figure",
    "occupancy",
    "select_units",
    "panel_notes",
    "test_room_door",
    "unit_heatmaps",
    "test_room_heatmaps",
    "trajectory_heatmaps",
]


def test_rooms_figure(
    rooms: Sequence[Any], path: str | os.PathLike[str], names: Sequence[str] | None = None,
    doors: Sequence[tuple[int, int] | None] | None = None,
) -> Path:
    """The test rooms side by side (paper Fig. 3): walls and objects dark,
    the (walled-up) door in orange and labelled, and the robot's 3x3
    observation with its bit numbers.

    Parameters
    ----------
    rooms : sequence of GridWorld
        E.g. ``[world.sample_room(t, seed) for t in range(2)]``.
    path : str or path-like
    names : sequence of str, optional
        Panel titles; default the rooms' names.
    doors : sequence of (row, column) or None, optional
        Per room, its door cell; default :func:`test_room_door` of each room
        (where :meth:`RoomsWorld.sample_room` walls it up). None: no door.
    """
    from matplotlib.colors import to_rgb

    k = len(rooms)
    if doors is None:
        doors = [test_room_door(np.asarray(r.layout).shape) for r in rooms]
    fig = new_figure(3.6 * k + 2.2, 4.2)
    grid = fig.add_gridspec(1, k + 1, width_ratios=[1.0] * k + [0.55])
    for i, room in enumerate(rooms):
        ax = fig.add_subplot(grid[0, i])
        name = names[i] if names is not None else getattr(room, "name", f"room {i}")
        draw_map(ax, np.asarray(room.layout), None, f"test {name}")
        door = doors[i]
        if door is not None:
            ax.add_patch(cell_patch(door, to_rgb(DOOR_COLOUR)))
            ax.annotate("door (closed in the test room)", xy=(door[1], door[0] + 0.5),
                        xytext=(0.5, -0.07), textcoords="axes fraction", ha="center",
                        va="top", fontsize=8, color="#a04f00",
                        arrowprops={"arrowstyle": "-|>", "color": "#a04f00", "lw": 1.0})
    # the observation: the 3x3 neighbourhood and its bit numbers
    ax = fig.add_subplot(grid[0, k])
    ax.imshow(np.where(np.arange(9).reshape(3, 3) == 4, 0.45, 0.06), cmap="Greys",
              vmin=0, vmax=1, interpolation="nearest")
    for i in range(9):
        r, c = divmod(i, 3)
        ax.text(c, r, "robot" if i == 4 else f"bit {i}", ha="center", va="center", fontsize=8)
    ax.set_xticks(np.arange(-0.5, 3, 1), minor=True)
    ax.set_yticks(np.arange(-0.5, 3, 1), minor=True)
    ax.grid(which="minor", color="k", linewidth=1)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    ax.set_title("observation: 3x3 occupancy\n(bit set = occupied)", fontsize=9)
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.1, top=0.9, wspace=0.08)
    return save_png(fig, path)


def occupancy(
    units: Sequence[np.ndarray],
    positions: Sequence[np.ndarray],
    shape: tuple[int, int],
    n_units: Sequence[int] | None = None,
) -> list[np.ndarray]:
    """Steps spent in each cell while each unit is active.

    Parameters
    ----------
    units : sequence of ndarray of int, shape (n_levels, n_k)
        Per panel (walk), the rows of
        :func:`~context_discovery.learning.evaluation.unit_rows` (the levels'
        units, and the contexts last).
    positions : sequence of ndarray of int, shape (n_k, 2)
        Per panel, the robot's (row, column) at each step.
    shape : (H, W)
        Map shape (all panels share it).
    n_units : sequence of int, optional
        Units per row (e.g. ``[s.n_units for s in
        level_sizes(model)]``);
        default: the largest unit seen + 1.

    Returns
    -------
    list of ndarray of int64, shape (n_units, n_panels, H, W)
        One per level; ``out[l][u, k]`` counts the steps of panel ``k`` at
        each cell while unit ``u`` of level ``l`` is active (steps with unit
        -1 are left out).
    """
    h, w = shape
    n_levels = int(units[0].shape[0])
    n_panels = len(units)
    out = []
    for li in range(n_levels):
        seen = max(int(max(np.max(u[li]) if u.shape[1] else -1 for u in units)) + 1, 1)
        k_units = seen if n_units is None else max(int(n_units[li]), seen)
        acc = np.zeros(k_units * n_panels * h * w, dtype=np.int64)
        for k, (u, pos) in enumerate(zip(units, positions, strict=True)):
            lab = np.asarray(u[li], dtype=np.int64)
            p = np.asarray(pos, dtype=np.int64)
            ok = lab >= 0
            key = ((lab[ok] * n_panels + k) * h + p[ok, 0]) * w + p[ok, 1]
            acc += np.bincount(key, minlength=acc.size)
        out.append(acc.reshape(k_units, n_panels, h, w))
    return out


def select_units(occ: np.ndarray, n_units: int = 2, min_share: float = 0.01) -> list[int]:
    """Units to show for one level: for panel ``k = 0, 1, ...`` the unit most
    specific to that panel (largest share of its time, after normalising the
    panels to equal length) among units active at least ``min_share`` of the
    level's time; then the most frequent remaining units. All units when the
    level has at most ``n_units``. Deterministic (ties by unit index)."""
    per = occ.reshape(occ.shape[0], occ.shape[1], -1).sum(axis=2).astype(np.float64)
    n_all = per.shape[0]
    if n_all <= n_units:
        return list(range(n_all))
    panel_tot = per.sum(axis=0)
    norm = per / np.maximum(panel_tot, 1.0)[None, :]
    time = norm.sum(axis=1)
    eligible = time >= min_share * time.sum()
    chosen: list[int] = []
    if per.shape[1] > 1:
        spec = norm / np.maximum(time, 1e-300)[:, None]
        for k in range(min(n_units, per.shape[1])):
            cand = [u for u in np.lexsort((np.arange(n_all), -spec[:, k]))
                    if eligible[u] and u not in chosen]
            if cand:
                chosen.append(int(cand[0]))
    for u in np.lexsort((np.arange(n_all), -time)):
        if len(chosen) >= n_units:
            break
        if int(u) not in chosen:
            chosen.append(int(u))
    return chosen


def panel_notes(occ_unit: np.ndarray, level_events: int) -> list[str | None]:
    """The note written in each panel of one unit, or None.

    Parameters
    ----------
    occ_unit : ndarray of int, shape (n_panels, H, W)
        The unit's occupancy (:func:`occupancy`, ``out[level][unit]``).
    level_events : int
        Steps of the level with any unit active, over all panels.

    Returns
    -------
    list of (str or None), one per panel
        A level that never fires says so in every panel, a unit that is never
        active likewise; otherwise a panel (room) in which the unit is never
        active says "no event in this room" (its map would be black at 0%).
    """
    per = np.asarray(occ_unit).reshape(np.asarray(occ_unit).shape[0], -1).sum(axis=1)
    if level_events == 0:
        return ["no event of this\nlevel in the walks"] * per.shape[0]
    if per.sum() == 0:
        return ["unit never active\nin these walks"] * per.shape[0]
    return ["no event in\nthis room" if v == 0 else None for v in per]


def _percent(share: float) -> str:
    """A share as a percentage that reads 0% or 100% only when exact."""
    if 0.0 < share < 0.005:
        return "<1%"
    if 0.995 < share < 1.0:
        return ">99%"
    return f"{share:.0%}"


def test_room_door(shape: tuple[int, int]) -> tuple[int, int]:
    """The walled-up door of a test room of ``shape`` (H, W): the middle of its
    south wall, where :attr:`RoomsWorld.door <context_discovery.RoomsWorld.door>`
    is for a room made by :meth:`RoomsWorld.sample_room`."""
    return (int(shape[0]) - 1, int(shape[1]) // 2)


def _heat_caption(n_panels: int, doors: bool) -> str:
    if n_panels > 1:
        what = ("Colour: the share of the unit's active steps spent in each cell, "
                "P(cell, room | unit active), each walk's steps divided by its length so that "
                "the rooms count equally;\na unit's panels share the colour bar on their right. "
                "Title: level L, unit u, room and the share of the unit's time in that room.")
    else:
        what = ("Colour: the share of the unit's active steps spent in each cell, "
                "P(cell | unit active);\ntitle: level L, unit u and the share of all steps "
                "during which the unit is active.")
    return what + " Light blue: walls and objects" + ("; orange: the (closed) door." if doors
                                                      else ".")


def _heat_panel(ax: Any, img: np.ndarray, cmap: Any, vmax: float, edge: str | None,
                door: tuple[int, int] | None, note: str | None) -> Any:
    im = ax.imshow(img, cmap=cmap, vmin=0.0, vmax=vmax, interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])
    if edge is not None:
        for spine in ax.spines.values():
            spine.set_edgecolor(edge)
            spine.set_linewidth(1.5)
    if door is not None:
        ax.plot([door[1]], [door[0]], "s", color=DOOR_COLOUR, markersize=4.5, mew=0)
    if note is not None:
        ax.text(0.5, 0.5, note, color="w", ha="center", va="center", fontsize=8,
                transform=ax.transAxes)
    return im


def unit_heatmaps(
    units: Sequence[np.ndarray],
    positions: Sequence[np.ndarray],
    layouts: Sequence[np.ndarray],
    path: str | os.PathLike[str],
    names: Sequence[str] | None = None,
    contexts: Sequence[int] | None = None,
    levels: Sequence[int] | None = None,
    units_per_level: int = 2,
    title: str | None = None,
    n_units: Sequence[int] | None = None,
    doors: Sequence[tuple[int, int] | None] | None = None,
) -> Path:
    """Heat maps of where the robot is while chosen units are active
    (paper Figs. 4-5).

    One row per level; per chosen unit (:func:`select_units`) one panel per
    walk and a colour bar. A unit's panels share that colour scale: they show
    the probability ``P(cell, walk | unit active)`` (each walk's steps divided
    by its length, so walks count equally), so a unit that means "in a
    y-room" lights up the y-room panel and leaves the s-room panel dark. Each
    panel's title gives the share of the unit's time spent in that walk; a
    walk in which the unit never fires says "no event in this room"
    (:func:`panel_notes`). A caption states all this.

    Parameters
    ----------
    units : sequence of ndarray of int, shape (n_levels, n_k)
        Per walk, ``unit_rows(model, walk.observations)``
        (:func:`~context_discovery.learning.evaluation.unit_rows`).
    positions : sequence of ndarray, shape (n_k, 2)
        Per walk, the robot's (row, column).
    layouts : sequence of ndarray of bool, shape (H, W)
        Per walk, the map (True = occupied), drawn light blue. All of one shape.
    path : str or path-like
    names : sequence of str, optional
        Walk names (e.g. ``["y-room", "s-room"]``).
    contexts : sequence of int, optional
        Per walk, its true context; colours the panel frames.
    levels : sequence of int, optional
        Levels to show (default all).
    units_per_level : int, default 2
    title : str, optional
    n_units : sequence of int, optional
        Units per level (from the model), so that a unit never active in
        these walks is still shown (as an empty map). A level without any
        event in the walks says so in its row.
    doors : sequence of (row, column) or None, optional
        Per walk, a door cell to mark in orange (default none).
    """
    from matplotlib import colormaps
    from matplotlib.ticker import PercentFormatter

    shape = (int(np.asarray(layouts[0]).shape[0]), int(np.asarray(layouts[0]).shape[1]))
    n_panels = len(units)
    names = list(names) if names is not None else [f"walk {k}" for k in range(n_panels)]
    doors = list(doors) if doors is not None else [None] * n_panels
    occ = occupancy(units, positions, shape, n_units)
    levels = list(range(len(occ))) if levels is None else [int(v) for v in levels]
    lengths = np.array([max(int(np.asarray(p).shape[0]), 1) for p in positions], dtype=np.float64)
    cmap = colormaps["magma"].with_extremes(bad=(0.55, 0.75, 0.95))
    # per unit: its panels, its colour bar, a gap
    ratios = ([1.0] * n_panels + [0.07, 0.36]) * units_per_level
    head, foot = (0.75 if title else 0.3), 0.5
    fig = new_figure(2.05 * n_panels * units_per_level + 0.5 * units_per_level + 0.5,
                  2.25 * len(levels) + head + foot)
    grid = fig.add_gridspec(len(levels), len(ratios), width_ratios=ratios,
                            left=0.04, right=1.0, bottom=foot / fig.get_figheight(),
                            top=1.0 - head / fig.get_figheight(), wspace=0.06, hspace=0.28)
    for row, li in enumerate(levels):
        level_events = int(occ[li].sum())
        for j, u in enumerate(select_units(occ[li], units_per_level)):
            # equal weight per walk: P(cell, walk | unit) with walks normalised
            prob = occ[li][u].astype(np.float64) / lengths[:, None, None]
            total = prob.sum()
            if total > 0:
                prob /= total
            notes = panel_notes(occ[li][u], level_events)
            col = j * (n_panels + 2)
            for k in range(n_panels):
                ax = fig.add_subplot(grid[row, col + k])
                img = np.ma.masked_array(prob[k], mask=np.asarray(layouts[k], dtype=bool))
                edge = context_colour(int(contexts[k])) if contexts is not None else None
                im = _heat_panel(ax, img, cmap, float(prob.max()) if total > 0 else 1.0,
                                 edge, doors[k], notes[k])
                share = (float(prob[k].sum()) if n_panels > 1
                         else float(occ[li][u].sum() / max(level_events, 1)))
                where = f"{names[k]} {_percent(share)}" if n_panels > 1 else \
                    f"active {_percent(share)} of steps"
                ax.set_title(f"L{li} u{u} · {where}", fontsize=7.5)
                if k == 0 and j == 0:
                    box = ax.get_position()
                    fig.text(0.012, (box.y0 + box.y1) / 2, f"level {li}", rotation=90,
                             va="center", ha="center", fontsize=9)
            cax = fig.add_subplot(grid[row, col + n_panels])
            if total > 0:
                bar = fig.colorbar(im, cax=cax, format=PercentFormatter(1.0))
                bar.ax.tick_params(labelsize=6, length=2, pad=1)
                bar.ax.set_title("% per cell", fontsize=6.5)
            else:
                cax.set_visible(False)
    if title:
        fig.suptitle(title, fontsize=10, y=1.0 - 0.08 / fig.get_figheight(), va="top")
    fig.text(0.01, 0.1 / fig.get_figheight(), _heat_caption(n_panels, any(doors)),
             fontsize=7, va="bottom", ha="left")
    return save_png(fig, path)


def test_room_heatmaps(
    model: Any,
    walks: Sequence[Any],
    rooms: Sequence[Any],
    path: str | os.PathLike[str],
    levels: Sequence[int] | None = None,
    units_per_level: int = 2,
    title: str | None = None,
) -> Path:
    """:func:`unit_heatmaps` for walks in fixed test rooms (the paper's
    500,000-step walks, one per room type).

    Parameters
    ----------
    model : HierarchicalTransitionModel
        Fitted.
    walks : sequence of Trajectory
        ``simulate(room, n_steps, seed)`` for each room of ``rooms``.
    rooms : sequence of GridWorld
        The test rooms (``RoomsWorld.sample_room``).
    """
    units = [unit_rows(model, w.observations) for w in walks]
    names = [getattr(r, "name", f"room {k}") for k, r in enumerate(rooms)]
    ctx = [int(np.max(r.contexts)) for r in rooms]
    return unit_heatmaps(
        units, [w.positions for w in walks], [np.asarray(r.layout) for r in rooms], path,
        names=names, contexts=ctx, levels=levels, units_per_level=units_per_level, title=title,
        n_units=[size.n_units for size in level_sizes(model)],
        doors=[test_room_door(np.asarray(r.layout).shape) for r in rooms],
    )


def trajectory_heatmaps(
    model: Any,
    trajectory: Any,
    path: str | os.PathLike[str],
    layout: np.ndarray | None = None,
    levels: Sequence[int] | None = None,
    units_per_level: int = 2,
    context_names: Sequence[str] | None = None,
    title: str | None = None,
) -> Path:
    """:func:`unit_heatmaps` for one trajectory.

    In a world with several room instances (``room_ids`` varying, the rooms
    world), the steps are split by their true context: one panel per room
    type (in-room steps only), aggregating every room of that type. In a
    static map, one panel of all steps. Without ``layout``, the cells never
    visited are drawn as occupied.
    """
    pos = np.asarray(trajectory.positions, dtype=np.int64)
    ctx = np.asarray(trajectory.context, dtype=np.int64)
    units = unit_rows(model, trajectory.observations)
    n_units = [size.n_units for size in level_sizes(model)]
    if layout is None:
        h, w = int(pos[:, 0].max()) + 2, int(pos[:, 1].max()) + 2
        layout = np.ones((h, w), dtype=bool)
        layout[pos[:, 0], pos[:, 1]] = False
    layout = np.asarray(layout, dtype=bool)
    rooms_world = np.unique(np.asarray(trajectory.room_ids)).shape[0] > 1
    if rooms_world and (ctx >= 0).any():
        types = [int(t) for t in np.unique(ctx[ctx >= 0])]
        sel = [ctx == t for t in types]
        # the panels show the room only (its walls included), not the corridor
        inroom = pos[ctx >= 0]
        layout = layout[: int(inroom[:, 0].max()) + 2, : int(inroom[:, 1].max()) + 2]
        names = [context_names[t] if context_names is not None and t < len(context_names)
                 else f"context {t}" for t in types]
        # a cell is drawn occupied in a panel when it is never visited there
        layouts = []
        for s in sel:
            lay = np.ones_like(layout)
            lay[pos[s, 0], pos[s, 1]] = False
            layouts.append(lay)
        return unit_heatmaps(
            [units[:, s] for s in sel], [pos[s] for s in sel], layouts, path, names=names,
            contexts=types, levels=levels, units_per_level=units_per_level, title=title,
            n_units=n_units,
        )
    return unit_heatmaps(
        [units], [pos], [layout], path, names=[str(getattr(trajectory, "world", "walk"))],
        levels=levels, units_per_level=units_per_level, title=title, n_units=n_units,
    )

