"""Per-level scores of a fitted hierarchy on a walk: the one scoring function
behind ``context-discovery evaluate``, ``context-discovery reproduce`` and
:func:`context_discovery.experiments.ablation`.

The caller passes arrays only (observations, true contexts, an optional
informed-step mask): this module knows nothing about worlds. In the rooms
world the mask is ``worlds.informed_mask(walk,
world.type_specific_observations())``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from . import metrics
from .counting import as_episodes
from .hierarchy import HierarchicalTransitionModel

__all__ = ["LevelScores", "LevelSize", "Evaluation", "level_sizes", "score_level",
           "evaluate_levels", "unit_rows", "n_rows"]


def unit_rows(model: HierarchicalTransitionModel, observations: object) -> np.ndarray:
    """The rows the reports score and draw: every level's units
    (``model.transform``) and, when the model has a context layer, the
    contexts (``model.predict``) as the last row, in one pass over the
    levels; shape (:func:`n_rows`, n), in ``transform``'s dtype."""
    model._check_fitted()
    # checked once; the estimator's one-pass rows (levels and contexts), as
    # transform and predict make them
    return model._rows(as_episodes(observations), list(range(n_rows(model))))


def n_rows(model: HierarchicalTransitionModel) -> int:
    """The rows of :func:`unit_rows` (and of :func:`level_sizes`): the
    levels, plus one for the context layer; the last is what
    ``model.predict`` gives."""
    return len(model.levels_) + (model.context_layer_ is not None)


@dataclass(frozen=True)
class LevelSize:
    """What a fitted level is made of: units, pairs (transitions between
    consecutive symbols, the level's nodes) and events in the training data."""

    n_units: int
    n_nodes: int
    n_events: int


def level_sizes(model: HierarchicalTransitionModel) -> list[LevelSize]:
    """The :class:`LevelSize` of every fitted level of ``model``, and of its
    context layer when it has one (its units: the contexts; its nodes: the
    units of the level it reads; its events: that level's)."""
    sizes = [LevelSize(int(level.n_units), int(level.pairs.shape[0]), int(events))
             for level, events in zip(model.levels_, model.n_events_, strict=True)]
    layer = model.context_layer_
    if layer is not None:
        sizes.append(LevelSize(layer.n_contexts, layer.n_units, sizes[layer.level].n_events))
    return sizes


@dataclass(frozen=True)
class LevelScores:
    """The scores of one level on one walk. Every score is None when the
    level has no scored step (e.g. no event yet in a short walk); the
    informed scores are None without an informed mask, ``ari``/``nmi``
    when not asked for, ``bits`` without training data.

    Attributes
    ----------
    level : int
    size : LevelSize
    n_unit_changes : int
        Steps at which the active unit changes (the first unit counts).
    coverage, coverage_informed : float
        Share of all steps / of informed steps that have a unit at all.
    accuracy, purity, ari, nmi : float or None
        One-to-one accuracy, many-to-one purity, adjusted Rand index and
        normalised mutual information over the steps with a context.
    accuracy_informed, purity_informed : float or None
        The same on informed steps.
    accuracy_informed_strict : float or None
        ``accuracy_informed * coverage_informed``: uncovered steps count as wrong.
    bits : dict or None
        :func:`metrics.bits_per_step` of the level: ``flat``, ``conditioned``,
        ``gain``, ``n_steps``.
    """

    level: int
    size: LevelSize
    n_unit_changes: int
    coverage: float
    accuracy: float | None
    purity: float | None
    ari: float | None = None
    nmi: float | None = None
    accuracy_informed: float | None = None
    purity_informed: float | None = None
    coverage_informed: float | None = None
    accuracy_informed_strict: float | None = None
    bits: dict[str, float] | None = None

    def to_json(self) -> dict[str, Any]:
        """Every field under its report name (``size`` flattened)."""
        return {
            "level": self.level, "n_units": self.size.n_units, "n_nodes": self.size.n_nodes,
            "n_events": self.size.n_events, "n_unit_changes": self.n_unit_changes,
            "coverage": self.coverage, "accuracy": self.accuracy, "purity": self.purity,
            "ari": self.ari, "nmi": self.nmi, "accuracy_informed": self.accuracy_informed,
            "purity_informed": self.purity_informed,
            "coverage_informed": self.coverage_informed,
            "accuracy_informed_strict": self.accuracy_informed_strict, "bits": self.bits,
        }


def score_level(
    level: int,
    size: LevelSize,
    units: np.ndarray,
    context: np.ndarray,
    informed: np.ndarray | None = None,
    bits: dict[str, float] | None = None,
    ari_nmi: bool = True,
) -> LevelScores:
    """Score one level's units against the true contexts.

    Parameters
    ----------
    level : int
    size : LevelSize
    units : ndarray of int64, shape (n,)
        The active unit per step (-1: none yet), a row of :func:`unit_rows`.
    context : ndarray of int, shape (n,)
        The true context per step (-1: none).
    informed : ndarray of bool, shape (n,), optional
        The informed steps (e.g. :func:`context_discovery.worlds.informed_mask`).
    bits : dict, optional
        The level's bits per step, passed through.
    ari_nmi : bool, default True
        Also compute ARI and NMI (about 1 s per million steps).
    """
    score = metrics.score_or_none
    in_context = context >= 0
    changes = int(np.count_nonzero(np.diff(units) != 0)) + int(units.size > 0 and units[0] >= 0)
    scores = LevelScores(
        level=level, size=size, n_unit_changes=changes,
        coverage=float(np.mean(units >= 0)) if units.size else 0.0,
        accuracy=score(metrics.context_accuracy, units, context, in_context),
        purity=score(metrics.context_purity, units, context, in_context),
        ari=score(metrics.adjusted_rand, units, context, in_context) if ari_nmi else None,
        nmi=score(metrics.normalized_mutual_info, units, context, in_context) if ari_nmi else None,
        bits=bits,
    )
    if informed is None:
        return scores
    accuracy = score(metrics.context_accuracy, units, context, informed)
    coverage = float((units[informed] >= 0).mean()) if informed.any() else 0.0
    return replace(
        scores, accuracy_informed=accuracy,
        purity_informed=score(metrics.context_purity, units, context, informed),
        coverage_informed=coverage, accuracy_informed_strict=(accuracy or 0.0) * coverage,
    )


@dataclass(frozen=True)
class Evaluation:
    """:func:`evaluate_levels`' result: the scores of every level (and of the
    contexts, last), the units (the rows of :func:`unit_rows`) and the wall
    time of the two stages."""

    levels: list[LevelScores]
    units: np.ndarray = field(repr=False)
    seconds_transform: float
    seconds_score: float


def evaluate_levels(
    model: HierarchicalTransitionModel,
    observations: np.ndarray,
    context: np.ndarray,
    informed: np.ndarray | None = None,
    train_observations: np.ndarray | None = None,
    ari_nmi: bool = True,
    bits: bool = False,
) -> Evaluation:
    """Transform ``observations`` with a fitted ``model`` and score every
    level (:func:`score_level`); with ``train_observations`` (the training
    walk) also bits per step of next-observation prediction, flat against
    conditioned on the level's unit (:func:`metrics.bits_per_level`); with
    ``bits`` instead, the same from the counts the model kept of its own
    training walk (:func:`metrics.bits_of`; no second pass over that walk).

    Parameters
    ----------
    model : HierarchicalTransitionModel
        Fitted.
    observations : ndarray of int, shape (n,)
    context : ndarray of int, shape (n,)
        True context per step (-1: none).
    informed : ndarray of bool, shape (n,), optional
    train_observations : ndarray of int, shape (m,), optional
    ari_nmi : bool, default True
    bits : bool, default False
        Bits per step from the model's own training counts (ignored when
        ``train_observations`` is given).
    """
    t0 = time.perf_counter()
    units = unit_rows(model, observations)
    t_transform = time.perf_counter() - t0
    context = np.asarray(context, dtype=np.int64)
    level_bits: list[dict[str, float]] | None = None
    if train_observations is not None:
        level_bits = metrics.score_or_none(
            metrics.bits_per_level, train_observations, unit_rows(model, train_observations),
            observations, units,
        )
    elif bits:
        level_bits = metrics.score_or_none(metrics.bits_of, model.next_observation_model_,
                                           observations, units)
    t1 = time.perf_counter()
    levels = [
        score_level(li, size, units[li], context, informed,
                    None if level_bits is None else level_bits[li], ari_nmi)
        for li, size in enumerate(level_sizes(model))
    ]
    return Evaluation(levels, units, t_transform, time.perf_counter() - t1)
