"""The fitted state of a :class:`~context_discovery.learning.hierarchy.HierarchicalTransitionModel`
as named arrays, and back, every array checked.

The estimator's ``save`` / ``load`` put these arrays in a pickle-free archive
(:mod:`context_discovery.learning.persistence`) beside its parameters:

* ``n_levels``, ``n_events`` (per level), ``n_observations``,
  ``restart_scores`` (per restart), ``best_restart``;
* ``level<i>/...``: each level's arrays (:meth:`Level.to_arrays
  <context_discovery.learning.levels.Level.to_arrays>`);
* ``contexts/...``: the context layer's arrays, when the model has one
  (:meth:`ContextLayer.to_arrays
  <context_discovery.learning.contexts.layer.ContextLayer.to_arrays>`), and
  ``contexts/selection``: why it has that many contexts (JSON text);
* ``prediction/...``: the next-observation counts
  (:meth:`NextObservationModel.to_arrays
  <context_discovery.learning.prediction.NextObservationModel.to_arrays>`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import FileFormatError
from ..files import npz_array, npz_int
from .contexts import ContextCandidate, ContextLayer, ContextSelection
from .levels import Level
from .prediction import NextObservationModel

__all__ = ["fitted_arrays", "has_contexts", "restore_contexts", "restore_fitted"]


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
    if model.context_layer_ is not None:
        layer = model.context_layer_.to_arrays()
        out.update({f"contexts/{name}": arr for name, arr in layer.items()})
        out["contexts/selection"] = np.array(json.dumps(_selection_json(model.context_selection_)))
    out.update({f"prediction/{name}": arr
                for name, arr in model.next_observation_model_.to_arrays().items()})
    return out


def _selection_json(selection: ContextSelection) -> dict[str, Any]:
    return {"n_contexts": selection.n_contexts, "rule": selection.rule,
            "reason": selection.reason,
            "candidates": [{"n_contexts": c.n_contexts, "dwell": list(c.dwell),
                            "share": list(c.share), "log_likelihood": c.log_likelihood,
                            "accepted": c.accepted, "steps_per_event": c.steps_per_event,
                            "held_out_log_likelihood": c.held_out_log_likelihood}
                           for c in selection.candidates]}


def has_contexts(arrays: Mapping[str, np.ndarray]) -> bool:
    """Whether the file holds a context layer (``contexts/`` arrays)."""
    return any(name.startswith("contexts/") for name in arrays)


def restore_contexts(arrays: Mapping[str, np.ndarray], where: str, levels: Sequence[Level],
                     context_levels: Collection[int], n_contexts: Collection[int]
                     ) -> tuple[ContextLayer, ContextSelection] | None:
    """The context layer and its selection record, or None when the file has
    none; the layer is checked against the restored ``levels``, the levels
    its parameters let it read (``context_levels``) and the numbers of
    contexts they allow (``n_contexts``): :meth:`ContextLayer.from_arrays
    <context_discovery.learning.contexts.layer.ContextLayer.from_arrays>`.

    Raises
    ------
    FileFormatError
        Naming the file and the array (``contexts/emission``, ...).
    """
    found = _prefixed(arrays, "contexts/")
    if not found:
        return None
    layer = ContextLayer.from_arrays(arrays, where, [lv.n_units for lv in levels],
                                     context_levels, n_contexts, prefix="contexts/")
    try:
        raw = json.loads(str(found["selection"][()]))
        selection = ContextSelection(
            int(raw["n_contexts"]), str(raw["rule"]),
            tuple(ContextCandidate(int(c["n_contexts"]), tuple(map(float, c["dwell"])),
                                   tuple(map(float, c["share"])), float(c["log_likelihood"]),
                                   bool(c["accepted"]),
                                   # not in files written before it was recorded
                                   float(c.get("steps_per_event", math.nan)),
                                   float(c.get("held_out_log_likelihood", math.nan)))
                  for c in raw["candidates"]),
            str(raw["reason"]))
    except (KeyError, TypeError, ValueError) as err:
        raise FileFormatError(f"{where}: contexts/selection is malformed ({err})") from None
    if selection.n_contexts != layer.n_contexts:
        raise FileFormatError(f"{where}: contexts/selection does not match the context layer")
    return layer, selection


def restore_fitted(
    arrays: Mapping[str, np.ndarray], where: str, n_levels: int, n_restarts: int,
    n_outputs: int | None = None,
) -> tuple[list[Level], int, np.ndarray, NextObservationModel]:
    """Inverse of :func:`fitted_arrays` (but the context layer:
    :func:`restore_contexts`), for a model of ``n_levels`` levels fitted with
    ``n_restarts`` restarts and ``n_outputs`` rows of ``transform`` (default
    ``n_levels``): ``(levels, n_observations, restart_scores, prediction)``.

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
    rows = n_levels if n_outputs is None else n_outputs
    if prediction.n_levels_ != rows or len(prediction.vocabulary_) != n_observations:
        raise FileFormatError(f"{where}: the prediction counts do not match the levels "
                              f"or the number of observations")
    return levels, n_observations, scores, prediction
