"""The model file: a fitted
:class:`~context_discovery.learning.hierarchy.HierarchicalTransitionModel`
on disk, without pickle (its ``save`` and ``load`` call :func:`save_model`
and :func:`load_model`).

A model file is one ``.npz`` archive (a zip of ``.npy`` arrays, written by
:func:`numpy.savez_compressed`) holding

* ``__metadata__``: a JSON object (a 0-d unicode array): the ``format``
  (:data:`MODEL_FORMAT`), its ``format_version``
  (:data:`MODEL_FORMAT_VERSION`), the ``package_version`` of
  context-discovery that wrote it, the estimator's ``class`` and ``params``
  (``get_params()``), and the names of the ``arrays``;
* ``arrays/<name>``: the fitted state, each stage writing and checking its
  own arrays:

  * ``n_levels``, ``n_events`` (per level), ``n_observations``,
    ``restart_scores`` (per restart), ``best_restart``;
  * ``level<i>/...``: each level's arrays (:meth:`Level.to_arrays
    <context_discovery.learning.levels.Level.to_arrays>`);
  * ``contexts/...``: the context layer's arrays, when the model has one
    (:meth:`ContextLayer.to_arrays
    <context_discovery.learning.contexts.layer.ContextLayer.to_arrays>`),
    and ``contexts/selection``: why it has that many contexts (JSON text);
  * ``prediction/...``: the next-observation counts
    (:meth:`NextObservationModel.to_arrays
    <context_discovery.learning.prediction.NextObservationModel.to_arrays>`).

Nothing in a file is executed on load, and nothing large is read before the
file's members and their declared sizes are checked
(:func:`context_discovery.files.read_npz`); every array used is checked
(:func:`~context_discovery.files.npz_array`,
:func:`~context_discovery.files.npz_int`). Saving is atomic
(:func:`context_discovery.files.atomic_write`). Every problem with a file
raises :class:`~context_discovery.errors.FileFormatError` with a one-line
reason naming the file; a missing file raises :class:`FileNotFoundError`.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from .._native import __version__
from ..errors import FileFormatError, InvalidParameterError, InvalidTypeError
from ..files import (
    atomic_write,
    npz_array,
    npz_int,
    npz_target,
    read_npz,
    resolve_path,
    to_jsonable,
)
from .contexts import ContextCandidate, ContextLayer, ContextSelection
from .levels import Level
from .parameters import check_parameters, context_choice, n_levels_allowed
from .prediction import NextObservationModel

__all__ = ["MODEL_FORMAT", "MODEL_FORMAT_VERSION", "save_model", "load_model", "read_metadata",
           "fitted_arrays", "has_contexts", "restore_contexts", "restore_fitted"]

#: The ``format`` of a model file.
MODEL_FORMAT = "context-discovery-model"

#: Version 4 adds the ``contexts/`` arrays (the context layer); version 3 added
#: the ``prediction/`` arrays (the next-observation counts of the estimator's
#: ``score``); version 2 had the level arrays ``pairs``, ``units``,
#: ``n_units`` (version 1 called them ``nodes``, ``labels``, ``n_clusters``).
#: Older files are refused: re-fit the model.
MODEL_FORMAT_VERSION = 4

#: The stable name a model file records for the estimator class.
CLASS_NAME = "HierarchicalTransitionModel"

#: What these files are called in messages.
_WHAT = "model file"

_META_KEY = "__metadata__"
_ARRAY_PREFIX = "arrays/"

#: What a file with these members probably is.
_HINTS = {"observations": "it looks like a trajectory: load it with Trajectory.load"}

Model = TypeVar("Model")


# ------------------------------------------------------------------ saving
def save_model(model: Any, path: str | os.PathLike[str]) -> Path:
    """Write the fitted ``model`` to ``path`` (``.npz`` appended to another
    suffix; the directory must exist), atomically: the format, the class,
    ``get_params()`` (tuples as lists; a ``RandomState`` as None: it only
    seeds ``fit``) and :func:`fitted_arrays`. Returns the path written."""
    arrays = fitted_arrays(model)
    params = model.get_params(deep=False)
    if isinstance(params["random_state"], np.random.RandomState):
        params["random_state"] = None
    meta = {"class": CLASS_NAME, "params": to_jsonable(params), "format": MODEL_FORMAT,
            "format_version": MODEL_FORMAT_VERSION, "package_version": str(__version__),
            "arrays": sorted(arrays)}
    payload = {_META_KEY: np.array(json.dumps(meta, sort_keys=True))}
    for name, arr in arrays.items():
        payload[_ARRAY_PREFIX + name] = np.asarray(arr)
    target = npz_target(path)
    atomic_write(target, lambda fh: np.savez_compressed(fh, **payload))  # type: ignore[arg-type]
    return target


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
            "candidates": [_candidate_json(c) for c in selection.candidates]}


def _candidate_json(c: ContextCandidate) -> dict[str, Any]:
    out = {"n_contexts": c.n_contexts, "dwell": list(c.dwell), "share": list(c.share),
           "log_likelihood": c.log_likelihood, "accepted": c.accepted,
           "steps_per_event": c.steps_per_event}
    # recorded since issue 23; a file of a candidate without it reads back nan
    if not math.isnan(c.held_out_log_likelihood):
        out["held_out_log_likelihood"] = c.held_out_log_likelihood
    return out


# ----------------------------------------------------------------- loading
def load_model(cls: type[Model], path: str | os.PathLike[str]) -> Model:
    """The model of class ``cls`` written by :func:`save_model` to ``path``
    (``.npz`` may be left off), every parameter and array checked, so that it
    transforms exactly as the saved one did.

    Raises
    ------
    FileNotFoundError
        When there is no file.
    FileFormatError
        When the file is not a model of format version
        :data:`MODEL_FORMAT_VERSION`, or is truncated, corrupt or
        inconsistent.
    """
    meta, arrays = _read_checked(path)
    where = os.fspath(path)
    if meta.get("class") != CLASS_NAME:
        raise FileFormatError(f"{where} holds a {meta.get('class')!r}, not a {CLASS_NAME}")
    params = meta.get("params")
    names = set(cls._get_param_names())  # type: ignore[attr-defined]
    if not isinstance(params, dict) or set(params) != names:
        raise FileFormatError(f"{where}: the model parameters are missing or unknown")
    kwargs: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v
                              for k, v in params.items()}
    model: Any = cls(**kwargs)
    try:
        check_parameters(model.get_params(deep=False))
    except (InvalidParameterError, InvalidTypeError) as err:
        raise FileFormatError(f"{where} holds an invalid parameter: {err}") from None
    depths = n_levels_allowed(kwargs)
    n_levels = npz_int(arrays, "n_levels", where, depths.start, depths.stop - 1)
    layered = has_contexts(arrays)
    if layered != (model.n_contexts is not None):
        raise FileFormatError(f"{where}: n_contexts={model.n_contexts!r} but the file "
                              f"{'has a' if layered else 'has no'} context layer")
    levels, _, scores, prediction = restore_fitted(
        arrays, where, n_levels=n_levels, n_restarts=model.n_restarts,
        n_outputs=n_levels + layered)
    contexts = None
    if layered:
        # the layer as fit would have made it on these levels
        fixed, context_levels = context_choice(kwargs, n_levels)
        allowed = range(1, int(model.max_contexts) + 1) if fixed is None else (fixed,)
        contexts = restore_contexts(arrays, where, levels, context_levels, allowed)
    model._set_fitted(levels, scores)
    if contexts is not None:
        model._set_contexts(*contexts)
    model._set_prediction(prediction)
    return model


def read_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The JSON metadata of a model file (format, versions, class,
    parameters), of any format version.

    Raises
    ------
    FileNotFoundError, FileFormatError
        As :func:`load_model`, except that the format is not checked.
    """
    return _read(path)[1]


def _read(path: str | os.PathLike[str]) -> tuple[Path, dict[str, Any], dict[str, np.ndarray]]:
    """The file, its metadata and its arrays (by name, without the prefix)."""
    p = resolve_path(path, _WHAT)
    members = read_npz(p, _allowed, _WHAT, _HINTS)
    meta = _parse_metadata(p, members.pop(_META_KEY, None))
    return p, meta, {name[len(_ARRAY_PREFIX):]: arr for name, arr in members.items()}


def _read_checked(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """:func:`_read`, with the format and version checked and exactly the
    arrays the metadata lists."""
    p, meta, arrays = _read(path)
    if meta.get("format") != MODEL_FORMAT:
        raise FileFormatError(f"{p} is not a {_WHAT}: its format is "
                              f"{meta.get('format')!r}, not {MODEL_FORMAT!r}")
    version = meta.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise FileFormatError(f"{p} is corrupt: format_version must be an integer, got "
                              f"{version!r}")
    if version != MODEL_FORMAT_VERSION:
        raise FileFormatError(
            f"{p} is a {_WHAT} of format version {version} (written by context-discovery "
            f"{meta.get('package_version', '?')}); context-discovery {__version__} reads "
            f"format version {MODEL_FORMAT_VERSION} only"
        )
    listed = meta.get("arrays")
    if not isinstance(listed, list) or sorted(arrays) != sorted(map(str, listed)):
        missing = sorted(set(map(str, listed or [])) - set(arrays))
        raise FileFormatError(f"{p} is incomplete: missing arrays {missing[:5]}")
    return meta, arrays


def _allowed(name: str) -> bool:
    return name == _META_KEY or name.startswith(_ARRAY_PREFIX)


def _parse_metadata(path: Path, raw: np.ndarray | None) -> dict[str, Any]:
    if raw is None or raw.dtype.kind != "U" or raw.ndim != 0:
        raise FileFormatError(f"{path} is not a {_WHAT}: it has no context-discovery metadata")
    try:
        meta = json.loads(str(raw))
    except json.JSONDecodeError:
        raise FileFormatError(f"{path} is not a {_WHAT}: its metadata is not valid JSON") from None
    if not isinstance(meta, dict):
        raise FileFormatError(f"{path} is not a {_WHAT}: its metadata is not a JSON object")
    return meta


def _prefixed(arrays: Mapping[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    return {k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)}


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
    ``n_restarts`` restarts and ``n_outputs`` rows of prediction counts
    (default ``n_levels``): ``(levels, n_observations, restart_scores,
    prediction)``.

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
