"""How well discovered units match the true contexts, and what they buy for
prediction.

Conventions shared by every function here:

* ``units`` is the active unit at each step (``-1`` = no unit yet, e.g.
  before a level's first event); ``context`` the true context (``-1`` =
  none: corridors, doors, hallways). Steps where either is ``-1``, or where
  ``mask`` is False, are left out of every score.
* Scores are time-weighted: every scored step counts once.
* A score over zero scored steps raises :class:`ValueError` (there is
  nothing to measure; a silent ``nan`` would poison medians).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..errors import InvalidParameterError
from ..validation import as_int_array, check_bool_mask
from .prediction import NextObservationModel

__all__ = [
    "contingency",
    "context_accuracy",
    "coverage",
    "context_purity",
    "adjusted_rand",
    "normalized_mutual_info",
    "bits_per_step",
    "bits_per_level",
    "bits_of",
    "score_or_none",
]


def _scored(
    units: np.ndarray, context: np.ndarray, mask: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    u = as_int_array(units, "units")
    c = as_int_array(context, "context")
    if u.shape != c.shape:
        raise InvalidParameterError(
            f"units and context must be 1-D of equal length, got {u.shape}, {c.shape}")
    ok = (u >= 0) & (c >= 0)
    if mask is not None:
        m = np.asarray(mask)
        if m.dtype != bool or m.shape != u.shape:
            raise InvalidParameterError(f"mask must be a bool array of shape {u.shape}")
        ok &= m
    if not ok.any():
        raise InvalidParameterError(
            "no step to score: every step is masked out or has unit/context -1")
    return u[ok].astype(np.int64), c[ok].astype(np.int64)


def contingency(
    units: np.ndarray, context: np.ndarray, mask: np.ndarray | None = None
) -> np.ndarray:
    """Steps per (unit, context) pair over the scored steps: int64 array of
    shape ``(max unit + 1, max context + 1)``."""
    u, c = _scored(units, context, mask)
    nu, nc = int(u.max()) + 1, int(c.max()) + 1
    return np.bincount(u * nc + c, minlength=nu * nc).reshape(nu, nc)


def context_accuracy(
    units: np.ndarray, context: np.ndarray, mask: np.ndarray | None = None
) -> float:
    """Time-weighted accuracy under the best one-to-one unit -> context map.

    Steps whose unit is -1 (no unit yet) are left out, as are steps whose
    context is -1: report :func:`coverage` beside every accuracy, so that a
    level that covers few steps is not mistaken for an accurate one.

    Units and contexts are matched by the Hungarian algorithm to maximise the
    number of steps whose unit maps to the true context; steps in an
    unmatched unit (more units than contexts) count as wrong. With two top
    units and two room types this is the plain accuracy of the better of the
    two labellings.

    Parameters
    ----------
    units, context : array_like of int, shape (n,)
    mask : ndarray of bool, shape (n,), optional
        Only steps where it is True are scored (e.g. the informed steps,
        :func:`context_discovery.worlds.informed_mask`).

    Returns
    -------
    float in [0, 1]
    """
    table = contingency(units, context, mask)
    rows, cols = linear_sum_assignment(table, maximize=True)
    return float(table[rows, cols].sum() / table.sum())


def coverage(units: np.ndarray, mask: np.ndarray | None = None) -> float:
    """The share of scored steps that have a unit (unit not -1).

    Parameters
    ----------
    units : array_like of int, shape (n,)
    mask : ndarray of bool, shape (n,), optional
        The scored steps (all when None).

    Returns
    -------
    float in [0, 1]

    Raises
    ------
    ValueError
        When no step is scored.
    """
    u = as_int_array(units, "units")
    scored = np.ones(u.shape, dtype=bool) if mask is None else check_bool_mask("mask", mask,
                                                                               u.shape)
    n = int(np.count_nonzero(scored))
    if n == 0:
        raise InvalidParameterError("no step to score: mask is False everywhere")
    return float(np.count_nonzero(u[scored] >= 0) / n)


def context_purity(
    units: np.ndarray, context: np.ndarray, mask: np.ndarray | None = None
) -> float:
    """Many-to-one accuracy: each unit maps to its majority context. Useful
    for levels with more units than contexts (it rises with the number of
    units, so compare it only between equal unit counts)."""
    table = contingency(units, context, mask)
    return float(table.max(axis=1).sum() / table.sum())


def adjusted_rand(labels: np.ndarray, truth: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Adjusted Rand index over the scored steps (or nodes), -1 left out."""
    from sklearn.metrics import adjusted_rand_score

    u, c = _scored(labels, truth, mask)
    return float(adjusted_rand_score(c, u))


def normalized_mutual_info(
    labels: np.ndarray, truth: np.ndarray, mask: np.ndarray | None = None
) -> float:
    """Normalised mutual information (arithmetic mean normalisation) over the
    scored steps, -1 left out."""
    from sklearn.metrics import normalized_mutual_info_score

    u, c = _scored(labels, truth, mask)
    return float(normalized_mutual_info_score(c, u))


def score_or_none(score: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """``score(*args, **kwargs)``, or None when there is nothing to score
    (the scores raise ValueError then, e.g. for a level with no event yet in
    a short test walk)."""
    try:
        return score(*args, **kwargs)
    except ValueError:
        return None


def bits_per_step(
    train_obs: np.ndarray,
    train_units: np.ndarray,
    test_obs: np.ndarray,
    test_units: np.ndarray,
    *,
    alpha: float = 1.0,
    beta: float = 1.0,
    mask: np.ndarray | None = None,
) -> dict[str, float]:
    """Next-observation prediction on a held-out walk: the flat first-order
    model against one conditioned on the active unit.

    The step ``t -> t+1`` is predicted from ``x_t`` (flat) or from ``x_t`` and
    the unit active at ``t`` (conditioned; the unit at ``t`` depends only on
    ``x_0..x_t``). Both models are estimated on the training walk.

    The model is :class:`~context_discovery.learning.prediction.NextObservationModel`
    (also behind :meth:`HierarchicalTransitionModel.score`); its smoothing (a
    hierarchy of Dirichlet priors, so no test event has probability zero):

    * base: ``P0(x') = (n(x') + 1) / (N + V + 1)``, add-one over the training
      vocabulary of ``V`` observations plus one slot for any unseen one;
    * flat: ``P(x'|x) = (n(x, x') + alpha P0(x')) / (n(x) + alpha)``;
    * conditioned: ``P(x'|x, u) = (n(x, u, x') + beta P(x'|x)) / (n(x, u) + beta)``,
      which falls back to the flat model for a unit never seen with ``x``;
      steps whose unit is -1 use the flat model.

    Parameters
    ----------
    train_obs, test_obs : array_like of int, shape (n,), (n_test,)
    train_units, test_units : array_like of int, same shapes
        Active unit at each step (-1 allowed).
    alpha, beta : float, default 1.0
        Prior strengths (pseudo-counts) of the two smoothing stages.
    mask : ndarray of bool, shape (n_test - 1,), optional
        Score only the test transitions ``t -> t+1`` where it is True.

    Returns
    -------
    dict
        ``flat`` and ``conditioned`` (mean bits per predicted step),
        ``gain`` (flat - conditioned) and ``n_steps`` (steps scored).

    See also
    --------
    bits_per_level : the same for every level of a ``transform`` output at
        once, estimating the flat model only once.
    """
    train_units = np.asarray(train_units)
    test_units = np.asarray(test_units)
    if train_units.ndim != 1 or test_units.ndim != 1:
        raise InvalidParameterError("observations and units must be 1-D arrays of matching "
                                    "shapes")
    return bits_per_level(
        train_obs, train_units[None], test_obs, test_units[None],
        alpha=alpha, beta=beta, mask=mask,
    )[0]


def bits_per_level(
    train_obs: np.ndarray,
    train_units: np.ndarray,
    test_obs: np.ndarray,
    test_units: np.ndarray,
    *,
    alpha: float = 1.0,
    beta: float = 1.0,
    mask: np.ndarray | None = None,
) -> list[dict[str, float]]:
    """:func:`bits_per_step` for each level: ``train_units`` and
    ``test_units`` are ``(n_levels, n)`` and ``(n_levels, n_test)`` arrays, as
    :meth:`HierarchicalTransitionModel.transform` (or, with the contexts as a
    last row, :func:`~context_discovery.learning.evaluation.unit_rows`) returns
    them. The flat model
    does not depend on the units, so it is estimated once for all levels."""
    xtr = np.asarray(train_obs, dtype=np.int64)
    xte = np.asarray(test_obs, dtype=np.int64)
    utr_all = np.asarray(train_units, dtype=np.int64)
    ute_all = np.asarray(test_units, dtype=np.int64)
    if (xtr.ndim != 1 or xte.ndim != 1 or utr_all.ndim != 2 or ute_all.ndim != 2
            or utr_all.shape[1:] != xtr.shape or ute_all.shape[1:] != xte.shape
            or utr_all.shape[0] != ute_all.shape[0]):
        raise InvalidParameterError("observations and units must be 1-D arrays of matching "
                                    "shapes")
    if xtr.shape[0] < 2 or xte.shape[0] < 2:
        raise InvalidParameterError("need at least two training and two test steps")
    if alpha <= 0 or beta <= 0:
        raise InvalidParameterError("alpha and beta must be positive")
    if mask is not None:
        mask = np.asarray(mask)
        if mask.dtype != bool or mask.shape != (xte.shape[0] - 1,):
            raise InvalidParameterError(
                f"mask must be a bool array of shape ({xte.shape[0] - 1},)")
        if not mask.any():
            raise InvalidParameterError("mask selects no test step")

    model = NextObservationModel(alpha, beta).fit(xtr, utr_all)
    return bits_of(model, xte, ute_all, mask)


def bits_of(
    model: NextObservationModel,
    test_obs: np.ndarray,
    test_units: np.ndarray,
    mask: np.ndarray | None = None,
) -> list[dict[str, float]]:
    """:func:`bits_per_level` of a fitted
    :class:`~context_discovery.learning.prediction.NextObservationModel`
    (such as a fitted estimator's ``next_observation_model_``, the counts of
    its own training walk) on test observations and their units, one row per
    level the model was fitted on: for an estimator's counts, the rows of
    :func:`~context_discovery.learning.evaluation.unit_rows` (every level's
    units and, with a context layer, the contexts); ``mask`` as for
    :func:`bits_per_step`."""
    probas = model.proba_of_levels(test_obs, test_units)
    scored = probas if mask is None else probas[:, mask]
    flat = float(-np.mean(np.log2(scored[0])))
    n_steps = int(scored.shape[1])
    results = []
    for p_cond in scored[1:]:
        cond = float(-np.mean(np.log2(p_cond)))
        results.append({"flat": flat, "conditioned": cond, "gain": flat - cond,
                        "n_steps": n_steps})
    return results
