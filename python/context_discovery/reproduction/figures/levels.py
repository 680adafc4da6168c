"""Per-level context accuracy and bits per step, the paper's settings beside
the defaults."""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .canvas import CONTEXT_COLOURS, new_figure, save_png

__all__ = ["level_metrics_figure"]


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


def _levels_caption(configs: Mapping[str, Any]) -> str:
    """Says what the lines and bands of :func:`level_metrics_figure` are."""
    seeds = ", ".join(f"{len(cfg.get('runs', []))} for {name}" for name, cfg in configs.items())
    return (f"Lines and markers: median over the training seeds ({seeds}); "
            "bands and error bars: min-max over the seeds.\n"
            "Purity: each unit mapped to its majority room type; accuracy: units matched one "
            "to one to room types; informed steps: in-room steps from the visit's first "
            "room-type-specific observation on.")


def _median_range(vals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-level median, min and max over seeds (levels without a score: nan)."""
    with warnings.catch_warnings():  # all-nan columns: levels without a score
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmedian(vals, axis=0), np.nanmin(vals, axis=0), np.nanmax(vals, axis=0)


def _draw_context(ax: Any, name: str, runs: Sequence[Mapping[str, Any]], colour: str) -> None:
    """Purity per level (a line, its range shaded) and the top level's
    one-to-one accuracies (markers with error bars) of one configuration."""
    # purity (each unit -> its majority room type) is comparable across
    # levels of many units; one-to-one accuracy only where units = types
    for key, style, lab in (("purity_informed", "-", "purity, informed steps"),
                            ("accuracy_informed", "none", "top level: accuracy, informed"),
                            ("accuracy_inroom", "none", "top level: accuracy, all in-room")):
        vals = _level_series(runs, key)
        if np.isnan(vals).all():
            continue
        x = np.arange(vals.shape[1])
        med, lo, hi = _median_range(vals)
        if style == "none":  # the top level only, as a marker with its range
            top = vals.shape[1] - 1
            marker = "*" if key == "accuracy_informed" else "o"
            ax.errorbar([top + (0.12 if marker == "o" else 0.0)], [med[top]],
                        yerr=[[med[top] - lo[top]], [hi[top] - med[top]]],
                        fmt=marker, color=colour, markersize=11 if marker == "*" else 6,
                        mfc=colour if marker == "*" else "white", capsize=3,
                        label=f"{name}: {lab} {med[top]:.3f}")
            continue
        ax.plot(x, med, style, color=colour, marker="o", markersize=3, label=f"{name}: {lab}")
        if vals.shape[0] > 1:
            ax.fill_between(x, lo, hi, color=colour, alpha=0.12, linewidth=0)


def _draw_bits(ax: Any, name: str, runs: Sequence[Mapping[str, Any]], colour: str) -> None:
    """Bits per step of the conditioned model per level (a line, its range
    shaded) and of the flat model (dotted) of one configuration."""
    cond = _level_series(runs, "bits", "conditioned")
    flat = _level_series(runs, "bits", "flat")
    if np.isnan(cond).all():
        return
    x = np.arange(cond.shape[1])
    med, lo, hi = _median_range(cond)
    ax.plot(x, med, "-", color=colour, marker="o", markersize=3,
            label=f"{name}: P(x'|x, unit)")
    if cond.shape[0] > 1:
        ax.fill_between(x, lo, hi, color=colour, alpha=0.12, linewidth=0)
    # the flat model does not depend on the configuration (same walks):
    # drawn once, in black, unless the configurations used other walks
    flat_med = _median_range(flat)[0]
    drawn = [ln for ln in ax.lines if ln.get_label().startswith("flat")]
    if not drawn or not np.allclose(drawn[0].get_ydata()[0], flat_med[0]):
        ax.axhline(float(flat_med[0]), color="k" if not drawn else colour,
                   linestyle=":", label=f"flat P(x'|x){'' if not drawn else ' ' + name}")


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
        The JSON form (``to_json()``) of the result of
        :func:`context_discovery.experiments.rooms`
        (``result["configs"][name]["runs"][i]["levels"][l]``).
    path : str or path-like
    """
    configs = result.get("configs", {})
    fig = new_figure(11.0, 4.6)
    ax_a = fig.add_subplot(1, 2, 1)
    ax_b = fig.add_subplot(1, 2, 2)
    colours = {"default": "#1f77b4", "paper": "#d62728"}
    for ci, (name, cfg) in enumerate(configs.items()):
        runs = cfg.get("runs", [])
        if not runs:
            continue
        colour = colours.get(name, CONTEXT_COLOURS[(ci + 2) % len(CONTEXT_COLOURS)])
        _draw_context(ax_a, name, runs, colour)
        _draw_bits(ax_b, name, runs, colour)
    ax_a.axhline(0.5, color="k", linestyle=":", linewidth=0.8, label="chance")
    ax_a.set_ylim(0.25, 1.02)
    ax_a.set_xlabel("level")
    ax_a.set_ylabel("fraction of held-out in-room steps\nwith the room type right")
    ax_a.set_title("context: purity per level, one-to-one accuracy at the top", fontsize=9)
    ax_a.legend(fontsize=7, loc="lower right")
    ax_b.set_xlabel("level")
    ax_b.set_ylabel("held-out prediction loss (bits per step)")
    ax_b.set_title("next-observation prediction (lower is better)", fontsize=9)
    if ax_b.lines:
        ax_b.legend(fontsize=7)
    for ax in (ax_a, ax_b):
        ax.grid(alpha=0.3)
        ax.xaxis.get_major_locator().set_params(integer=True)
    fig.text(0.01, 0.015, _levels_caption(configs), fontsize=7.5, ha="left", va="bottom")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.2, top=0.87 if title else 0.92,
                        wspace=0.25)
    return save_png(fig, path)
