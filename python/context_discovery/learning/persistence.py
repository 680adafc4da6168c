"""Saving and loading fitted models without pickle.

A model file is a single ``.npz`` archive (a zip of ``.npy`` arrays, written
by :func:`numpy.savez_compressed`) holding

* ``__metadata__``: a JSON string (a 0-d unicode array) with the format name
  :data:`FORMAT_NAME`, the format version :data:`FORMAT_VERSION`, the version
  of context-discovery that wrote it, the estimator's class and its
  ``get_params()``;
* ``fitted/<name>``: the fitted state, one plain numeric array per entry of
  the estimator's ``_fitted_arrays()``.

Nothing in the file is executed on load: it is opened with
``allow_pickle=False`` and the estimator class is looked up in a fixed table
of known classes (:data:`MODEL_CLASSES`), never imported by name from the file.

Saving is atomic: the archive is written to a temporary file in the target's
directory, flushed to disk and renamed over the target with
:func:`os.replace`, so an interrupted save leaves either the old file or no
file, never a half-written one.

Loading checks everything it relies on and raises :class:`ValueError` with a
one-line reason for a truncated or corrupt file, a file of another format
version, or a file that is not a context-discovery model (for example a
trajectory ``.npz``); :class:`FileNotFoundError` when there is no file.

Parameters that JSON cannot hold exactly are converted: tuples are stored as
lists and read back as tuples; a ``random_state`` that is a
:class:`numpy.random.RandomState` is stored as ``None`` (it only seeds
``fit``, and a loaded model is already fitted).
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from .._native import __version__
from ..files import atomic_write

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "MODEL_CLASSES", "save_model", "load_model",
           "read_metadata"]

#: The ``format`` field of every model file.
FORMAT_NAME = "context-discovery-model"

#: Incremented whenever the layout of the arrays or metadata changes
#: incompatibly; files of another version are refused with a clear message.
FORMAT_VERSION = 1

#: Estimator classes a file may name: "module:qualname" -> (module, attribute).
MODEL_CLASSES: dict[str, tuple[str, str]] = {
    "context_discovery.learning.hierarchy:HierarchicalTransitionModel": (
        "context_discovery.learning.hierarchy",
        "HierarchicalTransitionModel",
    ),
}

_META_KEY = "__metadata__"
_FITTED_PREFIX = "fitted/"








def _package_version() -> str:
    return str(__version__)


def _to_json(value: Any, name: str) -> Any:
    """A JSON-compatible copy of a parameter value."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value)
    if isinstance(value, list | tuple | np.ndarray):
        return [_to_json(v, name) for v in value]
    if isinstance(value, dict):
        return {str(k): _to_json(v, name) for k, v in value.items()}
    if isinstance(value, np.random.RandomState | np.random.Generator) and name == "random_state":
        return None
    raise TypeError(
        f"parameter {name}={value!r} cannot be saved: only numbers, strings, None and "
        "lists/tuples/dicts of them are supported"
    )


def _from_json(value: Any) -> Any:
    """Inverse of :func:`_to_json`: lists become tuples (recursively)."""
    if isinstance(value, list):
        return tuple(_from_json(v) for v in value)
    if isinstance(value, dict):
        return {k: _from_json(v) for k, v in value.items()}
    return value


def _class_key(model: object) -> str:
    cls = type(model)
    return f"{cls.__module__}:{cls.__qualname__}"


def _resolve_class(key: str) -> type:
    if key not in MODEL_CLASSES:
        raise ValueError(f"unknown model class {key!r}; this version reads {sorted(MODEL_CLASSES)}")
    import importlib

    module, attr = MODEL_CLASSES[key]
    return getattr(importlib.import_module(module), attr)


def save_model(model: Any, path: str | os.PathLike[str]) -> Path:
    """Write a fitted estimator to ``path`` (an ``.npz`` file), atomically.

    Parameters
    ----------
    model : HierarchicalTransitionModel
        A fitted estimator with ``get_params()`` and ``_fitted_arrays()``.
    path : str or path-like
        Target file; ``.npz`` is appended when the name has another suffix
        (as :func:`numpy.savez` would). Missing parent directories are made.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    TypeError
        When ``model`` is not a supported estimator, or a parameter cannot be
        stored as JSON.
    sklearn.exceptions.NotFittedError
        When the model is not fitted.
    """
    key = _class_key(model)
    if key not in MODEL_CLASSES or not hasattr(model, "_fitted_arrays"):
        raise TypeError(f"cannot save a {type(model).__name__}: not a context-discovery model")
    arrays = model._fitted_arrays()
    params = {name: _to_json(value, name) for name, value in model.get_params(deep=False).items()}
    metadata = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "package_version": _package_version(),
        "class": key,
        "params": params,
        "arrays": sorted(arrays),
    }
    payload: dict[str, np.ndarray] = {_META_KEY: np.array(json.dumps(metadata, sort_keys=True))}
    for name, arr in arrays.items():
        arr = np.asarray(arr)
        if arr.dtype == object:
            raise TypeError(f"fitted array {name!r} has dtype object, which cannot be saved")
        payload[_FITTED_PREFIX + name] = arr

    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_suffix(path.suffix + ".npz")
    atomic_write(path, lambda fh: np.savez_compressed(fh, **payload))
    return path


def _resolve_path(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if p.is_file():
        return p
    alt = p.with_suffix(p.suffix + ".npz")
    if p.suffix != ".npz" and alt.is_file():
        return alt
    if p.exists():
        raise ValueError(f"{p} is not a file")
    raise FileNotFoundError(f"no model file at {p}")


def _read(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read and check the metadata and every array of a model file."""
    with open(path, "rb") as fh:
        magic = fh.read(4)
    if magic != b"PK\x03\x04":
        raise ValueError(f"{path} is not a context-discovery model file (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as data:
            names = set(data.files)
            if _META_KEY not in names:
                hint = (" (it looks like a trajectory: load it with Trajectory.load)"
                        if "observations" in names else "")
                raise ValueError(f"{path} is not a context-discovery model file{hint}")
            meta_raw = data[_META_KEY]
            if meta_raw.dtype.kind != "U" or meta_raw.ndim != 0:
                raise ValueError(f"{path} is not a context-discovery model file")
            try:
                meta = json.loads(str(meta_raw))
            except json.JSONDecodeError:
                raise ValueError(f"{path}: the model metadata is not valid JSON") from None
            if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
                raise ValueError(f"{path} is not a context-discovery model file")
            version = meta.get("format_version")
            if version != FORMAT_VERSION:
                raise ValueError(
                    f"{path} is a model of format version {version} (written by "
                    f"context-discovery {meta.get('package_version', '?')}); this version "
                    f"({_package_version()}) reads format version {FORMAT_VERSION}"
                )
            arrays = {
                name[len(_FITTED_PREFIX):]: data[name]
                for name in data.files
                if name.startswith(_FITTED_PREFIX)
            }
    except ValueError as err:
        msg = str(err)
        if msg.startswith(str(path)):
            raise
        raise ValueError(f"{path} is not a readable model file ({msg})") from None
    except (zipfile.BadZipFile, OSError, EOFError, KeyError) as err:
        raise ValueError(
            f"{path} is not a readable model file: truncated or corrupt ({err})"
        ) from None
    expected = meta.get("arrays")
    if not isinstance(expected, list) or sorted(arrays) != sorted(expected):
        missing = sorted(set(expected or []) - set(arrays))
        raise ValueError(f"{path} is incomplete: missing arrays {missing[:5]}")
    return meta, arrays


def read_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The JSON metadata of a model file (format, versions, class, params),
    after the same checks as :func:`load_model`."""
    meta, _ = _read(_resolve_path(path))
    return meta


def load_model(path: str | os.PathLike[str]) -> Any:
    """Read a model written by :func:`save_model`.

    Parameters
    ----------
    path : str or path-like
        The ``.npz`` file (``.npz`` may be left off, as for :func:`save_model`).

    Returns
    -------
    HierarchicalTransitionModel
        Fitted, with the saved parameters; ``transform`` gives exactly the
        output of the model that was saved.

    Raises
    ------
    FileNotFoundError
        When there is no file at ``path``.
    ValueError
        When the file is truncated or corrupt, of another format version, or
        not a context-discovery model.
    """
    path = _resolve_path(path)
    meta, arrays = _read(path)
    cls = _resolve_class(str(meta.get("class")))
    params = meta.get("params")
    if not isinstance(params, dict):
        raise ValueError(f"{path}: the model metadata has no parameters")
    try:
        model = cls(**{k: _from_json(v) for k, v in params.items()})
        model._restore_fitted(arrays)
    except (KeyError, TypeError, ValueError, IndexError) as err:
        raise ValueError(f"{path} holds an inconsistent model ({type(err).__name__}: {err})") \
            from None
    return model
