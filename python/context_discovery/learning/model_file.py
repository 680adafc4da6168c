"""The fitted state of a :class:`~context_discovery.learning.hierarchy.HierarchicalTransitionModel`
as named arrays, and back, every array checked.

The estimator's ``save`` / ``load`` put these arrays in a pickle-free archive
(:mod:`context_discovery.learning.persistence`) beside its parameters:

* ``n_levels``, ``n_events`` (per level), ``n_observations``,
  ``restart_scores`` (per restart), ``best_restart``;
* ``level<i>/...``: each level's arrays (:meth:`Level.to_arrays
  <context_discovery.learning.levels.Level.to_arrays>`);
* ``prediction/...``: the next-observation counts
  (:meth:`NextObservationModel.to_arrays
  <context_discovery.learning.prediction.NextObservationModel.to_arrays>`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import FileFormatError
from ..files import npz_array, npz_int
from .levels import Level
from .prediction import NextObservationModel

__all__ = ["fitted_arrays", "restore_fitted"]


def _prefixed(arrays: Mapping[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    return {k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)}


def fitted_arrays(model: Any) -> dict[str, np.ndarray]:
    """The fitted state of ``model`` (a fitted estimator) as a flat dict of
    plain numpy arrays."""
    out: dict[str, np.ndarray] = {
        "n_levels": np.array(model.n_levels_, dtype=np.int64),
        "n_events": np.asarray(model.n_events_, dtype=np.int64),
        "n_observations": np.array(model.n_observations_, dtype=np.int64),
        "restart_scores": np.asarray(model.restart_scores_, dtype=np.float64),
        "best_restart": np.array(model.best_restart_, dtype=np.int64),
    }
    for i, lv in enumerate(model.levels_):
        out.update({f"level{i}/{name}": arr for name, arr in lv.to_arrays().items()})
    out.update({f"prediction/{name}": arr
                for name, arr in model.next_observation_model_.to_arrays().items()})
    return out


def restore_fitted(
    arrays: Mapping[str, np.ndarray], where: str, n_levels: int, n_restarts: int
) -> tuple[list[Level], int, np.ndarray, NextObservationModel]:
    """Inverse of :func:`fitted_arrays`, for a model of ``n_levels`` levels
    fitted with ``n_restarts`` restarts: ``(levels, n_observations,
    restart_scores, prediction)``.

    Raises
    ------
    FileFormatError
        For a missing, malformed or inconsistent array (``where`` names the
        file in the message).
    """
    npz_int(arrays, "n_levels", where, n_levels, n_levels)
    levels = [Level.from_arrays(_prefixed(arrays, f"level{i}/"), f"{where}: level {i}")
              for i in range(n_levels)]
    n_events = npz_array(arrays, "n_events", where, "iu", (n_levels,))
    if not np.array_equal(n_events, [lv.n_events for lv in levels]):
        raise FileFormatError(f"{where}: n_events does not match the levels' event counts")
    scores = npz_array(arrays, "restart_scores", where, "f", (n_restarts,)).astype(np.float64)
    best = npz_int(arrays, "best_restart", where, 0, n_restarts - 1)
    if int(np.argmin(scores)) != best:
        raise FileFormatError(f"{where}: best_restart {best} is not the restart with the "
                              f"lowest score ({int(np.argmin(scores))})")
    n_observations = npz_int(arrays, "n_observations", where, 1)
    prediction = NextObservationModel.from_arrays(_prefixed(arrays, "prediction/"),
                                                  f"{where}: prediction")
    if prediction.n_levels_ != n_levels or len(prediction.vocabulary_) != n_observations:
        raise FileFormatError(f"{where}: the prediction counts do not match the levels "
                              f"or the number of observations")
    return levels, n_observations, scores, prediction
