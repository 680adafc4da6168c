"""The Python-level checks: types, shapes, dtypes and integer ranges.

One place for them, so every function of the package reports the same
mistake with the same words. Value and geometry rules of worlds and
sequences (walls all around, symbols below ``2**32``, ...) are the Rust
core's; it raises the classes of :mod:`context_discovery.errors` itself.

Each ``check_*`` returns the value in its canonical Python type, or raises
:class:`~context_discovery.errors.InvalidTypeError` (a ``TypeError``) for a
value of the wrong type and
:class:`~context_discovery.errors.InvalidParameterError` (a ``ValueError``)
for a value out of range. ``name`` is what the message calls the value.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence

import numpy as np

from .errors import InvalidParameterError, InvalidTypeError, SequenceError

__all__ = [
    "SEED_MAX",
    "is_integer",
    "check_int",
    "check_n_jobs",
    "thread_count",
    "MAX_N_JOBS",
    "check_seed",
    "check_bool",
    "check_choice",
    "check_int_tuple",
    "check_per_level",
    "as_int_array",
    "check_bool_mask",
    "as_bool_array",
    "check_array_range",
    "as_float_array",
    "check_float",
    "split_list",
]

#: The most workers ``n_jobs`` may ask for (a Dask cluster's are all used
#: with -1).
MAX_N_JOBS = 1024

#: The largest seed: seeds are unsigned 64-bit integers.
SEED_MAX = 2**64 - 1


def is_integer(value: object) -> bool:
    """True for a Python or numpy integer that is not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def _range_text(low: int | None, high: int | None) -> str:
    if low is not None and high is not None:
        return f"an integer in [{low}, {high}]"
    if low == 1:
        return "a positive integer"
    if low == 0:
        return "a non-negative integer"
    if low is not None:
        return f"an integer >= {low}"
    if high is not None:
        return f"an integer <= {high}"
    return "an integer"


def check_int(name: str, value: object, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an ``int`` in ``[low, high]`` (either bound may be None)."""
    if not is_integer(value):
        raise InvalidTypeError(
            f"{name} must be {_range_text(low, high)}, got {type(value).__name__} {value!r}"
        )
    number = int(value)  # type: ignore[call-overload]
    if (low is not None and number < low) or (high is not None and number > high):
        raise InvalidParameterError(f"{name} must be {_range_text(low, high)}, got {number}")
    return number


def check_seed(seed: object, name: str = "seed") -> int:
    """A seed: an integer in ``[0, 2**64 - 1]``."""
    return check_int(name, seed, 0, SEED_MAX)


def check_n_jobs(n_jobs: object) -> int:
    """``n_jobs`` as joblib takes it: a positive number of workers, or a
    negative one counted from the number of cores (-1: all of them), at
    most :data:`MAX_N_JOBS` either way (joblib's workers fail with a long
    OverflowError traceback on absurd counts)."""
    number = check_int("n_jobs", n_jobs)
    if number == 0:
        raise InvalidParameterError("n_jobs must be an integer >= 1 or < 0 (-1: all cores), "
                                    "got 0")
    if abs(number) > MAX_N_JOBS:
        raise InvalidParameterError(f"n_jobs must be at most {MAX_N_JOBS} (and at least "
                                    f"-{MAX_N_JOBS}; -1: all cores), got {number}")
    return number


def thread_count(n_jobs: int) -> int:
    """Threads for a checked ``n_jobs`` (:func:`check_n_jobs`): itself when
    positive, else counted from the cores (-1: all of them), at least one."""
    return n_jobs if n_jobs > 0 else max((os.cpu_count() or 1) + 1 + n_jobs, 1)


def check_bool(name: str, value: object) -> bool:
    """A ``bool`` (or numpy bool); strings such as ``"false"`` are refused."""
    if not isinstance(value, bool | np.bool_):
        raise InvalidTypeError(f"{name} must be True or False, got {type(value).__name__} "
                               f"{value!r}")
    return bool(value)


def check_choice(name: str, value: object, choices: Sequence[str]) -> str:
    """One of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        options = ", ".join(repr(c) for c in choices)
        raise InvalidParameterError(f"{name} must be one of {options}, got {value!r}")
    return value


def check_int_tuple(name: str, value: object, low: int | None = 1,
                    high: int | None = None, min_len: int = 1) -> tuple[int, ...]:
    """A sequence of integers (not a string, not a single integer) as a tuple."""
    if isinstance(value, str | bytes) or is_integer(value) or not isinstance(value, Iterable):
        raise InvalidTypeError(
            f"{name} must be a sequence of integers (one per level), got "
            f"{type(value).__name__} {value!r}"
        )
    items = tuple(value)
    if len(items) < min_len:
        raise InvalidParameterError(f"{name} must hold at least {min_len} integer(s), got "
                                    f"{items!r}")
    return tuple(check_int(f"{name}[{i}]", v, low, high) for i, v in enumerate(items))


def check_per_level(name: str, value: object, n_levels: int, low: int = 1) -> list[int | None]:
    """One optional integer per level: None or an integer applies to every
    level; a sequence must have one entry (integer or None) per level."""
    if value is None or is_integer(value):
        return [None if value is None else check_int(name, value, low)] * n_levels
    if isinstance(value, str | bytes) or not isinstance(value, Iterable):
        raise InvalidTypeError(f"{name} must be None, an integer or one entry per level, got "
                               f"{type(value).__name__} {value!r}")
    items = list(value)
    if len(items) != n_levels:
        raise InvalidParameterError(
            f"{name} has {len(items)} entries, the schedule has {n_levels} levels"
        )
    return [None if v is None else check_int(f"{name}[{i}]", v, low) for i, v in enumerate(items)]


def as_int_array(values: object, name: str, ndim: int = 1) -> np.ndarray:
    """``values`` as an integer numpy array of ``ndim`` dimensions, in native
    byte order, without a copy when it already is one. An empty list becomes
    an empty int64 array. A ragged nesting raises
    :class:`~context_discovery.errors.SequenceError` (an
    :class:`~context_discovery.errors.InvalidParameterError`) naming ``name``."""
    if isinstance(values, np.ndarray):
        arr = values
    else:
        try:
            arr = np.asarray(values)
        except (TypeError, ValueError):  # ragged nesting
            raise SequenceError(f"{name} must be a {ndim}-D array of integers, got a "
                                f"ragged {type(values).__name__}") from None
    if arr.ndim != ndim:
        raise InvalidParameterError(f"{name} must be {ndim}-D, got shape {arr.shape}")
    if arr.size == 0 and not np.issubdtype(arr.dtype, np.integer):
        return arr.astype(np.int64)
    if not np.issubdtype(arr.dtype, np.integer):
        raise InvalidTypeError(f"{name} must hold integers, got dtype {arr.dtype}")
    if arr.dtype.byteorder == ">":
        arr = arr.astype(arr.dtype.newbyteorder("="))
    return arr


def check_bool_mask(name: str, mask: object, shape: tuple[int, ...]) -> np.ndarray:
    """A boolean array (:func:`as_bool_array`) of exactly ``shape``."""
    arr = as_bool_array(mask, name, len(shape))
    if arr.shape != shape:
        raise InvalidParameterError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def as_bool_array(values: object, name: str, ndim: int) -> np.ndarray:
    """``values`` as a ``bool`` numpy array of ``ndim`` dimensions (integers
    0/1 are not accepted: the dtype must be bool)."""
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError):  # ragged nesting
        raise InvalidParameterError(f"{name} must be a {ndim}-D bool array, got a ragged "
                                    f"{type(values).__name__}") from None
    if arr.dtype != bool:
        raise InvalidTypeError(f"{name} must be a bool array, got dtype {arr.dtype}")
    if arr.ndim != ndim:
        raise InvalidParameterError(f"{name} must be {ndim}-D, got shape {arr.shape}")
    return arr


def check_array_range(name: str, array: np.ndarray, low: int, high: int) -> None:
    """Every element of the integer ``array`` in ``[low, high]``; the message
    names the first one that is not (index and value)."""
    bad = (array < low) | (array > high)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidParameterError(
            f"{name} must hold integers in [{low}, {high}], got {array[index]} at index "
            f"{index if len(index) > 1 else index[0]}"
        )


def as_float_array(values: object, name: str, ndim: int) -> np.ndarray:
    """``values`` as a finite floating-point numpy array of ``ndim``
    dimensions, in native byte order: float32 and float64 arrays pass
    without a copy, integer arrays become float64. Bools, complex numbers,
    strings, objects, NaN and infinities are refused."""
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError):  # ragged nesting
        raise InvalidParameterError(f"{name} must be a {ndim}-D array of numbers, got a ragged "
                                    f"{type(values).__name__}") from None
    if arr.ndim != ndim:
        raise InvalidParameterError(f"{name} must be {ndim}-D, got shape {arr.shape}")
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.integer)
                                 or np.issubdtype(arr.dtype, np.floating)):
        raise InvalidTypeError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    if not np.issubdtype(arr.dtype, np.floating) or arr.dtype.itemsize < 4:
        arr = arr.astype(np.float64)
    elif arr.dtype.byteorder == ">":
        arr = arr.astype(arr.dtype.newbyteorder("="))
    if not np.isfinite(arr).all():
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise InvalidParameterError(f"{name} must be finite, got {arr[index]} at index "
                                    f"{index if len(index) > 1 else index[0]}")
    return arr


def check_float(name: str, value: object, low: float | None = None,
                high: float | None = None) -> float:
    """``value`` (a Python or numpy real number, not a bool) as a finite
    ``float`` in ``[low, high]`` (None: no bound)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer
                                                             | np.floating):
        raise InvalidTypeError(f"{name} must be a real number, got {type(value).__name__} "
                               f"{value!r}")
    number = float(value)
    if (not np.isfinite(number) or (low is not None and number < low)
            or (high is not None and number > high)):
        bound = ("" if low is None else f" >= {low}") + (
            "" if high is None else f"{' and' if low is not None else ''} <= {high}")
        raise InvalidParameterError(f"{name} must be a finite number{bound}, got {number}")
    return number


#: The largest integer ``random_state`` (numpy's ``RandomState`` takes 32 bits).
RANDOM_STATE_MAX = 2**32 - 1


def check_random_state_param(name: str, value: object) -> None:
    """A scikit-learn ``random_state``: None, an integer in
    ``[0, 2**32 - 1]`` or a :class:`numpy.random.RandomState`."""
    if is_integer(value):
        check_int(name, value, 0, RANDOM_STATE_MAX)
    elif value is not None and not isinstance(value, np.random.RandomState):
        raise InvalidTypeError(f"{name} must be None, an integer or a "
                               f"numpy.random.RandomState, got {type(value).__name__} {value!r}")


def split_list(name: str, text: str, what: str) -> list[str]:
    """The non-empty, stripped parts of a comma-separated ``text`` (a
    command-line list such as ``30,30,2`` or ``paper,tl``); none at all is an
    :class:`~context_discovery.errors.InvalidParameterError` saying
    ``expected comma-separated {what}``."""
    parts = [part.strip() for part in text.split(",") if part.strip()]
    if not parts:
        raise InvalidParameterError(f"{name}: expected comma-separated {what}, got {text!r}")
    return parts
