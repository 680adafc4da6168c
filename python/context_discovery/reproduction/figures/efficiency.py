"""Accuracy against training length: the sample efficiency of a method on
one world (``context-discovery reproduce suite``)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .canvas import new_figure, save_png

__all__ = ["sample_efficiency_figure"]


def sample_efficiency_figure(n_steps: Sequence[int], accuracy: Sequence[float | None],
                             path: str | os.PathLike[str], title: str = "",
                             target: float | None = None) -> Path:
    """Every run's accuracy (dots) and the median per training length (line),
    on a log axis of training steps.

    Parameters
    ----------
    n_steps, accuracy : sequences of equal length
        One entry per run; an accuracy of None (nothing scored) is drawn at 0.
    path : path-like
        The PNG written.
    title : str
    target : float, optional
        A horizontal reference line (e.g. the 0.95 target).
    """
    steps = np.asarray(n_steps, dtype=np.float64)
    acc = np.asarray([0.0 if a is None else a for a in accuracy], dtype=np.float64)
    lengths = np.unique(steps)
    medians = [float(np.median(acc[steps == n])) for n in lengths]
    fig = new_figure(5.5, 3.6)
    ax = fig.add_subplot(1, 1, 1)
    ax.scatter(steps, acc, s=14, color="#4c72b0", alpha=0.6, label="one training seed")
    ax.plot(lengths, medians, color="#dd8452", marker="o", label="median")
    if target is not None:
        ax.axhline(target, color="0.5", linestyle="--", linewidth=1, label=f"{target:g}")
    ax.set_xscale("log")
    ax.set_xlabel("training steps")
    ax.set_ylabel("top-level accuracy, informed steps")
    ax.set_ylim(0.45, 1.01)
    ax.legend(loc="lower right", fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return save_png(fig, path)
