"""The context layer: a sticky hidden context filtered over one level's events.

A level's units summarise the recent past only as far back as its latest
node; a context (a kind of room, a regime of a source) lasts much longer. The
context layer integrates the evidence of every event since the context
began:

* the *events* are the changes of the unit active at one level of the
  hierarchy (``level``), as ``transform`` gives them;
* a hidden context ``z`` follows a Markov chain over the events (``transmat``,
  fitted: contexts that last long get a diagonal close to 1), and each
  context has its own Markov chain over the level's units: the likelihood of
  event ``e`` is ``P(u_e | u_{e-1}, z_e)`` (``emission``);
* the parameters are fitted by EM (Baum-Welch; the E-step, summed into the
  M-step's counts, in the Rust core),
  started from the hierarchy's top level clustered into as many units as
  contexts, run to convergence (16 to 64 iterations) while its contexts
  persist (:func:`fit_context_layer`);
* the context reported at a step is the most probable one given the events
  up to that step (forward filtering), so the layer is causal as the levels
  are.

The number of contexts. A context is something that *persists*: when the
data is explained by ``K + 1`` contexts of which one lasts only a few events
on average, that split describes the level's own short-range structure, not
a hidden context. :func:`select_contexts` therefore takes ``K = 1, 2, ...``
in turn and keeps the largest ``K`` before the first whose least persistent
context lasts fewer than ``min_dwell`` events on average (mean dwell
``1 / (1 - transmat[k, k])``), or whose rarest context holds less than
``min_share`` of the events, or that does not raise the training
log-likelihood over ``K - 1`` (contexts the events cannot tell apart, such as
those of a deterministic ``0, 1, 0, 1, ...``, keep the sticky transition
matrix EM starts from, so they would seem to last). A source without hidden
context gets ``K = 1``.
A layer on a level whose events are a step or two apart can also be held to
a length in steps (``min_dwell_steps``; the hierarchy sets it for levels
below its reference level, :mod:`~context_discovery.learning.hierarchy`).
The record of every candidate is kept (:class:`ContextCandidate`), with
each context's mean stay in events and in steps (``dwell_steps``, which can
be compared between levels).

How many contexts a level's events can tell apart: each context has a table
of ``(n_units + 1) x n_units`` transition probabilities, and
:func:`supported_contexts` counts how many such tables the events fill with
:data:`EVENTS_PER_CELL` events per cell (the same five per cell as the depth
rule of the levels). The hierarchy lets a higher level's layer compete with
the lowest one's only when its events support every ``K`` it may report
(with fewer, EM finds splits of noise that still persist); the rule does not
bound the lowest level's ``K`` (that loses short walks: 300k steps of the
paper's world support one context by it, yet hold two).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from .. import _native
from ..errors import FileFormatError
from ..files import npz_array, npz_int

__all__ = [
    "FRESH",
    "FilterState",
    "ContextCandidate",
    "ContextLayer",
    "ContextSelection",
    "UnitEvents",
    "fit_context_layer",
    "select_contexts",
    "supported_contexts",
    "unit_events",
    "EVENTS_PER_CELL",
    "MAX_EM_EVENTS",
    "MAX_EM_EVENTS_LOW",
]

#: The fewest events per cell of the contexts' transition tables for ``K``
#: contexts to be fitted (:func:`supported_contexts`).
EVENTS_PER_CELL = 5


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


def unit_events(units: np.ndarray, starts: np.ndarray | None, n_units: int,
                before: int = -1) -> UnitEvents:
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
    """
    u = np.asarray(units)  # read in its own dtype: no full-length copy
    n = u.shape[0]
    changed = np.empty(n, dtype=bool)
    np.not_equal(u[1:], u[:-1], out=changed[1:])
    if starts is not None:
        changed |= np.asarray(starts, dtype=bool)
    if n:
        changed[0] = u[0] != before
    changed &= u >= 0
    steps = np.flatnonzero(changed)
    # the episode of each event (only their changes matter)
    episode = (np.zeros(steps.size, dtype=np.int64) if starts is None
               else np.searchsorted(np.flatnonzero(starts), steps, side="right"))
    first = np.r_[before < 0, episode[1:] != episode[:-1]] if steps.size else \
        np.zeros(0, dtype=bool)
    values = u[steps].astype(np.int64)
    previous = np.where(first, n_units, np.r_[before if before >= 0 else n_units,
                                              values[:-1]])
    return UnitEvents(values, previous.astype(np.int64), first, steps, n, starts)


@dataclass(frozen=True, eq=False)
class FilterState:
    """Where a context filter stands within an episode: the level's active
    unit (-1: no event yet), the context reported (-1: none yet) and the
    posterior over the contexts after the last event (None: no event yet)."""

    unit: int
    label: int
    posterior: np.ndarray | None


#: The state at an episode start.
FRESH = FilterState(-1, -1, None)


@dataclass(frozen=True)
class ContextCandidate:
    """One number of contexts tried by :func:`select_contexts`.

    Attributes
    ----------
    n_contexts : int
    dwell : tuple of float
        Mean events per stay in each context, ``1 / (1 - transmat[k, k])``
        (``inf`` for one context).
    share : tuple of float
        Share of the events in each context (posterior mass).
    log_likelihood : float
        Training log-likelihood per event.
    accepted : bool
        Whether it passed the persistence test.
    steps_per_event : float
        Steps of the walk per event of the level (the events EM was fitted
        on); ``nan`` in model files written before it was recorded.
    """

    n_contexts: int
    dwell: tuple[float, ...]
    share: tuple[float, ...]
    log_likelihood: float
    accepted: bool
    steps_per_event: float = math.nan

    @property
    def dwell_steps(self) -> tuple[float, ...]:
        """Mean steps per stay in each context: ``dwell`` in steps of the
        walk, comparable between levels (their events are not)."""
        return tuple(d * self.steps_per_event for d in self.dwell)


@dataclass(frozen=True)
class ContextSelection:
    """Why the context layer has the number of contexts it has.

    Attributes
    ----------
    n_contexts : int
    rule : str
        "given" (``n_contexts`` was an int) or "persistence".
    candidates : tuple of ContextCandidate
    reason : str
        One line for the report and ``evaluate``'s table.
    """

    n_contexts: int
    rule: str
    candidates: tuple[ContextCandidate, ...]
    reason: str

    @property
    def chosen(self) -> ContextCandidate:
        """The candidate with the number of contexts kept."""
        return [c for c in self.candidates if c.n_contexts == self.n_contexts][-1]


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

    def follow(self, units: np.ndarray, state: FilterState) -> tuple[np.ndarray, FilterState]:
        """:meth:`labels` of the next piece of an episode: ``units`` (the
        level's row for the piece) continuing from ``state`` (that of the
        pieces before; :data:`FRESH` at an episode start). Returns the
        piece's contexts and the state after it."""
        events = unit_events(units, None, self.n_units, before=state.unit)
        if events.steps.size == 0:
            return np.full(events.n_steps, state.label, dtype=np.int64), state
        at_events, last = _native.context_filter(*self._chain(events), state.posterior)
        labels = _fill_steps(at_events, events, carry=state.label)
        return labels, FilterState(int(events.units[-1]), int(at_events[-1]), last)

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


# ------------------------------------------------------------------ fitting
#: EM iterations of the context layer: at least ``MIN_ITER``, at most
#: ``MAX_ITER``, and it stops when an iteration gains less than ``TOL`` nats
#: per event (:func:`fit_context_layer`).
MIN_ITER = 16
MAX_ITER = 64
TOL = 1e-6
#: The most events EM reads (:func:`fit_context_layer`).
MAX_EM_EVENTS = 1_000_000
#: The most events EM reads on a level below the hierarchy's reference level
#: (an event every step or two; the hierarchy holds such a layer's contexts
#: to a length in steps: ``min_dwell_steps``).
MAX_EM_EVENTS_LOW = 250_000


def _initial_counts(events: UnitEvents, gamma: np.ndarray, n_units: int) -> np.ndarray:
    """The emission counts ``(k, n_units + 1, n_units)`` of the events
    weighted by ``gamma`` (e, k): the M-step's input for the first layer (the
    native E-step gives them for the others)."""
    k = gamma.shape[1]
    cell = events.previous * n_units + events.units
    size = (n_units + 1) * n_units
    return np.stack([np.bincount(cell, weights=gamma[:, j], minlength=size)
                     for j in range(k)]).reshape(k, n_units + 1, n_units)


def _m_step(counts: np.ndarray, transitions: np.ndarray, firsts: np.ndarray,
            pseudocount: float) -> ContextLayer:
    """The parameters that maximise the expected log-likelihood (with a
    pseudocount on every emission)."""
    counts = counts + pseudocount
    emission = counts / counts.sum(axis=2, keepdims=True)
    trans = transitions + 1e-6
    transmat = trans / trans.sum(axis=1, keepdims=True)
    start = (firsts + 1e-6) / (firsts + 1e-6).sum()
    return ContextLayer(-1, emission, transmat, start)


def _candidate(layer: ContextLayer, occupancy: np.ndarray, log_likelihood: float,
               events: UnitEvents) -> ContextCandidate:
    """The record of one EM iterate on ``events`` (``accepted`` False: the
    rule decides); ``occupancy``: the expected events of each context."""
    e = max(events.units.shape[0], 1)
    diag = np.diag(layer.transmat)
    dwell = tuple(float("inf") if d >= 1.0 else float(1.0 / (1.0 - d)) for d in diag)
    share = tuple(float(s) for s in occupancy / e)
    return ContextCandidate(layer.n_contexts, dwell, share, log_likelihood / e, False,
                            events.n_steps / e)


def _prefix(events: UnitEvents, n: int) -> UnitEvents:
    """The first ``n`` events, as the events of the walk's steps before the
    next one (all of them when there are ``n`` or fewer)."""
    if events.units.shape[0] <= n:
        return events
    n_steps = int(events.steps[n])
    return UnitEvents(events.units[:n], events.previous[:n], events.starts[:n],
                      events.steps[:n], n_steps,
                      None if events.step_starts is None else events.step_starts[:n_steps])


def _persistent(candidate: ContextCandidate, min_dwell: float, min_share: float,
                min_dwell_steps: float = 0.0) -> bool:
    return (min(candidate.dwell) >= min_dwell and min(candidate.share) >= min_share
            and min(candidate.dwell_steps) >= min_dwell_steps)


def fit_context_layer(events: UnitEvents, init: np.ndarray, n_contexts: int, n_units: int,
                      min_dwell: float = 0.0, min_share: float = 0.0,
                      min_iter: int = MIN_ITER, max_iter: int = MAX_ITER, tol: float = TOL,
                      pseudocount: float = 0.5, max_events: int | None = MAX_EM_EVENTS,
                      min_dwell_steps: float = 0.0) -> tuple[ContextLayer, ContextCandidate]:
    """EM for ``n_contexts`` contexts, started from the labels ``init`` of the
    events (int, shape (e,), values in ``[0, n_contexts)``, -1 for none).

    EM reads the first ``max_events`` events (None: all of them): a low
    level has an event every step or two, millions of them, and the
    contexts' tables need far fewer (:data:`MAX_EM_EVENTS`, a million, are
    36 times :data:`EVENTS_PER_CELL` in every cell of six contexts' 31 x 30
    tables).

    EM runs ``min_iter`` iterations, then on while an iteration gains at
    least ``tol`` nats per event (at most ``max_iter``). Past ``min_iter`` it
    keeps the latest *persistent* iterate (every context lasting
    ``min_dwell`` events, and ``min_dwell_steps`` steps, and holding
    ``min_share`` of the events), and stops when
    one stops being persistent: maximum likelihood alone can trade a lasting
    context for the level's short-range structure (a context of a few
    events), which is not what the layer is for. With no persistent iterate
    the last one is returned (:func:`select_contexts` then rejects it).

    Returns the layer (its ``level`` is -1: the caller sets it) and the
    candidate record (``accepted`` False: :func:`select_contexts` decides).
    """
    if max_events is not None:
        events = _prefix(events, max_events)
        init = init[: events.units.shape[0]]
    e, k = events.units.shape[0], n_contexts
    gamma = np.full((e, k), 1e-3)
    known = (init >= 0) & (init < k)
    gamma[np.flatnonzero(known), init[known]] = 1.0
    gamma /= gamma.sum(axis=1, keepdims=True)
    stay = 0.99 if k > 1 else 1.0
    transitions = np.full((k, k), (1.0 - stay) / max(k - 1, 1) * e)
    np.fill_diagonal(transitions, stay * e)
    firsts = gamma[events.starts].sum(axis=0)
    layer = _m_step(_initial_counts(events, gamma, n_units), transitions, firsts, pseudocount)
    del gamma  # the native E-step keeps no per-event posterior
    kept: tuple[ContextLayer, ContextCandidate] | None = None
    previous = -np.inf
    for iteration in range(1, (max(max_iter, min_iter) if k > 1 else 1) + 1):
        counts, transitions, firsts, occupancy, total = _native.context_expected_counts(
            *layer._chain(events))
        layer = _m_step(counts, transitions, firsts, pseudocount)
        candidate = _candidate(layer, occupancy, float(total), events)
        gain, previous = (float(total) - previous) / max(e, 1), float(total)
        if iteration < min_iter:
            continue
        if _persistent(candidate, min_dwell, min_share, min_dwell_steps):
            kept = (layer, candidate)
        elif kept is not None:
            break  # it stopped lasting: keep the last iterate that did
        if gain < tol:
            break
    return kept if kept is not None else (layer, candidate)


def supported_contexts(n_events: int, n_units: int) -> int:
    """The most contexts ``n_events`` events over ``n_units`` units support:
    :data:`EVENTS_PER_CELL` per cell of each context's ``(n_units + 1) x
    n_units`` table (at least 1)."""
    return max(1, n_events // (EVENTS_PER_CELL * (n_units + 1) * n_units))


def select_contexts(fit_k: Callable[[int], tuple[ContextLayer, ContextCandidate]],
                    max_contexts: int, min_dwell: float, min_share: float,
                    min_dwell_steps: float = 0.0) -> tuple[ContextLayer, ContextSelection]:
    """The persistence rule (module docstring): ``fit_k(K)`` for ``K = 1,
    2, ..., max_contexts`` until a candidate has a context that lasts fewer
    than ``min_dwell`` events (or ``min_dwell_steps`` steps) or holds less
    than ``min_share`` of them, or explains the events no better than ``K -
    1`` contexts (its training log-likelihood is not higher: contexts with
    the same emissions, whose stays are those of EM's start, not of the
    data); the last accepted candidate is kept."""
    best, cand = fit_k(1)
    candidates = [replace(cand, accepted=True)]
    reason = f"1 context: {max_contexts} allowed"
    for k in range(2, max_contexts + 1):
        layer, cand = fit_k(k)
        # contexts the data cannot tell apart (no likelihood gained over one
        # context fewer) keep EM's sticky start: their "dwell" is the prior's
        apart = cand.log_likelihood > candidates[-1].log_likelihood
        ok = apart and _persistent(cand, min_dwell, min_share, min_dwell_steps)
        candidates.append(replace(cand, accepted=ok))
        if not ok:
            why = (_why_not(cand, min_dwell, min_share, min_dwell_steps) if apart else
                   f"{k} contexts explain the events no better than {k - 1} (the data "
                   f"cannot tell them apart)")
            reason = f"{k - 1} context(s){_least_lasting(candidates[-2])}: {why}"
            break
        best = layer
        reason = f"{k} contexts: every one lasts >= {min_dwell:g} events (the most allowed)"
    return best, ContextSelection(best.n_contexts, "persistence", tuple(candidates), reason)


def _least_lasting(cand: ContextCandidate) -> str:
    """How long the kept candidate's least persistent context lasts (nothing
    for one context): a split that lasts barely ``min_dwell`` events is the
    one to doubt (the results page of the documentation, "Short walks can
    over-split")."""
    if cand.n_contexts < 2:
        return ""
    return f", the least lasting {min(cand.dwell):.0f} events"


def _why_not(cand: ContextCandidate, min_dwell: float, min_share: float,
             min_dwell_steps: float) -> str:
    """Why a candidate is not persistent (:func:`_persistent` is False)."""
    k, short, rare = cand.n_contexts, min(cand.dwell), min(cand.share)
    if short < min_dwell:
        return f"a context of {k} lasts {short:.0f} events (< {min_dwell:g})"
    if min(cand.dwell_steps) < min_dwell_steps:
        return (f"a context of {k} lasts {min(cand.dwell_steps):.0f} steps "
                f"(< {min_dwell_steps:.0f})")
    return f"a context of {k} holds {rare:.1%} of the events (< {min_share:.0%})"
