"""The paper's figures, made from your own runs.

Every function takes data (trajectories, fitted models, experiment results)
and an output path, writes one PNG and returns its path. Figures are drawn on
:class:`matplotlib.figure.Figure` objects with the Agg canvas, without pyplot,
so no global backend is changed and nothing opens a window. Output is
deterministic: no randomness is drawn here, and the PNG carries no
``Software`` or date metadata, so equal inputs give byte-identical files (for
one matplotlib version). Files are written atomically (a temporary file
renamed into place).

* :func:`fourrooms_figure`: paper Figs. 1 and 2, the four-room map, the
  transition probability matrix of the states (``"position"`` walk) or of the
  observations (``"neighborhood"`` walk), and the spectral embedding
  projected to 3-D, coloured by room.
* :func:`test_rooms_figure`: the test rooms (paper Fig. 3, one per type).
* :func:`unit_heatmaps`: paper Figs. 4-5, for chosen units at each level,
  where the robot is while the unit is active; one panel per test room.
* :func:`trajectory_heatmaps`: the same for any trajectory (panels per
  context in the rooms world).
* :func:`level_metrics_figure`: per-level context accuracy and bits per step,
  the paper's settings beside the defaults.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..files import atomic_write
from ..learning import counting, spectral
from ..worlds.grids import FourRooms

__all__ = [
    "fourrooms_figure",
    "test_rooms_figure",
    "unit_heatmaps",
    "test_room_heatmaps",
    "trajectory_heatmaps",
    "level_metrics_figure",
    "select_units",
    "occupancy",
]

#: Colours of the contexts (rooms, room types); -1 (none) is grey.
CONTEXT_COLOURS = ("#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#ff7f0e", "#8c564b")
_NONE_COLOUR = "#7f7f7f"
_DPI = 100


def _figure(width: float, height: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=_DPI)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically, without metadata."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        path = path.with_suffix(path.suffix + ".png")
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=_DPI,
                                              metadata={"Software": None}))
    return path


def _colour(ctx: int) -> str:
    return _NONE_COLOUR if ctx < 0 else CONTEXT_COLOURS[ctx % len(CONTEXT_COLOURS)]


def _draw_map(ax: Any, layout: np.ndarray, contexts: np.ndarray | None = None,
              title: str = "") -> None:
    """Walls dark, free cells white or tinted by their context."""
    from matplotlib.colors import to_rgb

    h, w = layout.shape
    img = np.ones((h, w, 3))
    if contexts is not None:
        for ctx in np.unique(contexts[~layout]):
            rgb = np.asarray(to_rgb(_colour(int(ctx))))
            sel = (~layout) & (contexts == ctx)
            img[sel] = 0.55 + 0.45 * rgb if ctx >= 0 else (0.85, 0.85, 0.85)
    img[layout] = (0.15, 0.15, 0.15)
    ax.imshow(img, interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)


# ------------------------------------------------------------ four rooms
def fourrooms_figure(
    trajectory: Any,
    path: str | os.PathLike[str],
    world: Any = None,
    n_components: int = 4,
    variant: str = "njw",
    title: str | None = None,
) -> Path:
    """Paper Fig. 1 (``"position"`` walk) or Fig. 2 (``"neighborhood"`` walk).

    Three panels: the map (free cells tinted by room, hallways grey); the
    transition probability matrix ``T`` (rows: from, columns: to) of the
    states, ordered by room, or of the observations seen in the walk, ordered
    by their majority room; the spectral embedding
    (:func:`context_discovery.spectral.embed`, ``n_components`` dimensions)
    projected onto its first three coordinates. A state is coloured by its
    room (hallways grey); an observation by the room in which it is made most
    often, lighter the less it belongs to that room (the share of its steps
    in the room), with its size growing with its frequency.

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
    obs = np.asarray(trajectory.observations, dtype=np.int64)
    ctx = np.asarray(trajectory.context, dtype=np.int64)
    full = trajectory.observation == "position"
    layout = np.asarray(world.layout)
    contexts = np.asarray(world.contexts, dtype=np.int64)
    n_ctx = int(max(contexts.max(), ctx.max())) + 1
    if full:
        n = world.n_free
        cells = world.free_cells
        sym_ctx = contexts[cells[:, 0], cells[:, 1]]
        share = np.ones(n)
        present = np.arange(n)
    else:
        present = np.unique(obs)
        n = int(present.shape[0])
        code = np.searchsorted(present, obs)
        table = np.bincount(code * (n_ctx + 1) + (ctx + 1), minlength=n * (n_ctx + 1))
        table = table.reshape(n, n_ctx + 1)[:, 1:].astype(np.float64)  # drop context -1
        tot = table.sum(axis=1)
        sym_ctx = np.where(tot > 0, table.argmax(axis=1), -1)
        share = np.where(tot > 0, table.max(axis=1) / np.maximum(tot, 1), 0.0)
        obs = code
    counts = counting.symbol_counts(obs, n).toarray()
    freq = counts.sum(axis=1) + counts.sum(axis=0)
    rows = counts.sum(axis=1, keepdims=True)
    trans = np.divide(counts, rows, out=np.zeros_like(counts), where=rows > 0)
    order = np.lexsort((-freq, np.where(sym_ctx < 0, n_ctx, sym_ctx)))
    emb = spectral.embed(counts, n_components, variant=variant)

    fig = _figure(13.5, 4.4)
    ax_map = fig.add_subplot(1, 3, 1)
    _draw_map(ax_map, layout, contexts, "the world (rooms tinted, hallways grey)")
    ax_t = fig.add_subplot(1, 3, 2)
    im = ax_t.imshow(trans[np.ix_(order, order)], cmap="Greys", interpolation="nearest",
                     vmin=0, vmax=max(float(trans.max()), 1e-12))
    what = "states" if full else "observations"
    ax_t.set_title(f"transition probabilities T ({n} {what}, ordered by room)", fontsize=9)
    ax_t.set_xlabel("to")
    ax_t.set_ylabel("from")
    fig.colorbar(im, ax=ax_t, fraction=0.046, pad=0.04)
    ax3 = fig.add_subplot(1, 3, 3, projection="3d")
    colours = np.array([to_rgb(_colour(int(c))) for c in sym_ctx]).reshape(-1, 3)
    light = np.clip(share, 0.25, 1.0)[:, None]  # 1 for states
    colours = colours * light + (1.0 - light)
    sizes = 14.0 if full else 8.0 + 80.0 * np.sqrt(freq / max(freq.max(), 1.0))
    ax3.scatter(emb[:, 0], emb[:, 1], emb[:, 2] if emb.shape[1] > 2 else np.zeros(n),
                c=colours, s=sizes, depthshade=False, edgecolors="k", linewidths=0.2)
    ax3.set_title(f"spectral embedding ({n_components}-D '{variant}', first 3 coordinates)",
                  fontsize=9)
    ax3.view_init(elev=25, azim=-60)
    for setter in (ax3.set_xticklabels, ax3.set_yticklabels, ax3.set_zticklabels):
        setter([])
    if title:
        fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.1, top=0.86, wspace=0.25)
    return _save(fig, path)


# ------------------------------------------------------------ rooms world
def test_rooms_figure(
    rooms: Sequence[Any], path: str | os.PathLike[str], names: Sequence[str] | None = None
) -> Path:
    """The test rooms side by side (paper Fig. 3): walls and objects dark,
    and the robot's 3x3 observation with its bit numbers.

    Parameters
    ----------
    rooms : sequence of GridWorld
        E.g. ``[world.sample_room(t, seed) for t in range(2)]``.
    path : str or path-like
    names : sequence of str, optional
        Panel titles; default the rooms' names.
    """
    k = len(rooms)
    fig = _figure(3.6 * k + 2.2, 3.9)
    grid = fig.add_gridspec(1, k + 1, width_ratios=[1.0] * k + [0.55])
    for i, room in enumerate(rooms):
        ax = fig.add_subplot(grid[0, i])
        name = names[i] if names is not None else getattr(room, "name", f"room {i}")
        _draw_map(ax, np.asarray(room.layout), None, f"test {name}")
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
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.88, wspace=0.08)
    return _save(fig, path)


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
        Per panel (walk), the output of ``model.transform``.
    positions : sequence of ndarray of int, shape (n_k, 2)
        Per panel, the robot's (row, column) at each step.
    shape : (H, W)
        Map shape (all panels share it).
    n_units : sequence of int, optional
        Units per level (e.g. ``[lv.n_units for lv in model.levels_]``);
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
) -> Path:
    """Heat maps of where the robot is while chosen units are active
    (paper Figs. 4-5).

    One row per level; per chosen unit (:func:`select_units`) one panel per
    walk. A unit's panels share one colour scale: they show the probability
    ``P(cell, walk | unit active)``, so a unit that means "in a y-room" lights
    up the y-room panel and leaves the s-room panel dark. Each panel's
    title gives the share of the unit's time spent in that walk (walks
    weighted equally).

    Parameters
    ----------
    units : sequence of ndarray of int, shape (n_levels, n_k)
        Per walk, ``model.transform(walk.observations)``.
    positions : sequence of ndarray, shape (n_k, 2)
        Per walk, the robot's (row, column).
    layouts : sequence of ndarray of bool, shape (H, W)
        Per walk, the map (True = occupied), drawn dark. All of one shape.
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
    """
    from matplotlib import colormaps

    shape = tuple(np.asarray(layouts[0]).shape)
    n_panels = len(units)
    names = list(names) if names is not None else [f"walk {k}" for k in range(n_panels)]
    occ = occupancy(units, positions, shape, n_units)  # type: ignore[arg-type]
    n_levels = len(occ)
    levels = list(range(n_levels)) if levels is None else [int(v) for v in levels]
    lengths = np.array([max(int(np.asarray(p).shape[0]), 1) for p in positions], dtype=np.float64)
    cmap = colormaps["magma"].with_extremes(bad=(0.55, 0.75, 0.95))
    ncols = units_per_level * n_panels
    fig = _figure(2.05 * ncols + 0.9, 2.25 * len(levels) + (0.75 if title else 0.3))
    row_axes: list[tuple[int, Any]] = []
    ax = None
    for row, li in enumerate(levels):
        chosen = select_units(occ[li], units_per_level)
        for j, u in enumerate(chosen):
            # equal weight per walk: P(cell, walk | unit) with walks normalised
            prob = occ[li][u].astype(np.float64) / lengths[:, None, None]
            total = prob.sum()
            if total > 0:
                prob /= total
            vmax = float(prob.max()) if total > 0 else 1.0
            for k in range(n_panels):
                ax = fig.add_subplot(len(levels), ncols, row * ncols + j * n_panels + k + 1)
                img = np.ma.masked_array(prob[k], mask=np.asarray(layouts[k], dtype=bool))
                ax.imshow(img, cmap=cmap, vmin=0.0, vmax=vmax, interpolation="nearest")
                ax.set_xticks([])
                ax.set_yticks([])
                if n_panels > 1:
                    share = float(prob[k].sum())
                    ax.set_title(f"L{li} u{u} · {names[k]} {share:.0%}", fontsize=7.5)
                else:
                    share = float(occ[li][u].sum() / max(int(occ[li].sum()), 1))
                    ax.set_title(f"L{li} u{u} · active {share:.0%} of steps", fontsize=7.5)
                if contexts is not None:
                    for sp_ in ax.spines.values():
                        sp_.set_edgecolor(_colour(int(contexts[k])))
                        sp_.set_linewidth(1.5)
        if chosen and occ[li].sum() == 0:  # the level never fired in these walks
            for a in fig.axes[-len(chosen) * n_panels:]:
                a.text(0.5, 0.5, "no event of this\nlevel in the walk", color="w",
                       ha="center", va="center", fontsize=8, transform=a.transAxes)
        row_axes.append((li, ax if chosen else None))
    if title:
        fig.suptitle(title, fontsize=10, y=1.0 - 0.08 / fig.get_figheight(), va="top")
    top = 1.0 - (0.75 if title else 0.3) / fig.get_figheight()
    fig.subplots_adjust(left=0.045, right=0.995, bottom=0.01, top=top, wspace=0.06,
                        hspace=0.28)
    for li, ax in row_axes:
        if ax is not None:
            box = ax.get_position()
            fig.text(0.012, (box.y0 + box.y1) / 2, f"level {li}", rotation=90, va="center",
                     ha="center", fontsize=9)
    return _save(fig, path)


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
    units = [model.transform(w.observations) for w in walks]
    names = [getattr(r, "name", f"room {k}") for k, r in enumerate(rooms)]
    ctx = [int(np.max(r.contexts)) for r in rooms]
    return unit_heatmaps(
        units, [w.positions for w in walks], [np.asarray(r.layout) for r in rooms], path,
        names=names, contexts=ctx, levels=levels, units_per_level=units_per_level, title=title,
        n_units=[int(lv.n_units) for lv in model.levels_],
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
    units = model.transform(trajectory.observations)
    n_units = [int(lv.n_units) for lv in model.levels_]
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


# ------------------------------------------------------------ metrics
def _level_series(runs: Sequence[Mapping[str, Any]], key: str, sub: str | None = None
                  ) -> np.ndarray:
    """(n_runs, n_levels) array of a per-level metric (nan where missing)."""
    n_levels = max(len(r.get("levels", [])) for r in runs)
    out = np.full((len(runs), n_levels), np.nan)
    for i, r in enumerate(runs):
        for li, lv in enumerate(r.get("levels", [])):
            v = lv.get(key)
            if sub is not None and isinstance(v, Mapping):
                v = v.get(sub)
            if isinstance(v, int | float):
                out[i, li] = float(v)
    return out


def level_metrics_figure(
    result: Mapping[str, Any], path: str | os.PathLike[str], title: str | None = None
) -> Path:
    """Per-level context accuracy and bits per step of the rooms experiment,
    one line per configuration (the defaults and the paper's settings).

    Left: per level, the purity on informed in-room steps (each unit mapped
    to its majority room type; comparable between levels of many units),
    and at the top level the one-to-one context accuracy on informed
    in-room steps (star) and on all in-room steps (circle); medians over
    the training seeds, the min-max range shaded or as error bars; chance
    (0.5) dotted. Right: bits per step of
    next-observation prediction on the held-out walks, the context-conditioned
    model at each level (solid) against the flat first-order model (dotted,
    one line: it is the same for every configuration).

    Parameters
    ----------
    result : dict
        The output of :func:`context_discovery.experiments.rooms`
        (``result["configs"][name]["runs"][i]["levels"][l]``).
    path : str or path-like
    """
    configs = result.get("configs", {})
    fig = _figure(11.0, 4.2)
    ax_a = fig.add_subplot(1, 2, 1)
    ax_b = fig.add_subplot(1, 2, 2)
    colours = {"default": "#1f77b4", "paper": "#d62728"}
    for ci, (name, cfg) in enumerate(configs.items()):
        runs = cfg.get("runs", [])
        if not runs:
            continue
        colour = colours.get(name, CONTEXT_COLOURS[(ci + 2) % len(CONTEXT_COLOURS)])
        # purity (each unit -> its majority room type) is comparable across
        # levels of many units; one-to-one accuracy only where units = types
        for key, style, lab in (("purity_informed", "-", "purity, informed steps"),
                                ("accuracy_informed", "none", "top level: accuracy, informed"),
                                ("accuracy_inroom", "none", "top level: accuracy, all in-room")):
            vals = _level_series(runs, key)
            if np.isnan(vals).all():
                continue
            x = np.arange(vals.shape[1])
            with warnings.catch_warnings():  # all-nan columns: levels without a score
                warnings.simplefilter("ignore", RuntimeWarning)
                med = np.nanmedian(vals, axis=0)
                lo, hi = np.nanmin(vals, axis=0), np.nanmax(vals, axis=0)
            if style == "none":  # the top level only, as a marker with its range
                top = vals.shape[1] - 1
                marker = "*" if key == "accuracy_informed" else "o"
                ax_a.errorbar([top + (0.12 if marker == "o" else 0.0)], [med[top]],
                              yerr=[[med[top] - lo[top]], [hi[top] - med[top]]],
                              fmt=marker, color=colour, markersize=11 if marker == "*" else 6,
                              mfc=colour if marker == "*" else "white", capsize=3,
                              label=f"{name}: {lab} {med[top]:.3f}")
                continue
            ax_a.plot(x, med, style, color=colour, marker="o", markersize=3,
                      label=f"{name}: {lab}")
            if vals.shape[0] > 1:
                ax_a.fill_between(x, lo, hi, color=colour, alpha=0.12, linewidth=0)
        cond = _level_series(runs, "bits", "conditioned")
        flat = _level_series(runs, "bits", "flat")
        if not np.isnan(cond).all():
            x = np.arange(cond.shape[1])
            ax_b.plot(x, np.nanmedian(cond, axis=0), "-", color=colour, marker="o",
                      markersize=3, label=f"{name}: P(x'|x, unit)")
            if cond.shape[0] > 1:
                ax_b.fill_between(x, np.nanmin(cond, axis=0), np.nanmax(cond, axis=0),
                                  color=colour, alpha=0.12, linewidth=0)
            # the flat model does not depend on the configuration (same walks):
            # drawn once, in black, unless the configurations used other walks
            flat_med = np.nanmedian(flat, axis=0)
            drawn = [ln for ln in ax_b.lines if ln.get_label().startswith("flat")]
            if not drawn or not np.allclose(drawn[0].get_ydata()[0], flat_med[0]):
                ax_b.axhline(float(flat_med[0]), color="k" if not drawn else colour,
                             linestyle=":", label=f"flat P(x'|x){'' if not drawn else ' ' + name}")
    ax_a.axhline(0.5, color="k", linestyle=":", linewidth=0.8, label="chance")
    ax_a.set_ylim(0.25, 1.02)
    ax_a.set_xlabel("level")
    ax_a.set_ylabel("room type from the active unit (held out)")
    ax_a.set_title("context: purity per level, one-to-one accuracy at the top", fontsize=9)
    ax_a.legend(fontsize=7, loc="lower right")
    ax_a.grid(alpha=0.3)
    ax_b.set_xlabel("level")
    ax_b.set_ylabel("bits per step (held out)")
    ax_b.set_title("next-observation prediction", fontsize=9)
    if ax_b.lines:
        ax_b.legend(fontsize=7)
    ax_b.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.12, top=0.86 if title else 0.92,
                        wspace=0.25)
    return _save(fig, path)
