"""How many contexts, on which level: the persistence rule for one level
(:func:`select_contexts`) and the policy across the levels a layer may read
(:func:`fit_contexts`), with every constant of that choice."""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...errors import InvalidParameterError
from ...validation import check_choice, check_int
from ..levels import Level
from .em import MAX_EM_EVENTS, MAX_EM_EVENTS_LOW, ContextCandidate, fit_context_layer, persistent
from .layer import ContextLayer, unit_events

__all__ = ["ContextSelection", "ContextSettings", "EVENTS_PER_CELL", "DEFAULT_CONTEXT_LEVEL",
           "AUTO_CONTEXT_LEVELS", "MIN_SHARE", "context_levels", "fit_contexts",
           "reference_level", "select_contexts", "supported_contexts"]

#: The level the context layer reads with ``context_level=None`` (one layer),
#: and the reference level of ``context_level="auto"``: a layer below it is
#: held to ``min_dwell`` of its events in steps.
DEFAULT_CONTEXT_LEVEL = 3

#: The levels the default ``context_level="auto"`` tries (those below the top
#: level): the observations' own level, whose events follow contexts of any
#: length, and two above it, whose events span more time (rarer cues).
AUTO_CONTEXT_LEVELS: tuple[int, ...] = (0, 3, 5)

#: The least share of the events a context must hold ("auto" contexts).
MIN_SHARE = 0.02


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
        ok = apart and persistent(cand, min_dwell, min_share, min_dwell_steps)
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
        Events a context must last on average (the persistence rule).
    """

    n_contexts: int | None
    max_contexts: int
    levels: tuple[int, ...]
    min_dwell: float

    def __post_init__(self) -> None:
        if not self.levels:
            raise InvalidParameterError("a context layer needs at least one level to read")


#: ``rows_of(levels, chosen)``: rows ``chosen`` of the units of ``levels``
#: over the training walk, shape (len(chosen), n_steps).
RowsOf = Callable[[Sequence[Level], list[int]], np.ndarray]


def fit_contexts(settings: ContextSettings, levels: Sequence[Level],
                 starts: np.ndarray | None, rows_of: RowsOf,
                 top_level: Callable[[int], Level]) -> tuple[ContextLayer, ContextSelection]:
    """The context layer of a fitted hierarchy: one layer per level of
    ``settings.levels``, each started from the top level clustered into as
    many units as contexts, the one with the most contexts kept (on a tie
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
    # the events of every level tried, of the reference level and the
    # fitted top level's units
    reference = reference_level(n_levels)
    extra = [] if reference in tried_levels else [reference]
    rows = rows_of(levels, [*tried_levels, n_levels - 1, *extra])
    recluster = functools.cache(top_level)

    n_units = [levels[level].n_units for level in tried_levels]
    events = [unit_events(rows[j], starts, n_units[j]) for j in range(len(tried_levels))]
    # a layer below the reference level: its contexts must last, in steps,
    # as long as min_dwell of the reference level's events (a low level's
    # events are a step or two: min_dwell of them is short-range structure)
    min_steps = 0.0
    if any(level < reference for level in tried_levels):
        changes = (events[tried_levels.index(reference)].units.size
                   if reference in tried_levels else
                   unit_events(rows[-1], starts, levels[reference].n_units).units.size)
        min_steps = float(settings.min_dwell) * rows.shape[1] / max(changes, 1)

    @functools.cache
    def top_inits(k: int) -> list[np.ndarray]:
        """The top level's units with ``k`` clusters at each level's events
        (kept: as long as the events; the walk-long row is made once per
        ``k`` for every level tried, and not kept)."""
        row = (rows[len(tried_levels)] if k == top.n_units else
               rows_of([*lower, recluster(k)], [-1])[0])
        return [row[e.steps].astype(np.int64) for e in events]
    supported = [supported_contexts(e.units.shape[0], v)
                 for e, v in zip(events, n_units, strict=True)]

    def fit_at(j: int) -> tuple[ContextLayer, ContextSelection]:
        level, ev, v = tried_levels[j], events[j], n_units[j]

        def fit_k(k: int) -> tuple[ContextLayer, Any]:
            init = (np.zeros(ev.units.shape[0], dtype=np.int64) if k == 1
                    else top_inits(k)[j])
            layer, candidate = fit_context_layer(ev, init, k, v, float(settings.min_dwell),
                                                 MIN_SHARE, max_events=cap,
                                                 min_dwell_steps=steps)
            return replace(layer, level=level), candidate

        # a level below the reference: held to min_steps, and EM on fewer
        # of its events (they are a step or two each)
        low = level < reference
        steps = min_steps if low else 0.0
        cap = MAX_EM_EVENTS_LOW if low else MAX_EM_EVENTS
        if fixed is None:
            return select_contexts(fit_k, int(settings.max_contexts),
                                   float(settings.min_dwell), MIN_SHARE, steps)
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
            f"level {lv}: not tried ({events[j].units.shape[0]:,} events support "
            f"{supported[j]} of {needed} contexts)"
            for j, lv in enumerate(tried_levels))
        selection = replace(selection, reason=(
            f"level {tried_levels[best]} ({tried}; the most contexts, on a tie the longest "
            f"lasting): {selection.reason}"))
    return layer, selection
