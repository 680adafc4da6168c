"""Writing files safely (atomically, as strict JSON) and reading ``.npz``
archives safely.

Every file the package writes (trajectories, models, reports, figures) goes
through :func:`atomic_write`, so an interrupted write leaves either the old
file or no file, never a half-written one. Every ``.npz`` file it reads
(models, trajectories) goes through :func:`read_npz`, which checks the
archive's members and their declared sizes before reading any array.
:func:`npz_target` and :func:`resolve_path` are the paths a save writes and
a load reads.
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
import warnings
import zipfile
import zlib
from collections.abc import Callable, Collection, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from .errors import FileFormatError, InvalidParameterError, InvalidTypeError

__all__ = ["TEMP_PREFIX", "atomic_write", "npz_target", "resolve_path", "read_npz", "npz_array",
           "npz_int", "to_jsonable", "write_json"]

#: Temporary files of :func:`atomic_write` are named ``.cd-tmp-<pid>-<hex>``
#: (short, so that any legal target name can be saved).
TEMP_PREFIX = ".cd-tmp-"

_TEMP_NAME = re.compile(re.escape(TEMP_PREFIX) + r"(\d+)-[0-9a-f]{8}")

_NPZ_MAGIC = b"PK\x03\x04"


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists (one of another user counts as alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def _remove_leftovers(directory: Path) -> None:
    """Remove temporary files that dead processes left in ``directory``
    (a killed save), warning with their names."""
    removed = []
    for entry in os.scandir(directory):
        match = _TEMP_NAME.fullmatch(entry.name)
        if match is None or int(match.group(1)) == os.getpid() or _alive(int(match.group(1))):
            continue
        try:
            os.unlink(entry.path)
        except OSError:
            continue  # removed meanwhile, or not ours to remove
        removed.append(entry.path)
    if removed:
        warnings.warn(f"removed {len(removed)} temporary file(s) left by interrupted saves: "
                      f"{', '.join(removed)}", stacklevel=3)


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[bytes]], None]) -> Path:
    """Write a file atomically: ``write(fh)`` fills a temporary file in the
    target's directory, which is flushed to disk and renamed over ``path``
    (:func:`os.replace`).

    On any exception, Ctrl-C included, the temporary file is removed and an
    existing ``path`` is left untouched; an :class:`OSError` names ``path``,
    never the temporary file. The new file gets the usual permissions
    (``0o666`` minus the umask). Temporary files that killed processes left
    in the directory are removed first (with a warning).

    Raises
    ------
    FileNotFoundError
        When the target's directory does not exist (it is not made).
    """
    path = Path(path)
    directory = path.parent
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {path}: the directory {directory} does not exist")
    _remove_leftovers(directory)
    tmp = directory / f"{TEMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}"
    try:
        with open(tmp, "xb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise type(err)(err.errno, err.strerror or str(err), os.fspath(path)) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def npz_target(path: str | os.PathLike[str], name: str = "path") -> Path:
    """The ``.npz`` file a save of ``path`` writes: ``path`` itself when it
    ends in ``.npz``, else ``path`` + ``.npz``.

    The one check of a save's target, for the API (``model.save``,
    ``Trajectory.save``) and the command line (``--out``): a path that names
    a directory is refused rather than turned into a file beside it
    (``Path("runs/")`` is ``runs``, which would become ``runs.npz``).

    Parameters
    ----------
    path : str or path-like
        The target the user gave.
    name : str, default "path"
        The argument or option, for the message (``"--out"``).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InvalidParameterError
        When ``path`` is empty, ends with a path separator, or it or its
        ``.npz`` form is an existing directory.
    """
    if not isinstance(path, str | os.PathLike):
        raise InvalidTypeError(f"{name} must be a str or path, got {type(path).__name__}")
    text = os.fspath(path)
    if not isinstance(text, str):
        raise InvalidTypeError(f"{name} must be a str path, got {type(text).__name__}")
    if not text.strip():
        raise InvalidParameterError(f"{name} is empty; give a file name, e.g. out.npz")
    given = Path(text)
    separators = tuple(s for s in (os.sep, os.altsep) if s)
    if text.endswith(separators) or given.name in ("", ".", ".."):
        raise InvalidParameterError(f"{name}: {text!r} names a directory; give a file name, "
                                    f"e.g. {given / 'out.npz'}")
    target = given if given.suffix == ".npz" else given.with_suffix(given.suffix + ".npz")
    for p in (given, target):
        if p.is_dir():
            raise InvalidParameterError(
                f"{name}: {p} is a directory; give a file name, e.g. {p / 'out.npz'}")
    return target


def resolve_path(path: str | os.PathLike[str], what: str) -> Path:
    """The file a load of ``path`` reads: ``path``, or ``path`` + ``.npz``
    when only that exists (what a save of ``path`` wrote, :func:`npz_target`).

    Raises
    ------
    FileNotFoundError
        When neither exists (``what`` names the file: ``"model file"``).
    FileFormatError
        When ``path`` exists but is not a regular file (a directory, a FIFO).
    """
    p = Path(path)
    if p.is_file():
        return p
    alt = p.with_suffix(p.suffix + ".npz")
    if p.suffix != ".npz" and alt.is_file():
        return alt
    if p.exists():
        raise FileFormatError(f"{p} is not a {what}: it is not a regular file")
    raise FileNotFoundError(f"no {what} at {p}")


def _member_header(zf: zipfile.ZipFile, info: zipfile.ZipInfo, where: str) -> None:
    """Check one ``.npy`` member's header against its declared size."""
    try:
        with zf.open(info) as fh:
            version = np.lib.format.read_magic(fh)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
            elif version == (2, 0):
                shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
            else:
                raise ValueError(f"unsupported .npy format version {version}")
            header_size = fh.tell()
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, SyntaxError) as err:
        raise FileFormatError(f"{where}: member {info.filename} is not a numpy array "
                              f"({err})") from None
    if dtype.hasobject:
        raise FileFormatError(f"{where}: member {info.filename} holds Python objects")
    declared = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if declared != info.file_size - header_size:
        raise FileFormatError(
            f"{where} is corrupt: member {info.filename} declares {declared} bytes of data, "
            f"the archive holds {info.file_size - header_size}"
        )


def _check_members(where: str, infos: list[zipfile.ZipInfo], allowed: Callable[[str], bool],
                   what: str, hints: Mapping[str, str]) -> None:
    """Refuse a member that is not an allowed ``.npy`` array, naming it and,
    from all member names, what the file probably is."""
    names = [info.filename.removesuffix(".npy") for info in infos]
    bad = [info.filename for info, name in zip(infos, names, strict=True)
           if not info.filename.endswith(".npy") or not allowed(name)]
    if bad:
        hint = next((hints[n] for n in names if n in hints), None)
        raise FileFormatError(f"{where} is not a {what}: unexpected member {bad[0]!r}"
                              + (f" ({hint})" if hint else ""))


def read_npz(
    path: str | os.PathLike[str],
    names: Collection[str] | Callable[[str], bool],
    what: str,
    hints: Mapping[str, str] | None = None,
) -> dict[str, np.ndarray]:
    """Read every array of an ``.npz`` archive, safely.

    Before any array is read, the archive's members are checked: each must
    be an ``.npy`` member whose name (without ``.npy``) is allowed by
    ``names``, and the data size its header declares must equal the size the
    archive declares for it; so an unknown or oversized member, or a header
    declaring a huge array in a tiny file, is refused without being read.
    Nothing is unpickled.

    Parameters
    ----------
    path : str or path-like
        The file.
    names : collection of str, or callable(str) -> bool
        The array names allowed in the file.
    what : str
        What the file should be (``"model file"``), for the messages.
    hints : mapping of str to str, optional
        For a disallowed member name, what the file probably is instead
        (``{"observations": "it looks like a trajectory"}``), added to the
        message.

    Returns
    -------
    dict of str to ndarray
        Every array of the file, by name.

    Raises
    ------
    FileNotFoundError
        When there is no file at ``path``.
    FileFormatError
        When the file is not an ``.npz`` archive, holds a member that is not
        allowed, or is truncated or corrupt.
    """
    path = Path(path)
    allowed = names if callable(names) else names.__contains__
    with open(path, "rb") as raw:
        if raw.read(4) != _NPZ_MAGIC:
            raise FileFormatError(f"{path} is not a {what} (not an .npz archive)")
        try:
            with zipfile.ZipFile(raw) as zf:
                infos = zf.infolist()
                _check_members(os.fspath(path), infos, allowed, what, hints or {})
                for info in infos:
                    _member_header(zf, info, os.fspath(path))
                out = {}
                for info in infos:
                    with zf.open(info) as fh:
                        out[info.filename.removesuffix(".npy")] = np.lib.format.read_array(
                            fh, allow_pickle=False
                        )
                return out
        except (zipfile.BadZipFile, zlib.error, OSError, EOFError, ValueError) as err:
            if isinstance(err, FileFormatError):
                raise
            raise FileFormatError(f"{path} is not a readable {what}: truncated or corrupt "
                                  f"({err})") from None


def npz_array(arrays: Mapping[str, np.ndarray], name: str, where: str, kinds: str,
          shape: tuple[int | None, ...]) -> np.ndarray:
    """``arrays[name]``, checked: its dtype kind is one of ``kinds``
    (numpy kind letters, e.g. ``"iu"``) and its shape matches ``shape``
    (None matches any length). ``where`` prefixes the messages."""
    if name not in arrays:
        raise FileFormatError(f"{where}: the array {name} is missing")
    arr = arrays[name]
    if arr.dtype.kind not in kinds:
        raise FileFormatError(f"{where}: {name} has dtype {arr.dtype}, expected kind {kinds!r}")
    if arr.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        want = tuple("*" if s is None else s for s in shape)
        raise FileFormatError(f"{where}: {name} has shape {arr.shape}, expected {want}")
    return arr


def npz_int(arrays: Mapping[str, np.ndarray], name: str, where: str,
               low: int, high: int | None = None) -> int:
    """A 0-d integer array of ``arrays`` in ``[low, high]``, as an int."""
    value = int(npz_array(arrays, name, where, "iu", ()))
    if value < low or (high is not None and value > high):
        bounds = f"[{low}, {high}]" if high is not None else f">= {low}"
        raise FileFormatError(f"{where}: {name} is {value}, expected {bounds}")
    return value


def to_jsonable(value: Any) -> Any:
    """A strictly JSON-compatible copy (numpy scalars/arrays converted, nan and
    inf as None, tuples as lists, unknown objects as their repr)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, complex | np.complexfloating):
        return [to_jsonable(value.real), to_jsonable(value.imag)]
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return repr(value)


def write_json(path: str | os.PathLike[str], data: Any) -> Path:
    """Write ``data`` as indented JSON, atomically (temporary file + rename)."""
    path = Path(path)
    text = json.dumps(to_jsonable(data), indent=2, sort_keys=False, allow_nan=False) + "\n"
    def write(fh: IO[bytes]) -> None:
        fh.write(text.encode("utf-8"))

    atomic_write(path, write)
    return path
