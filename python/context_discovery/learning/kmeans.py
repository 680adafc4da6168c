"""Weighted k-means of an embedding's rows, run in the native core.

The hierarchy clusters the spectral embedding of every level of every
restart: hundreds of k-means fits of a few hundred points each, where
scikit-learn's per-call overhead (its k-means++ seeding is a Python loop of
checked calls) cost more than the arithmetic, about a fifth of a fit.
:func:`kmeans_labels` follows :class:`sklearn.cluster.KMeans` (algorithm
``"lloyd"``, ``tol=1e-4``, ``max_iter=300``): the data centred, the same
tolerance, ``n_init`` runs of greedy k-means++ (``2 + ln k`` local trials)
drawing exactly the random numbers scikit-learn draws from the same
generator, in the same order, and the run of least inertia kept (a later
run only when it is a different clustering). Each run is one call of
``_native.kmeans_run`` (``rust/kmeans.rs``) with the numbers handed over,
so a run is a pure function of its inputs and Ctrl-C is answered between
runs. Sums run in a fixed order (four interleaved partial sums) where
scikit-learn calls BLAS, so the two agree on the partition except where
rounding decides a near tie.
"""

from __future__ import annotations

import numpy as np
from sklearn.utils import check_random_state

from .. import _native

__all__ = ["MAX_ITER", "TOL", "kmeans_labels"]

#: Lloyd's iterations at most (scikit-learn's default).
MAX_ITER = 300
#: Convergence tolerance relative to the data's mean variance (scikit-learn's
#: default).
TOL = 1e-4


def _same_clustering(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether each label of ``a`` always meets the same label of ``b``
    (scikit-learn's ``_is_same_clustering``: a map from ``a``'s labels to
    ``b``'s)."""
    pairs = np.unique(np.stack([a, b]), axis=1)
    return bool(np.unique(pairs[0]).size == pairs.shape[1])


def kmeans_labels(x: np.ndarray, k: int, weights: np.ndarray | None,
                  random_state: object, n_init: int) -> np.ndarray:
    """The labels of the best of ``n_init`` k-means runs.

    Parameters
    ----------
    x : ndarray of float64, shape (n_points, n_dims)
        Finite, already checked by the caller.
    k : int
        Number of clusters, ``2 <= k <= n_points``.
    weights : ndarray of float64, shape (n_points,), or None
        Non-negative, not all zero (None: all 1).
    random_state : int, RandomState or None
        The generator of the seeding (advanced as scikit-learn's KMeans
        advances it).
    n_init : int
        Runs, at least 1.

    Returns
    -------
    ndarray of int64, shape (n_points,)
        Labels in ``0..k-1`` (not renumbered).
    """
    rng = check_random_state(random_state)
    n = x.shape[0]
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=np.float64)
    tol = float(np.mean(np.var(x, axis=0)) * TOL)
    centred = np.ascontiguousarray(x - x.mean(axis=0))
    # numpy's choice(n, p=w / w.sum()) for the first centre, as sklearn draws it
    cdf = (w / w.sum()).cumsum()
    cdf /= cdf[-1]
    trials = 2 + int(np.log(k))
    best: tuple[np.ndarray, float] | None = None
    for _ in range(n_init):
        first = int(cdf.searchsorted(rng.random_sample(), side="right"))
        uniforms = rng.random_sample((k - 1) * trials)
        labels, inertia = _native.kmeans_run(centred, w, k, first, uniforms, trials,
                                             MAX_ITER, tol)
        if best is None or (inertia < best[1] and not _same_clustering(labels, best[0])):
            best = (labels, inertia)
    assert best is not None
    return best[0]
