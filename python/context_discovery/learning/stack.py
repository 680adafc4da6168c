"""The levels stage: a stack of levels fitted from level 0 up, restarted
several times, the restart with the cleanest top-level cut kept.

Each level turns a sequence of symbols into a sequence of *units* (the
paper's meta-observations); :mod:`context_discovery.learning.levels` fits one
level:

1. the level's *nodes* are the unique transitions ``a -> b`` between
   consecutive symbols of its sequence; an *event* is one occurrence of a
   node (one per step of the sequence);
2. the node -> next-node counts form a sparse matrix ``C``;
3. the nodes are embedded spectrally (:func:`context_discovery.spectral.embed`)
   and clustered (:func:`context_discovery.spectral.cluster`); a node's
   cluster is its *unit*;
4. the next level's sequence is each event's unit, with repeats collapsed
   into one event when ``collapse_repeats`` is true, so that each level spans
   a longer stretch of time.

Time. Every element of a level's sequence carries the step at which it became
known. At level 0 the element is the observation ``x_t`` (time ``t``); the node
``x_{t-1} -> x_t`` is known at ``t``; a collapsed run keeps the time of its first
element. The *unit active at step t* at a level is the cluster of that level's
latest node known at or before ``t`` (-1 before the level's first node of the
episode), so the stack's transform (:func:`stack_units`, the estimator's
``transform``) is causal: the units at ``t`` depend on ``x_0 .. x_t`` only.

Rare nodes. Nodes seen fewer than ``min_count`` times are left out of the
embedding (their few counts make their eigenvector entries noise) and get the
unit of their strongest neighbour: the embedded node they are linked to by
the most counts in ``C + C^T``, propagated until every node has a unit (a
node with no path to an embedded one gets the largest unit). The
top level is embedded without this threshold (``min_count`` applies to all
levels but the last), because it has few events and its rare nodes are the
type-specific ones.

This module stacks the levels: each level's units become the next level's symbols, up to the
schedule's length or until the *depth rule* stops (a level above the first is
fitted only on a sequence of at least ``min_events`` events; the first
shorter one becomes the top level). Each restart runs the whole stack with
its own seeds; the one kept has the smallest normalised cut
(:func:`~context_discovery.learning.levels.normalized_cut`) of its top level
on the training data (no labels used). :func:`stack_units` is the stack's
transform: every chosen level's unit at every step, in one native pass.

The estimator (:class:`~context_discovery.learning.hierarchy.HierarchicalTransitionModel`)
hands its checked parameters over as one :class:`StackSettings`
(:func:`~context_discovery.learning.parameters.stack_settings`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .. import _native
from ..errors import FitError
from ..memory import check_memory
from ..validation import thread_count
from . import spectral
from .counting import Episodes
from .levels import (
    Level,
    LevelData,
    LevelSequence,
    LevelSettings,
    fit_level,
    level_data,
    level_sequence_of,
    normalized_cut,
    units_dtype,
)

__all__ = ["DEFAULT_MIN_EVENTS", "StackSettings", "FittedStack", "fit_stack", "stack_units",
           "depth_reason"]

#: The fewest events a level above the first is fitted on (``min_events``):
#: about five per cell of a 30-cluster level's transition table (chosen on
#: the suite's development worlds at 100k-1M training steps).
DEFAULT_MIN_EVENTS = 5000

#: Bytes of a level's spectral embedding per node and dimension: the
#: eigensolver's output, the embedded nodes' rows and the level's copy.
_EMBEDDING_BYTES = 3 * 8

#: ``tick(done)`` after each fitted level of one restart.
Tick = Callable[[int], None]


@dataclass(frozen=True)
class StackSettings:
    """The checked parameters of the levels stage (the estimator's).

    Attributes
    ----------
    schedule : tuple of int
        Clusters per level (the most levels).
    components : list of int or None
        Embedding dimensions per level (None: as many as clusters).
    embedding, clustering, weighting : str
    collapse : bool
    min_count, n_init, n_restarts : int
    min_events : int or None
        The depth rule (None: always the whole schedule).
    n_jobs : int
        Threads for the restarts (1: one after the other; negative: counted
        from the number of cores, ``-1`` all of them).
    """

    schedule: tuple[int, ...]
    components: list[int | None]
    embedding: spectral.Variant
    clustering: spectral.Method
    weighting: str
    collapse: bool
    min_count: int
    n_init: int
    n_restarts: int
    min_events: int | None
    n_jobs: int = 1

    def level(self, k: int, n_components: int | None, min_count: int,
              seed: int) -> LevelSettings:
        """The settings of one level of ``k`` clusters."""
        return LevelSettings(n_clusters=k, n_components=n_components,
                             embedding=self.embedding, clustering=self.clustering,
                             weighting=self.weighting, min_count=min_count,
                             n_init=self.n_init, seed=seed)

    def too_few_events(self, level: int, n_events: int) -> bool:
        """Whether the sequence of ``level`` (not the first, not the
        schedule's top) is too short for a level of its own (``min_events``)."""
        return (self.min_events is not None and 0 < level < len(self.schedule) - 1
                and n_events < self.min_events)


@dataclass(frozen=True)
class FittedStack:
    """The restart kept, and what the later stages need of it.

    Attributes
    ----------
    levels : list of Level
        The kept restart's levels, bottom first.
    top_data : LevelData
        The data its top level was fitted on (the context stage re-clusters
        it into as many units as contexts).
    scores : ndarray of float64, shape (n_restarts,)
        Each restart's top-level normalised cut (lower is better).
    seeds : ndarray of int, shape (n_restarts, len(schedule))
        Every restart's per-level seeds.
    """

    levels: list[Level]
    top_data: LevelData
    scores: np.ndarray
    seeds: np.ndarray

    @property
    def best(self) -> int:
        """The restart kept: the first with the smallest score."""
        return int(np.argmin(self.scores))

    @property
    def top_seed(self) -> int:
        """The kept restart's seed of the schedule's top entry."""
        return int(self.seeds[self.best][-1])


def fit_stack(data0: LevelData, lift0: Callable[[np.ndarray], LevelSequence],
              settings: StackSettings, seeds: np.ndarray,
              progress: Callable[[int, int], None] | None = None) -> FittedStack:
    """Fit ``settings.n_restarts`` stacks of levels and keep the one whose
    top level is the cleanest cut (strictly better, so ties keep the earliest
    restart).

    Parameters
    ----------
    data0 : LevelData
        Level 0's nodes and counts.
    lift0 : callable
        Level 0's units -> level 1's sequence.
    settings : StackSettings
    seeds : ndarray of int, shape (n_restarts, len(schedule))
    progress : callable(done, total), optional
        After each fitted level (``done`` counts levels over all restarts).

    Raises
    ------
    FitError
        When a level has no event left (the data supports fewer levels).
    CapacityError
        When a level's embedding does not fit in memory.
    """
    best: tuple[list[Level], LevelData] | None = None
    scores: list[float] = []
    for levels, top in _restarts(data0, lift0, settings, seeds, progress):
        scores.append(normalized_cut(levels[-1].counts, levels[-1].units))
        if best is None or scores[-1] < min(scores[:-1]):
            best = levels, top
    assert best is not None
    return FittedStack(best[0], best[1], np.asarray(scores, dtype=np.float64), seeds)


def _restarts(data0: LevelData, lift0: Callable[[np.ndarray], LevelSequence],
              settings: StackSettings, seeds: np.ndarray,
              progress: Callable[[int, int], None] | None
              ) -> Iterator[tuple[list[Level], LevelData]]:
    """Each restart's levels and top-level data, in restart order: one after
    the other, or on ``n_jobs`` threads (the same results: each restart has
    its own seeds; progress counts finished restarts)."""
    n_levels, n_restarts = len(settings.schedule), settings.n_restarts
    total = n_restarts * n_levels
    n_jobs = thread_count(settings.n_jobs)
    if n_jobs == 1 or n_restarts == 1:
        for r in range(n_restarts):
            def tick(done: int, r: int = r) -> None:
                if progress is not None:
                    progress(r * n_levels + done, total)

            yield _fit_levels(data0, lift0, settings, seeds[r], tick)
        return
    with ThreadPoolExecutor(max_workers=n_jobs) as pool:
        futures = [pool.submit(_fit_levels, data0, lift0, settings, seeds[r],
                               lambda done: None) for r in range(n_restarts)]
        for r, future in enumerate(futures):
            result = future.result()
            if progress is not None:
                progress((r + 1) * n_levels, total)
            yield result


def _fit_levels(data0: LevelData, lift0: Callable[[np.ndarray], LevelSequence],
                settings: StackSettings, level_seeds: np.ndarray,
                tick: Tick) -> tuple[list[Level], LevelData]:
    """One pass up the hierarchy with the given per-level seeds; ``tick``
    after each level. Returns the levels and the top level's data."""
    sched, comps = settings.schedule, settings.components
    levels: list[Level] = []
    data, seq = data0, None
    for li in range(len(sched)):
        if data.n_events < 1:
            raise FitError(
                f"level {li} has 0 events and {data.pairs.shape[0]} distinct "
                f"transition(s): the data supports only {li} level(s) of this schedule "
                f"(n_clusters has {len(sched)}); use a shorter schedule or more data"
            )
        # the schedule's last level, or the depth from the data (min_events):
        # the top level, fitted with the schedule's last entry and embedded
        # without the rare-node threshold
        top = li == len(sched) - 1 or settings.too_few_events(li, data.n_events)
        entry = -1 if top else li
        _check_embedding_memory(li, entry, data.pairs.shape[0], sched, comps)
        levels.append(fit_level(data, settings.level(
            sched[entry], comps[entry], 0 if top else settings.min_count,
            int(level_seeds[entry]))))
        if top:
            tick(len(sched))
            break
        units = levels[-1].units
        # level 0 is lifted by level0's function; above, one native pass
        if seq is None:
            seq = lift0(units)
        else:
            assert data.nodes is not None
            seq = level_sequence_of(data.nodes, seq, units, settings.collapse)
        data = level_data(seq.symbols, seq.starts, seq.durations)
        tick(li + 1)
    return levels, data


def _check_embedding_memory(level: int, entry: int, n_nodes: int, sched: tuple[int, ...],
                            comps: list[int | None]) -> None:
    """Refuse (:class:`~context_discovery.errors.CapacityError`) a level whose
    embedding, ``n_nodes`` rows of one column per dimension (by default one
    per cluster, however many nodes there are: the columns past the nodes
    are zero), does not fit in memory, before it is allocated."""
    dims = comps[entry]
    name, value = ("n_clusters", sched[entry]) if dims is None else ("n_components", dims)
    dims = sched[entry] if dims is None else dims
    check_memory(f"{name}[{entry % len(sched)}]", value, _EMBEDDING_BYTES * n_nodes * dims,
                 f"{_EMBEDDING_BYTES} bytes per node and dimension, {n_nodes:,} nodes at "
                 f"level {level}")


def depth_reason(levels: Sequence[Level], n_scheduled: int, min_events: int | None) -> str:
    """Why a stack has ``len(levels)`` levels (the estimator's ``depth_reason_``)."""
    n = len(levels)
    if min_events is None:
        return f"{n} levels: the schedule n_clusters (min_events=None)"
    if n == n_scheduled:
        return (f"{n} levels: the whole schedule; every sequence below the top has >= "
                f"{min_events:,} events (min_events)")
    return (f"{n} of {n_scheduled} levels: level {n - 1}'s sequence has "
            f"{levels[-1].n_events:,} events (< min_events={min_events:,}), "
            f"so it is the top level")


def stack_units(levels: Sequence[Level], episodes: Episodes, chosen: Sequence[int],
                collapse: bool) -> np.ndarray:
    """Rows ``chosen`` of the units of ``levels`` for checked episodes (not
    checked again), in one native pass (the smallest signed dtype that holds
    every unit and -1)."""
    return _native.transform_levels(
        episodes.symbols, episodes.starts, [lv.pairs for lv in levels],
        [lv.units for lv in levels], bool(collapse), list(chosen), units_dtype(levels))
