"""The fitted context layer and its filter: the events it reads (the
changes of one level's active unit), the layer's parameters, the causal
filter that gives the context of every step, and the layer as plain arrays
for a model file."""

from __future__ import annotations

from collections.abc import Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ... import _native
from ...errors import FileFormatError
from ...files import npz_array, npz_int

__all__ = ["ContextLayer", "UnitEvents", "unit_events", "count_unit_events",
           "POSTERIOR_BYTES_PER_STEP_AND_CONTEXT"]

#: Bytes per step and context of :meth:`ContextLayer.posteriors`: the
#: float64 result and, at most one an event, the events' posteriors.
POSTERIOR_BYTES_PER_STEP_AND_CONTEXT = 16


@dataclass(frozen=True, eq=False)
class UnitEvents:
    """The changes of a level's active unit over a walk.

    Attributes
    ----------
    units : ndarray of int64, shape (e,)
        The new unit at each event.
    previous : ndarray of int64, shape (e,)
        The unit before it; ``n_units`` for the first event of an episode.
    starts : ndarray of bool, shape (e,)
        First event of an episode.
    steps : ndarray of int64, shape (e,)
        The step of each event.
    n_steps : int
        Steps of the walk.
    step_starts : ndarray of bool, shape (n_steps,) or None
        The walk's episode starts (None: one episode).
    """

    units: np.ndarray
    previous: np.ndarray
    starts: np.ndarray
    steps: np.ndarray
    n_steps: int
    step_starts: np.ndarray | None


#: Steps per block when events are counted or found block by block (a bool
#: mask of this many steps at a time, not of the walk).
_EVENT_BLOCK = 1 << 22


def unit_events(units: np.ndarray, starts: np.ndarray | None, n_units: int,
                before: int = -1, max_events: int | None = None) -> UnitEvents:
    """The :class:`UnitEvents` of one level's row of ``transform``.

    Parameters
    ----------
    units : ndarray of int, shape (n,)
        The unit active at each step, -1 before the level's first node of the
        episode.
    starts : ndarray of bool, shape (n,), or None
        Episode starts (None: one episode).
    n_units : int
        Units of the level (the "no previous unit" code).
    before : int, default -1
        The unit active just before ``units`` in the same episode (a
        tracker's next chunk), -1 when the episode starts with ``units``.
    max_events : int, optional
        Keep only the first ``max_events`` events (the walk's ``n_steps`` and
        ``step_starts`` stay the whole walk's): what EM reads of a long walk,
        without arrays for the events past it. None: all of them.
    """
    u = np.asarray(units)  # read in its own dtype: no full-length copy
    n = u.shape[0]
    end = n if max_events is None else _end_of_first_events(u, starts, before, max_events)
    u = u[:end]
    head_starts = None if starts is None else np.asarray(starts, dtype=bool)[:end]
    steps = np.flatnonzero(_changes(u, head_starts, before))
    # the episode of each event (only their changes matter)
    episode = (np.zeros(steps.size, dtype=np.int64) if head_starts is None
               else np.searchsorted(np.flatnonzero(head_starts), steps, side="right"))
    first = np.r_[before < 0, episode[1:] != episode[:-1]] if steps.size else \
        np.zeros(0, dtype=bool)
    values = u[steps].astype(np.int64)
    previous = np.where(first, n_units, np.r_[before if before >= 0 else n_units,
                                              values[:-1]])
    return UnitEvents(values, previous.astype(np.int64), first, steps, n, starts)


def count_unit_events(units: np.ndarray, starts: np.ndarray | None) -> int:
    """How many events :func:`unit_events` finds in ``units`` (the same
    arguments), counted block by block without arrays as long as the walk."""
    u = np.asarray(units)
    return sum(int(np.count_nonzero(mask)) for _, mask in _blocks_of_changes(u, starts, -1))


def _changes(u: np.ndarray, starts: np.ndarray | None, before: int,
             walk_start: bool = True) -> np.ndarray:
    """Where a known unit starts (bool, shape of ``u``): it differs from the
    unit before (``before`` for element 0) or starts an episode (element 0's
    start flag read only within the walk, not at its ``walk_start``)."""
    changed = np.empty(u.shape[0], dtype=bool)
    np.not_equal(u[1:], u[:-1], out=changed[1:])
    if u.shape[0]:
        changed[0] = u[0] != before
    if starts is not None:
        flags = np.asarray(starts, dtype=bool)
        changed[int(walk_start):] |= flags[int(walk_start):]
    changed &= u >= 0
    return changed


def _blocks_of_changes(u: np.ndarray, starts: np.ndarray | None, before: int
                       ) -> Iterator[tuple[int, np.ndarray]]:
    """:func:`_changes` of the whole row, one block of steps at a time:
    ``(first step of the block, its mask)``."""
    for lo in range(0, u.shape[0], _EVENT_BLOCK):
        hi = min(lo + _EVENT_BLOCK, u.shape[0])
        yield lo, _changes(u[lo:hi], None if starts is None else starts[lo:hi],
                           int(u[lo - 1]) if lo else before, walk_start=lo == 0)


def _end_of_first_events(u: np.ndarray, starts: np.ndarray | None, before: int,
                         n_events: int) -> int:
    """The step after the ``n_events``-th event of ``u`` (its length when
    there are no more; 0 for none)."""
    if n_events <= 0:
        return 0
    seen = 0
    for lo, mask in _blocks_of_changes(u, starts, before):
        count = int(np.count_nonzero(mask))
        if seen + count >= n_events:
            return lo + int(np.flatnonzero(mask)[n_events - seen - 1]) + 1
        seen += count
    return u.shape[0]


@dataclass(frozen=True, eq=False)
class ContextLayer:
    """A fitted context layer.

    Attributes
    ----------
    level : int
        The hierarchy level whose unit changes are the events.
    emission : ndarray of float64, shape (n_contexts, n_units + 1, n_units)
        ``emission[k, a, b] = P(b | a, k)``; row ``n_units`` is the first
        event of an episode.
    transmat : ndarray of float64, shape (n_contexts, n_contexts)
    start : ndarray of float64, shape (n_contexts,)
    """

    level: int
    emission: np.ndarray
    transmat: np.ndarray
    start: np.ndarray

    @property
    def n_contexts(self) -> int:
        return int(self.transmat.shape[0])

    @property
    def n_units(self) -> int:
        return int(self.emission.shape[2])

    def _chain(self, events: UnitEvents) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray, np.ndarray, np.ndarray]:
        """The arguments of the native chain routines for ``events``."""
        return (events.previous, events.units, events.starts, self.emission, self.transmat,
                self.start)

    def labels(self, units: np.ndarray, starts: np.ndarray | None,
               dtype: npt.DTypeLike = np.int64) -> np.ndarray:
        """The context active at every step (causal), shape (n,), in
        ``dtype`` (int64 by default): -1 before the level's first event of the
        episode."""
        events = unit_events(units, starts, self.n_units)
        if events.steps.size == 0:
            return np.full(events.n_steps, -1, dtype=dtype)
        at_events, _ = _native.context_filter(*self._chain(events))
        return _fill_steps(at_events, events, dtype=dtype)

    def posteriors(self, units: np.ndarray, starts: np.ndarray | None) -> np.ndarray:
        """The filtered posterior of the contexts at every step (causal),
        float64 of shape (n, ``n_contexts``): after the level's latest event
        of the episode at or before the step, the one whose most probable
        context (the first on a tie) is :meth:`labels`' label; before the
        episode's first event, ``start`` (no evidence yet).

        Memory: :data:`POSTERIOR_BYTES_PER_STEP_AND_CONTEXT` bytes per step
        and context at most (the caller checks them, with the units').
        """
        events = unit_events(units, starts, self.n_units)
        if events.steps.size == 0:
            return np.tile(self.start, (events.n_steps, 1))
        at_events = _native.context_posteriors(*self._chain(events))
        # each step's latest event; -1 (before an episode's first event)
        # reads the start row appended after the events'
        latest = _fill_steps(np.arange(events.steps.size), events)
        return np.concatenate([at_events, self.start[None]])[latest]

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The layer as plain arrays (the inverse of :meth:`from_arrays`)."""
        return {"level": np.array(self.level, dtype=np.int64), "emission": self.emission,
                "transmat": self.transmat, "start": self.start}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], where: str,
                    level_units: Sequence[int], levels: Collection[int],
                    n_contexts: Collection[int], prefix: str = "") -> ContextLayer:
        """The layer from :meth:`to_arrays`' arrays, checked against the
        hierarchy it was fitted on: ``level`` one of ``levels`` (those its
        parameters let it read), ``emission`` of shape ``(k, n_units + 1,
        n_units)`` for that level's ``level_units[level]`` units,
        ``transmat`` ``(k, k)``, ``start`` ``(k,)``, ``k`` one of
        ``n_contexts``, and the probabilities finite, in [0, 1], rows summing
        to 1. The arrays are read as ``prefix + name`` (a model file's
        ``contexts/``).

        Raises
        ------
        FileFormatError
            Naming ``where`` and the array.
        """
        level = npz_int(arrays, f"{prefix}level", where, 0, len(level_units) - 1)
        if level not in levels:
            allowed = ", ".join(map(str, sorted(levels)))
            raise FileFormatError(f"{where}: {prefix}level is {level}, but the model's "
                                  f"parameters let the layer read level {allowed} only")
        transmat = npz_array(arrays, f"{prefix}transmat", where, "f", (None, None))
        k = transmat.shape[0]
        if k not in n_contexts:
            raise FileFormatError(f"{where}: {prefix}transmat has shape {transmat.shape}, but the "
                                  f"model's parameters allow {_counts_text(n_contexts)} "
                                  f"context(s)")
        v = int(level_units[level])
        # the shapes a layer on this level of this hierarchy has (the native
        # filter indexes emission by the level's units)
        emission = npz_array(arrays, f"{prefix}emission", where, "f",
                             (k, v + 1, v)).astype(np.float64)
        transmat = npz_array(arrays, f"{prefix}transmat", where, "f", (k, k)).astype(np.float64)
        start = npz_array(arrays, f"{prefix}start", where, "f", (k,)).astype(np.float64)
        for name, p in (("emission", emission), ("transmat", transmat), ("start", start)):
            if not _stochastic(p):
                raise FileFormatError(f"{where}: {prefix}{name} is not a table of probabilities "
                                      f"(finite, in [0, 1], each row summing to 1)")
        return cls(level, emission, transmat, start)


def _counts_text(allowed: Collection[int]) -> str:
    """``allowed`` numbers of contexts for a message: ``"1 to 6"`` or ``"3"``."""
    low, high = min(allowed), max(allowed)
    return f"{low}" if low == high else f"{low} to {high}"


def _stochastic(p: np.ndarray) -> bool:
    """Finite, in [0, 1], and summing to 1 along the last axis."""
    return bool(np.all(np.isfinite(p)) and p.min() >= 0 and p.max() <= 1
                and np.allclose(p.sum(axis=-1), 1.0))


def _fill_steps(at_events: np.ndarray, events: UnitEvents, carry: int = -1,
                dtype: npt.DTypeLike = np.int64) -> np.ndarray:
    """Each event's label held until the next event, in ``dtype``: -1 from
    an episode start to its first event, ``carry`` before the first event of
    a piece that continues an episode (``events.steps`` is not empty)."""
    n, steps = events.n_steps, events.steps
    values = np.asarray(at_events, dtype=dtype)
    if events.step_starts is not None:
        # a fresh episode forgets the previous one's last event: its start
        # holds -1 until its first event (an event at the start itself wins:
        # it comes second among equal steps, so the start's run is empty)
        fresh = np.flatnonzero(events.step_starts)
        fresh = fresh[fresh > steps[0]]
        bounds = np.concatenate([fresh, steps])
        order = np.argsort(bounds, kind="stable")
        steps = bounds[order]
        values = np.concatenate([np.full(fresh.size, -1, dtype=dtype), values])[order]
    labels = np.empty(n, dtype=dtype)
    labels[: steps[0]] = carry
    labels[steps[0]:] = np.repeat(values, np.diff(steps, append=n))
    return labels
