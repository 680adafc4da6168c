"""Archive files without pickle: JSON metadata plus named numeric arrays.

An archive is a single ``.npz`` file (a zip of ``.npy`` arrays, written by
:func:`numpy.savez_compressed`) holding

* ``__metadata__``: a JSON object (a 0-d unicode array) with the archive's
  ``format`` name, its ``format_version`` (an integer), the
  ``package_version`` of context-discovery that wrote it, and whatever the
  writer adds;
* ``arrays/<name>``: one plain numeric array per name.

This module knows nothing of what an archive holds: model files are written
and read by :meth:`HierarchicalTransitionModel.save
<context_discovery.learning.hierarchy.HierarchicalTransitionModel.save>` and
``load`` on top of :func:`write_archive` and :func:`read_archive`.

Nothing in a file is executed on load, and nothing large is read before
the file's members and declared sizes are checked
(:func:`context_discovery.files.read_npz`). Saving is atomic
(:func:`context_discovery.files.atomic_write`). Every problem with a file
raises :class:`~context_discovery.errors.FileFormatError` with a one-line
reason naming the file; a missing file raises :class:`FileNotFoundError`.

Readers built on this module check each array they use with
:func:`context_discovery.files.npz_array` and
:func:`~context_discovery.files.npz_int`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._native import __version__
from ..errors import FileFormatError
from ..files import atomic_write, npz_target, read_npz

__all__ = [
    "write_archive",
    "read_archive",
    "read_metadata",
    "resolve_path",
]

_META_KEY = "__metadata__"
_ARRAY_PREFIX = "arrays/"

#: What a file with these members probably is.
_HINTS = {"observations": "it looks like a trajectory: load it with Trajectory.load"}


def write_archive(
    path: str | os.PathLike[str],
    format_name: str,
    format_version: int,
    metadata: Mapping[str, Any],
    arrays: Mapping[str, np.ndarray],
) -> Path:
    """Write an archive to ``path``, atomically.

    Parameters
    ----------
    path : str or path-like
        Target file; ``.npz`` is appended when the name has another suffix.
        Its directory must exist.
    format_name, format_version : str, int
        What the file is; stored in the metadata.
    metadata : mapping
        JSON-serialisable fields added to the metadata.
    arrays : mapping of str to ndarray
        Numeric or boolean arrays (no object dtype).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    meta = dict(metadata)
    meta.update(format=format_name, format_version=int(format_version),
                package_version=str(__version__), arrays=sorted(arrays))
    payload = {_META_KEY: np.array(json.dumps(meta, sort_keys=True))}
    for name, arr in arrays.items():
        payload[_ARRAY_PREFIX + name] = np.asarray(arr)
    target = npz_target(path)
    atomic_write(target, lambda fh: np.savez_compressed(fh, **payload))  # type: ignore[arg-type]
    return target


def resolve_path(path: str | os.PathLike[str], what: str = "model file") -> Path:
    """``path``, or ``path`` + ``.npz`` when only that exists."""
    p = Path(path)
    if p.is_file():
        return p
    alt = p.with_suffix(p.suffix + ".npz")
    if p.suffix != ".npz" and alt.is_file():
        return alt
    if p.exists():
        raise FileFormatError(f"{p} is not a {what}: it is not a regular file")
    raise FileNotFoundError(f"no {what} at {p}")


def _allowed(name: str) -> bool:
    return name == _META_KEY or name.startswith(_ARRAY_PREFIX)


def _parse_metadata(path: Path, raw: np.ndarray | None, what: str) -> dict[str, Any]:
    if raw is None or raw.dtype.kind != "U" or raw.ndim != 0:
        raise FileFormatError(f"{path} is not a {what}: it has no context-discovery metadata")
    try:
        meta = json.loads(str(raw))
    except json.JSONDecodeError:
        raise FileFormatError(f"{path} is not a {what}: its metadata is not valid JSON") from None
    if not isinstance(meta, dict):
        raise FileFormatError(f"{path} is not a {what}: its metadata is not a JSON object")
    return meta


def _check_format(path: Path, meta: dict[str, Any], format_name: str, format_version: int,
                  what: str) -> None:
    if meta.get("format") != format_name:
        raise FileFormatError(f"{path} is not a {what}: its format is "
                              f"{meta.get('format')!r}, not {format_name!r}")
    version = meta.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise FileFormatError(f"{path} is corrupt: format_version must be an integer, got "
                              f"{version!r}")
    if version != format_version:
        raise FileFormatError(
            f"{path} is a {what} of format version {version} (written by context-discovery "
            f"{meta.get('package_version', '?')}); context-discovery {__version__} reads "
            f"format version {format_version} only"
        )


def _read(path: str | os.PathLike[str], what: str
          ) -> tuple[Path, dict[str, Any], dict[str, np.ndarray]]:
    p = resolve_path(path, what)
    members = read_npz(p, _allowed, what, _HINTS)
    meta = _parse_metadata(p, members.pop(_META_KEY, None), what)
    return p, meta, {name[len(_ARRAY_PREFIX):]: arr for name, arr in members.items()}


def read_archive(
    path: str | os.PathLike[str], format_name: str, format_version: int, what: str
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read and check an archive written by :func:`write_archive`.

    Returns
    -------
    metadata : dict
    arrays : dict of str to ndarray
        Exactly the arrays the metadata lists.

    Raises
    ------
    FileNotFoundError
        When there is no file.
    FileFormatError
        When it is not an archive of ``format_name`` and ``format_version``,
        or is truncated, corrupt or incomplete.
    """
    p, meta, arrays = _read(path, what)
    _check_format(p, meta, format_name, format_version, what)
    listed = meta.get("arrays")
    if not isinstance(listed, list) or sorted(arrays) != sorted(map(str, listed)):
        missing = sorted(set(map(str, listed or [])) - set(arrays))
        raise FileFormatError(f"{p} is incomplete: missing arrays {missing[:5]}")
    return meta, arrays


def read_metadata(path: str | os.PathLike[str], what: str = "model file") -> dict[str, Any]:
    """The JSON metadata of an archive (format, versions, and what its writer
    added: for a model, its class and parameters), of any format version.

    Raises
    ------
    FileNotFoundError, FileFormatError
        As :func:`read_archive`, except that the format is not checked.
    """
    return _read(path, what)[1]
