"""EM for a given number of contexts (Baum-Welch; the E-step in the Rust
core), and the record of what it found (:class:`ContextCandidate`): each
context's mean stay and share of the events, the training log-likelihood."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ... import _native
from .layer import ContextLayer, UnitEvents

__all__ = ["ContextCandidate", "fit_context_layer", "held_out_log_likelihood", "persistent",
           "split_events", "MIN_ITER", "MAX_ITER", "TOL",
           "MAX_EM_EVENTS", "MAX_EM_EVENTS_LOW"]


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
    held_out_log_likelihood : float
        Log-likelihood per event of the held-out events (those after EM's,
        :func:`held_out_log_likelihood`); ``nan`` when none was scored, and
        in model files written before it was recorded.
    """

    n_contexts: int
    dwell: tuple[float, ...]
    share: tuple[float, ...]
    log_likelihood: float
    accepted: bool
    steps_per_event: float = math.nan
    held_out_log_likelihood: float = math.nan

    @property
    def dwell_steps(self) -> tuple[float, ...]:
        """Mean steps per stay in each context: ``dwell`` in steps of the
        walk, comparable between levels (their events are not)."""
        return tuple(d * self.steps_per_event for d in self.dwell)


#: EM iterations of the context layer: at least ``MIN_ITER``, at most
#: ``MAX_ITER``, and it stops when an iteration gains less than ``TOL`` nats
#: per event (:func:`fit_context_layer`).
MIN_ITER = 16
MAX_ITER = 64
TOL = 1e-6
#: The most events EM reads (:func:`fit_context_layer`).
MAX_EM_EVENTS = 1_000_000
#: The most events EM reads on a level below the hierarchy's reference level
#: (an event every step or two: its contexts' tables fill from fewer of them).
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


def _first_layer(events: UnitEvents, init: np.ndarray, k: int, n_units: int,
                 pseudocount: float) -> ContextLayer:
    """The M-step of the labels ``init`` (nearly hard, -1 none) with a sticky
    prior (a stay of 0.99): EM's first parameters."""
    e = events.units.shape[0]
    gamma = np.full((e, k), 1e-3)
    known = (init >= 0) & (init < k)
    gamma[np.flatnonzero(known), init[known]] = 1.0
    gamma /= gamma.sum(axis=1, keepdims=True)
    stay = 0.99 if k > 1 else 1.0
    transitions = np.full((k, k), (1.0 - stay) / max(k - 1, 1) * e)
    np.fill_diagonal(transitions, stay * e)
    firsts = gamma[events.starts].sum(axis=0)
    return _m_step(_initial_counts(events, gamma, n_units), transitions, firsts, pseudocount)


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


def split_events(events: UnitEvents, n: int) -> tuple[UnitEvents, UnitEvents]:
    """The first ``n`` events (as ``_prefix`` gives them) and the rest, the
    rest's first event an episode start (the filter starts afresh there)."""
    head = _prefix(events, n)
    a = head.units.shape[0]
    starts = events.starts[a:].copy()
    if starts.size:
        starts[0] = True
    tail = UnitEvents(events.units[a:], events.previous[a:], starts, events.steps[a:],
                      events.n_steps, None)
    return head, tail


def held_out_log_likelihood(layer: ContextLayer, events: UnitEvents) -> float:
    """Log-likelihood per event of ``events`` under ``layer`` (the forward
    filter's one-step predictions; ``nan`` for no event)."""
    if events.units.shape[0] == 0:
        return math.nan
    *_, total = _native.context_expected_counts(*layer._chain(events))
    return float(total) / events.units.shape[0]


def persistent(candidate: ContextCandidate, min_dwell: float, min_share: float,
               min_dwell_steps: float = 0.0) -> bool:
    """Whether every context of ``candidate`` lasts ``min_dwell`` events and
    ``min_dwell_steps`` steps and holds ``min_share`` of the events."""
    return (min(candidate.dwell) >= min_dwell and min(candidate.share) >= min_share
            and min(candidate.dwell_steps) >= min_dwell_steps)


def fit_context_layer(events: UnitEvents, init: np.ndarray | None, n_contexts: int,
                      n_units: int, min_dwell: float = 0.0, min_share: float = 0.0,
                      min_iter: int = MIN_ITER, max_iter: int = MAX_ITER, tol: float = TOL,
                      pseudocount: float = 0.5, max_events: int | None = MAX_EM_EVENTS,
                      min_dwell_steps: float = 0.0, start: ContextLayer | None = None
                      ) -> tuple[ContextLayer, ContextCandidate]:
    """EM for ``n_contexts`` contexts, started from the labels ``init`` of the
    events (int, shape (e,), values in ``[0, n_contexts)``, -1 for none), or
    continued from the parameters ``start`` (then ``init`` is not read).

    EM reads the first ``max_events`` events (None: all of them): a low
    level has an event every step or two, millions of them, and the
    contexts' tables need far fewer (:data:`MAX_EM_EVENTS`, a million, are
    36 times
    :data:`~context_discovery.learning.contexts.selection.EVENTS_PER_CELL`
    in every cell of six contexts' 31 x 30 tables).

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
    e, k = events.units.shape[0], n_contexts
    if start is not None:
        layer = start
    else:
        if init is None:
            raise ValueError("fit_context_layer needs init or start")
        layer = _first_layer(events, init[:e], k, n_units, pseudocount)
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
        if persistent(candidate, min_dwell, min_share, min_dwell_steps):
            kept = (layer, candidate)
        elif kept is not None:
            break  # it stopped lasting: keep the last iterate that did
        if gain < tol:
            break
    return kept if kept is not None else (layer, candidate)
