"""The contexts stage: a sticky hidden context filtered over one level's events.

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
  M-step's counts, in the Rust core) from several starts, the top level's
  units and random persistent blocks, the start with the highest training
  likelihood kept (:func:`~.selection.best_start`); EM reads the first 80%
  of its window of events and the rest are held out;
* the context reported at a step is the most probable one given the events
  up to that step (forward filtering), so the layer is causal as the levels
  are.

The number of contexts. A context is something that *persists*.
:func:`select_contexts` takes ``K = 1, 2, ...`` in turn and keeps the
largest ``K`` before the first that explains the held-out events no better
than ``K - 1`` (a split of EM's own events, or contexts the events cannot
tell apart), or has a context lasting fewer than ``min_dwell`` events on
average (mean dwell ``1 / (1 - transmat[k, k])``) or holding less than
``min_share`` of them, or whose least lasting context lasts less than
:data:`~.selection.MIN_STAY_RATIO` of the least lasting of the ``K - 1``
kept: a split of the level's own short-range structure, at a scale that is
not the contexts' own. The last rule is relative, so it holds for contexts
of 40 steps and of 16,000. A source without hidden context gets ``K = 1``.
The record of every candidate is kept (:class:`ContextCandidate`), with
each context's mean stay in events and in steps (``dwell_steps``, which can
be compared between levels) and the held-out log-likelihood.

How many contexts a level's events can tell apart: each context has a table of
``(n_units + 1) x n_units`` transition probabilities, and
:func:`supported_contexts` counts how many such tables the events fill with
:data:`~context_discovery.learning.contexts.selection.EVENTS_PER_CELL` events
per cell (the same five per cell as the depth rule of the levels). The
hierarchy lets a higher level's layer compete with the lowest one's only when
its events support every ``K`` it may report (with fewer, EM finds splits of
noise that still persist); the rule does not bound the lowest level's ``K``
(that loses short walks: 300k steps of the paper's world support one context
by it, yet hold two).

The stage in three parts: :mod:`.layer` (the fitted layer, its events and
its causal filter), :mod:`.em` (EM for a given number of contexts) and
:mod:`.selection` (how many contexts, on which level, and the constants of
that choice).
"""

from .em import (
    MAX_EM_EVENTS,
    MAX_EM_EVENTS_LOW,
    MAX_ITER,
    MIN_ITER,
    TOL,
    ContextCandidate,
    fit_context_layer,
)
from .layer import ContextLayer, UnitEvents, count_unit_events, unit_events
from .selection import (
    EVENTS_PER_CELL,
    ContextSelection,
    select_contexts,
    supported_contexts,
)

__all__ = [
    "ContextCandidate",
    "ContextLayer",
    "ContextSelection",
    "UnitEvents",
    "fit_context_layer",
    "select_contexts",
    "supported_contexts",
    "count_unit_events",
    "unit_events",
    "EVENTS_PER_CELL",
    "MAX_EM_EVENTS",
    "MAX_EM_EVENTS_LOW",
    "MIN_ITER",
    "MAX_ITER",
    "TOL",
]
