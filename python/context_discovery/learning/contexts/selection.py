"""How many contexts, on which level: the persistence rule for one level
(:func:`select_contexts`) and the policy across the levels a layer may read
(:func:`fit_contexts`), with every constant of that choice."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from ...errors import InvalidParameterError
from ...validation import check_choice, check_int, thread_count
from ..levels import Level
from .em import (
    MAX_EM_EVENTS,
    MAX_EM_EVENTS_LOW,
    MAX_ITER,
    MIN_ITER,
    ContextCandidate,
    fit_context_layer,
    held_out_log_likelihood,
    split_events,
)
from .layer import ContextLayer, UnitEvents, count_unit_events, unit_events

__all__ = ["ContextSelection", "ContextSettings", "EVENTS_PER_CELL", "DEFAULT_CONTEXT_LEVEL",
           "AUTO_CONTEXT_LEVELS", "HELD_OUT_SHARE", "MIN_SHARE", "MIN_STAY_RATIO",
           "RANDOM_START_BLOCKS",
           "best_start", "context_levels", "fit_contexts", "random_blocks", "reference_level",
           "select_contexts", "supported_contexts"]

#: The level the context layer reads with ``context_level=None`` (one layer);
#: ``context_level="auto"`` tries it too, and a level below it reads at most
#: :data:`~context_discovery.learning.contexts.em.MAX_EM_EVENTS_LOW` events.
DEFAULT_CONTEXT_LEVEL = 3

#: The levels the default ``context_level="auto"`` tries (those below the top
#: level): the observations' own level, whose events follow contexts of any
#: length, and two above it, whose events span more time (rarer cues).
AUTO_CONTEXT_LEVELS: tuple[int, ...] = (0, 3, 5)

#: The least share of the events a context must hold ("auto" contexts).
MIN_SHARE = 0.02

#: A context split off by ``K`` contexts must last on average at least this
#: share of the least lasting context of the ``K - 1`` kept before it: the
#: persistence rule relative to the contexts' own stays (a split of a level's
#: short-range structure lasts a tenth of the contexts it splits or less,
#: a context of the world about as long as the others; see
#: :func:`select_contexts`).
MIN_STAY_RATIO = 1 / 3

#: EM is started from the top level clustered into ``K`` units and from
#: random persistent assignments, one random context per block of this many
#: events of the level (one start each, seeded by ``K`` and the block); the
#: start with the highest training log-likelihood is kept.
RANDOM_START_BLOCKS: tuple[int, ...] = (200,)


#: The share of the events EM may read that it does not: held out to compare
#: ``K`` contexts with ``K - 1`` (:func:`best_start`).
HELD_OUT_SHARE = 0.2

#: The fewest events per cell of the contexts' transition tables for ``K``
#: contexts to be fitted (:func:`supported_contexts`).
EVENTS_PER_CELL = 5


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


def supported_contexts(n_events: int, n_units: int) -> int:
    """The most contexts ``n_events`` events over ``n_units`` units support:
    :data:`EVENTS_PER_CELL` per cell of each context's ``(n_units + 1) x
    n_units`` table (at least 1)."""
    return max(1, n_events // (EVENTS_PER_CELL * (n_units + 1) * n_units))


def select_contexts(fit_k: Callable[[int], tuple[ContextLayer, ContextCandidate]],
                    max_contexts: int, min_dwell: float, min_share: float,
                    min_ratio: float = MIN_STAY_RATIO) -> tuple[ContextLayer, ContextSelection]:
    """The persistence rule: ``fit_k(K)`` for ``K = 1, 2, ..., max_contexts``
    until a candidate fails, the last accepted one kept. A candidate of ``K``
    contexts fails when

    * it explains the held-out events no better than ``K - 1`` contexts
      (:func:`best_start`; the training events when none is held out): a
      split of EM's own events, or contexts with the same emissions whose
      stays are those of EM's start, not of the data;
    * a context lasts fewer than ``min_dwell`` events on average, or holds
      less than ``min_share`` of them;
    * its least lasting context lasts less than ``min_ratio`` times the least
      lasting context of the ``K - 1`` kept (for ``K >= 3``): a split of the
      level's short-range structure, whose scale is not the contexts' own.
      The rule is relative, so it holds for contexts of 40 steps (a room of
      the four-room map) and of 16,000 (a room of the paper's world).
    """
    best, cand = fit_k(1)
    candidates = [replace(cand, accepted=True)]
    reason = f"1 context: {max_contexts} allowed"
    for k in range(2, max_contexts + 1):
        layer, cand = fit_k(k)
        previous = candidates[-1]
        why = _why_not(cand, previous, min_dwell, min_share, min_ratio)
        candidates.append(replace(cand, accepted=why is None))
        if why is not None:
            reason = f"{k - 1} context(s){_least_lasting(previous)}: {why}"
            break
        best = layer
        reason = (f"{k} contexts: every one lasts >= {min_dwell:g} events and its stays "
                  f"compare (the most allowed)")
    return best, ContextSelection(best.n_contexts, "persistence", tuple(candidates), reason)


def _why_not(cand: ContextCandidate, previous: ContextCandidate, min_dwell: float,
             min_share: float, min_ratio: float) -> str | None:
    """Why ``cand`` (K contexts) is not kept after ``previous`` (K - 1), or
    None when it is."""
    k, short = cand.n_contexts, min(cand.dwell)
    held_out = not (math.isnan(cand.held_out_log_likelihood)
                    or math.isnan(previous.held_out_log_likelihood))
    gain = (cand.held_out_log_likelihood - previous.held_out_log_likelihood if held_out
            else cand.log_likelihood - previous.log_likelihood)
    if not gain > 0:
        return (f"{k} contexts explain the {'held-out ' if held_out else ''}events no "
                f"better than {k - 1}")
    if short < min_dwell:
        return f"a context of {k} lasts {short:.0f} events (< {min_dwell:g})"
    if min(cand.share) < min_share:
        return f"a context of {k} holds {min(cand.share):.1%} of the events (< {min_share:.0%})"
    before = min(previous.dwell)
    if k >= 3 and short < min_ratio * before:
        return (f"a context of {k} lasts {short:.0f} events, under {min_ratio:.2f} of the "
                f"{before:.0f} of the least lasting of {k - 1}")
    return None


def _least_lasting(cand: ContextCandidate) -> str:
    """How long the kept candidate's least persistent context lasts (nothing
    for one context): a split that lasts barely ``min_dwell`` events is the
    one to doubt (the results page of the documentation, "Short walks can
    over-split")."""
    if cand.n_contexts < 2:
        return ""
    return f", the least lasting {min(cand.dwell):.0f} events"


# ------------------------------------------------------- across the levels
def reference_level(n_levels: int) -> int:
    """The context layer's reference level: :data:`DEFAULT_CONTEXT_LEVEL`,
    or the level below the top in a schedule too short for it."""
    return max(min(DEFAULT_CONTEXT_LEVEL, n_levels - 2), 0)


def context_levels(context_level: object, n_levels: int) -> tuple[int, ...]:
    """The levels a layer is fitted on for the estimator's ``context_level``
    in a hierarchy of ``n_levels`` levels: ``None`` the reference level,
    ``"auto"`` those of :data:`AUTO_CONTEXT_LEVELS` below the top and the
    reference level, an int that level (negative: from the top).

    Raises
    ------
    InvalidParameterError, InvalidTypeError
        For a value that names no level.
    """
    default = reference_level(n_levels)
    if context_level is None:
        return (default,)
    if isinstance(context_level, str):
        check_choice("context_level", context_level, ("auto",))
        # the levels below the top (the top level starts the layer) and the
        # reference level (the one below the top in a short schedule)
        return tuple(sorted({lv for lv in AUTO_CONTEXT_LEVELS if lv < n_levels - 1}
                            | {default}))
    level = check_int("context_level", context_level, -n_levels, n_levels - 1)
    return (level % n_levels,)


@dataclass(frozen=True)
class ContextSettings:
    """The checked parameters of the contexts stage (the estimator's).

    Attributes
    ----------
    n_contexts : int or None
        A fixed number of contexts, or None to choose it ("auto").
    max_contexts : int
        The most contexts "auto" tries.
    levels : tuple of int
        The levels a layer is fitted on (:func:`context_levels`).
    min_dwell : float
        Events of its level a context must last on average (the persistence
        rule, :func:`select_contexts`).
    n_jobs : int, default 1
        Threads for the EM starts of one number of contexts (the estimator's
        ``n_jobs``, as :func:`~context_discovery.validation.check_n_jobs`
        takes it); the layers are the same whatever it is.
    """

    n_contexts: int | None
    max_contexts: int
    levels: tuple[int, ...]
    min_dwell: float
    n_jobs: int = 1

    def __post_init__(self) -> None:
        if not self.levels:
            raise InvalidParameterError("a context layer needs at least one level to read")


#: ``rows_of(levels, chosen)``: rows ``chosen`` of the units of ``levels``
#: over the training walk, shape (len(chosen), n_steps).
RowsOf = Callable[[Sequence[Level], list[int]], np.ndarray]


def random_blocks(n_events: int, n_contexts: int, block: int) -> np.ndarray:
    """A random persistent start: one context in ``[0, n_contexts)`` per
    block of ``block`` events (int64, shape (n_events,)), the same for the
    same arguments (seeded by ``block`` and ``n_contexts``)."""
    rng = np.random.default_rng((block, n_contexts))
    return np.repeat(rng.integers(0, n_contexts, -(-n_events // block)), block)[:n_events]


def best_start(events: UnitEvents, n_contexts: int, n_units: int, max_events: int | None,
               top_start: Callable[[], np.ndarray], n_jobs: int = 1
               ) -> tuple[ContextLayer, ContextCandidate]:
    """EM for ``n_contexts`` contexts from every start (``top_start()``, the
    top level's units at the events, and :func:`random_blocks` of each of
    :data:`RANDOM_START_BLOCKS`): each start runs ``MIN_ITER`` iterations of
    EM, and the one with the highest training log-likelihood (the first on a
    tie) runs on to convergence (at most ``MAX_ITER`` in all). One context:
    one start.

    Of the first ``max_events`` events (None: all), EM reads the first
    ``1 - HELD_OUT_SHARE`` and the rest are held out: the candidate records
    their log-likelihood, on which :func:`select_contexts` compares ``K``
    with ``K - 1`` (a split that only fits EM's own events does not
    generalise). The starts run on ``n_jobs`` threads (the E-steps release
    the interpreter; the same layer whatever ``n_jobs``)."""
    n = events.units.shape[0] if max_events is None else min(events.units.shape[0],
                                                             max_events)
    n_fit = max(1, n - int(n * HELD_OUT_SHARE))
    head, tail = split_events(events, n_fit)
    tail = split_events(tail, n - n_fit)[0]
    if n_contexts == 1:
        layer, candidate = fit_context_layer(head, np.zeros(n_fit, dtype=np.int64), 1, n_units,
                                             max_events=None)
    else:
        # every start runs MIN_ITER iterations; the most likely goes on to
        # convergence (the starts part early or meet in the same optimum)
        starts = [top_start()[:n_fit],
                  *(random_blocks(n_fit, n_contexts, b) for b in RANDOM_START_BLOCKS)]
        def fit_start(init: np.ndarray) -> tuple[ContextLayer, ContextCandidate]:
            return fit_context_layer(head, init, n_contexts, n_units, max_events=None,
                                     max_iter=MIN_ITER)

        threads = min(thread_count(n_jobs), len(starts))
        if threads == 1:
            fits = [fit_start(init) for init in starts]
        else:
            with ThreadPoolExecutor(max_workers=threads) as pool:
                fits = list(pool.map(fit_start, starts))  # in start order: ties keep the first
        first, _ = max(fits, key=lambda fit: fit[1].log_likelihood)
        layer, candidate = fit_context_layer(head, None, n_contexts, n_units, max_events=None,
                                             min_iter=1, max_iter=MAX_ITER - MIN_ITER,
                                             start=first)
    return layer, replace(candidate,
                          held_out_log_likelihood=held_out_log_likelihood(layer, tail))


def fit_contexts(settings: ContextSettings, levels: Sequence[Level],
                 starts: np.ndarray | None, rows_of: RowsOf,
                 top_level: Callable[[int], Level]) -> tuple[ContextLayer, ContextSelection]:
    """The context layer of a fitted hierarchy: one layer per level of
    ``settings.levels``, its number of contexts chosen by
    :func:`select_contexts` and each ``K`` fitted from several starts
    (:func:`best_start`); the layer with the most contexts is kept (on a tie
    the one whose least lasting context lasts the most steps).

    Parameters
    ----------
    settings : ContextSettings
    levels : sequence of Level
        The fitted levels, bottom first.
    starts : ndarray of bool, shape (n_steps,), or None
        The training walk's episode starts.
    rows_of : callable(levels, chosen) -> ndarray
        Rows ``chosen`` of the units of ``levels`` over the training walk,
        shape (len(chosen), n_steps).
    top_level : callable(k) -> Level
        The top level re-clustered into ``k`` units (called once per ``k``).
    """
    fixed, tried_levels = settings.n_contexts, settings.levels
    n_levels = len(levels)
    lower, top = list(levels[:-1]), levels[-1]
    # the events of every level tried and the fitted top level's units
    reference = reference_level(n_levels)
    rows = rows_of(levels, [*tried_levels, n_levels - 1])
    recluster = functools.cache(top_level)

    n_units = [levels[level].n_units for level in tried_levels]
    # a level below the reference has an event every step or two: EM
    # reads fewer of them
    caps = [MAX_EM_EVENTS_LOW if level < reference else MAX_EM_EVENTS for level in tried_levels]
    # EM reads a level's first cap events, held-out ones among them, and the
    # one after them marks where they end: the events past it are not made
    events = [unit_events(rows[j], starts, n_units[j], max_events=caps[j] + 1)
              for j in range(len(tried_levels))]
    # every event was kept unless the cap was reached: only then count the rest
    n_events = [e.units.shape[0] if e.units.shape[0] <= cap else count_unit_events(row, starts)
                for e, cap, row in zip(events, caps, rows[:len(tried_levels)], strict=True)]

    @functools.cache
    def top_inits(k: int) -> list[np.ndarray]:
        """The top level's units with ``k`` clusters at each level's events
        (kept: as long as the events; the walk-long row is made once per
        ``k`` for every level tried, and not kept)."""
        row = (rows[len(tried_levels)] if k == top.n_units else
               rows_of([*lower, recluster(k)], [-1])[0])
        return [row[e.steps].astype(np.int64) for e in events]
    supported = [supported_contexts(e, v) for e, v in zip(n_events, n_units, strict=True)]

    def fit_at(j: int) -> tuple[ContextLayer, ContextSelection]:
        level, ev, v, cap = tried_levels[j], events[j], n_units[j], caps[j]

        def fit_k(k: int) -> tuple[ContextLayer, ContextCandidate]:
            layer, candidate = best_start(ev, k, v, cap, lambda: top_inits(k)[j],
                                          settings.n_jobs)
            return replace(layer, level=level), candidate

        if fixed is None:
            return select_contexts(fit_k, int(settings.max_contexts),
                                   float(settings.min_dwell), MIN_SHARE)
        layer, candidate = fit_k(fixed)
        return layer, ContextSelection(fixed, "given", (candidate,),
                                       f"{fixed} context(s): n_contexts={fixed} given")

    # a level above the reference competes only when its events support
    # every number of contexts the layer may report (fewer: its splits are
    # noise); the levels up to the reference are always fitted (bounding
    # their K loses short walks; the lower ones have the more events)
    needed = int(settings.max_contexts) if fixed is None else fixed
    fits = {j: fit_at(j) for j, level in enumerate(tried_levels)
            if j == 0 or level <= reference or supported[j] >= needed}
    # the most contexts; on a tie the contexts that last longest (in
    # steps: a split of a level's short-range structure lasts less)
    best = max(fits, key=lambda j: (fits[j][1].n_contexts,
                                    min(fits[j][1].chosen.dwell_steps), j))
    layer, selection = fits[best]
    if len(tried_levels) > 1:
        tried = ", ".join(
            f"level {lv}: {fits[j][1].n_contexts} context(s)" if j in fits else
            f"level {lv}: not tried ({n_events[j]:,} events support "
            f"{supported[j]} of {needed} contexts)"
            for j, lv in enumerate(tried_levels))
        selection = replace(selection, reason=(
            f"level {tried_levels[best]} ({tried}; the most contexts, on a tie the longest "
            f"lasting): {selection.reason}"))
    return layer, selection
