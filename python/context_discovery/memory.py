"""How much memory a request may take, checked before it is allocated.

A leaf module (it imports only the core and :mod:`context_discovery.errors`): anything
that allocates an amount the user chooses (a walk of ``n_steps`` steps, ...)
calls :func:`check_memory` first, so that a request larger than the machine
raises :class:`~context_discovery.errors.CapacityError` naming the argument
instead of swapping until the kernel kills the process.
"""

from __future__ import annotations

import sys

from . import _native
from .errors import CapacityError

__all__ = ["available_memory", "check_memory", "format_bytes"]


def available_memory() -> int | None:
    """Bytes of memory a new allocation can have, or None when unknown.

    The Rust core's probe, so that Python and the core refuse the same
    requests: the least of ``MemAvailable`` in ``/proc/meminfo`` (free memory
    plus the caches the kernel can drop), the room left under a cgroup v2
    memory limit, and the environment variable
    ``CONTEXT_DISCOVERY_MEMORY_LIMIT`` (bytes; it can only lower the limit).
    None where none of them is known (not Linux, no variable set).
    """
    return _native.memory_limit()


def format_bytes(n_bytes: int) -> str:
    """``n_bytes`` for a message, in decimal units: ``"55.0 GB"``."""
    if n_bytes < 1000:
        return f"{n_bytes} bytes"
    value = n_bytes / 1000
    for unit in ("kB", "MB", "GB", "TB", "PB"):
        if value < 1000:
            return f"{value:.1f} {unit}"
        value /= 1000
    return f"{value:.1f} EB"


def check_memory(name: str, value: int, n_bytes: int, per_unit: str) -> None:
    """Raise :class:`CapacityError` when ``n_bytes`` exceed the memory available.

    Parameters
    ----------
    name, value : str, int
        The argument that sets the size (``"n_steps"``, 5_000_000_000), named in
        the message.
    n_bytes : int
        Bytes the request needs.
    per_unit : str
        How the size follows from the argument, for the message
        (``"11 bytes per step"``).

    Without a memory probe, the limit is the largest size an allocation can
    have (``sys.maxsize``), so absurd sizes are refused on every platform.
    """
    available = available_memory()
    limit = sys.maxsize if available is None else min(available, sys.maxsize)
    if n_bytes > limit:
        have = ("the largest allocation" if available is None
                else f"the {format_bytes(available)} of memory available")
        raise CapacityError(
            f"{name}={value} needs {format_bytes(n_bytes)} ({per_unit}), more than "
            f"{have}"
        )
