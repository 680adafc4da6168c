"""The hierarchical transition model (Hemion 2016, Sec. II-E and III).

Each level turns a sequence of symbols into a sequence of *meta-observations*:

1. the level's nodes are the unique transitions ``a -> b`` between
   consecutive symbols of its sequence (one per step of the sequence);
2. the node -> next-node counts form a sparse matrix ``C``;
3. the nodes are embedded spectrally (:func:`context_discovery.spectral.embed`)
   and clustered (:func:`context_discovery.spectral.cluster`); a node's cluster
   is its meta-observation;
4. the next level's sequence is each step's cluster label, with repeats
   collapsed into one event when ``collapse_repeats`` is true, so that each
   level spans a longer stretch of time.

Time. Every element of a level's sequence carries the step at which it became
known. At level 0 the element is the observation ``x_t`` (time ``t``); the node
``x_{t-1} -> x_t`` is known at ``t``; a collapsed run keeps the time of its first
element. The *unit active at step t* at a level is the cluster of that level's
latest node known at or before ``t`` (-1 before the level's first node of the
episode), so ``transform`` is causal: the units at ``t`` depend on
``x_0 .. x_t`` only.

Rare nodes. Nodes seen fewer than ``min_count`` times are left out of the
embedding (their few counts make their eigenvector entries noise) and get the
label of their strongest neighbour: the embedded node they are linked to by
the most counts in ``C + C^T``, propagated until every node has a label (a
node with no path to an embedded one gets the largest cluster's label). The
top level is embedded without this threshold (``min_count`` applies to all
levels but the last), because it has few events and its rare nodes are the
type-specific ones.

Unseen data. ``transform`` maps transitions to the fitted node tables. A
transition never seen in ``fit`` (including any transition into or out of an
unseen observation) emits no event: it is dropped from the level's sequence,
so the active unit stays the last known one, and the levels above treat the
drop as a break (no transition is formed across it, as across an episode
boundary), so a novel stretch never produces a wrong node id.

Why these defaults. They were chosen on validation walks (training seeds 0
and 101..104, test seeds 100 and 201..204; the reported numbers use other
seeds, see :mod:`context_discovery.experiments`). Top-level accuracy on
informed in-room steps, median [min, max] over the 5 validation walks, each
change from the defaults with one restart (0.965 [0.944, 0.972]):

=====================================  =====================
change                                 top-level accuracy
=====================================  =====================
5 restarts (the defaults)              0.974 [0.963, 0.982]
weighting "count" / "none"             0.924 / 0.822
6, 10, 12 levels of 30 before the 2    0.945 / 0.951 / 0.938
20 / 40 clusters per level             0.910 / 0.866
stepping down at the end (..., 6, 2)   0.927
min_count 0 (embed every node)         0.930
clustering "agglomerative" (Ward)      0.941
embedding "paper" (eigenvectors of T)  0.814 [0.501, 0.935]
the paper's schedule 20, 18, ..., 2    0.817
=====================================  =====================

* **30 clusters on every level, 2 only at the last** (``(30,) * 8 + (2,)``).
  Each level adds one event of memory: with repeats collapsed, a stretch of
  shared material (empty floor, walls) becomes a single event, and the
  transition that enters it is type-specific as long as the shared material
  is not mixed with type-specific nodes in one cluster. Enough clusters keep
  the type-specific nodes apart (too many split the shared material and the
  statistics); a schedule that shrinks on the way merges them with shared
  material again. With 30 clusters the purity rises level by level to about
  0.95, and the last level's transition graph has a clear second eigenvalue
  (about 0.95) whose eigenvector is the room type.
* **weighting by time spent** (``"duration"``): the scores count steps, and
  a node that opens a long stretch matters more than a frequent short one.
* **5 restarts, the cleanest top level kept**: k-means seeds alone moved the
  top level by up to 0.05 on one walk; the top level's normalised cut on the
  training data ranked 6 restarts like their held-out accuracy (Spearman
  0.5-0.9 on 3 walks, the best restart picked each time).
* **rare nodes (< 50) relabelled, except at the top level**: at the top level
  the rare nodes are the type-specific ones (few events remain); relabelling
  them there too dropped the top level from 0.90-0.96 to 0.50-0.63 on three
  tuning walks (30 x 12 levels).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from sklearn.base import BaseEstimator
from sklearn.exceptions import NotFittedError
from sklearn.utils import check_random_state
from threadpoolctl import threadpool_limits

from . import counting, spectral

__all__ = [
    "HierarchicalTransitionModel",
    "Level",
    "DEFAULT_SCHEDULE",
    "PAPER_SCHEDULE",
    "normalized_cut",
]

#: The paper's schedule: 20 clusters, then 18, 16, ..., 2 (10 levels).
PAPER_SCHEDULE: tuple[int, ...] = tuple(range(20, 0, -2))

#: The default schedule: 30 clusters on each of 8 levels, then 2 (9 levels).
DEFAULT_SCHEDULE: tuple[int, ...] = (30,) * 8 + (2,)

ProgressCallback = Callable[[int, int], None]


@dataclass
class Level:
    """What one fitted level holds.

    Attributes
    ----------
    nodes : ndarray of int64, shape (m, 2)
        The unique transitions ``(a, b)`` of the level's sequence, sorted; a
        node id is a row.
    labels : ndarray of int64, shape (m,)
        Each node's cluster (the next level's symbol), ``0..n_clusters-1``
        ordered by decreasing weight.
    counts : scipy.sparse.csr_array, shape (m, m)
        Node -> next node counts.
    eigenvalues : ndarray, shape (n_components,)
        Of the embedding (float for ``"njw"``, complex for ``"paper"``).
    embedding : ndarray of float64, shape (m, n_components)
        Spectral coordinates; rows of rare (not embedded) nodes are zero.
    embedded : ndarray of bool, shape (m,)
        Nodes that took part in the embedding (not rare).
    weights : ndarray of float64, shape (m,)
        The clustering weights of the nodes (counts or time spent).
    n_events : int
        Number of node occurrences (events) at this level.
    n_clusters : int
        Clusters actually formed (fewer than asked when the level has fewer
        nodes).
    """

    nodes: np.ndarray
    labels: np.ndarray
    counts: sp.csr_array
    eigenvalues: np.ndarray
    embedding: np.ndarray
    embedded: np.ndarray
    weights: np.ndarray
    n_events: int
    n_clusters: int

    def __getitem__(self, key: str) -> Any:  # dict-style access for convenience
        return getattr(self, key)


def _check_schedule(n_clusters: object) -> tuple[int, ...]:
    if isinstance(n_clusters, int | np.integer) and not isinstance(n_clusters, bool):
        raise TypeError("n_clusters must be a sequence (one cluster count per level)")
    try:
        sched = tuple(n_clusters)  # type: ignore[arg-type]
    except TypeError:
        raise TypeError("n_clusters must be a sequence of integers") from None
    if not sched:
        raise ValueError("n_clusters must name at least one level")
    for k in sched:
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise ValueError(f"n_clusters must hold positive integers, got {k!r}")
    return tuple(int(k) for k in sched)


def _per_level(value: object, n_levels: int, name: str) -> list[int | None]:
    if value is None or (isinstance(value, int | np.integer) and not isinstance(value, bool)):
        return [None if value is None else int(value)] * n_levels
    vals = list(value)  # type: ignore[call-overload]
    if len(vals) != n_levels:
        raise ValueError(f"{name} has {len(vals)} entries, the schedule {n_levels} levels")
    out: list[int | None] = []
    for v in vals:
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1):
            raise ValueError(f"{name} entries must be positive integers or None, got {v!r}")
        out.append(None if v is None else int(v))
    return out


def _as_input(observations: object) -> tuple[np.ndarray, np.ndarray]:
    """Validate observations (array or list of episodes) -> (seq int64, starts)."""
    seq, starts = counting.as_sequence(observations, name="observations")  # type: ignore[arg-type]
    if seq.size and seq.min() < 0:
        raise ValueError("observations must be non-negative integers")
    seq = seq.astype(np.int64, copy=False)
    starts = np.zeros(seq.shape[0], dtype=bool) if starts is None else starts.copy()
    if seq.size:
        starts[0] = True
    return seq, starts


def _map_pairs(pairs: np.ndarray, seq: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Node id of each transition ``seq[i] -> seq[i+1]`` in a fitted, sorted
    pair table; -1 for a transition not in the table or across an episode
    start. (:func:`counting.lookup_transitions`, in Rust: O(n) for small
    alphabets, else a binary search per step.)"""
    return counting.lookup_transitions(seq, pairs, starts)


@dataclass
class _Stream:
    """A level's valid nodes in time order, ready to be relabelled: node id,
    the time it became known, whether it starts an episode (after an episode
    boundary or a dropped node) and the steps it stays active (or None)."""

    ids: np.ndarray
    times: np.ndarray
    starts: np.ndarray
    dur: np.ndarray | None


def _node_stream(
    nodes: np.ndarray,
    times: np.ndarray,
    starts: np.ndarray,
    collapse: bool,
    dur: np.ndarray | None = None,
) -> _Stream:
    """The valid nodes of a level as a :class:`_Stream`. It does not depend on
    the clustering, so it is computed once per level-0 fit and shared by all
    restarts. With ``collapse``, runs of the same node are merged already
    (equal nodes get equal labels, so this is exactly what collapsing the
    relabelled sequence would merge, and it shrinks long 0 -> 0 runs)."""
    valid = nodes >= 0
    ids = nodes[valid]
    t = times[1:][valid]
    # a node right after a gap (episode start or dropped node) starts an episode
    prev_gap = np.r_[True, ~valid[:-1]] | starts[1:]
    st = prev_gap[valid]
    if st.size:
        st[0] = True
    # node t-1 -> t is active while its target element lasts
    d = None if dur is None else dur[1:][valid]
    if collapse and ids.size:
        _, first = counting.run_length(ids, st)
        ids, t, st = ids[first], t[first], st[first]
        if d is not None:
            d = np.add.reduceat(d, first)
    return _Stream(ids, t, st, d)


def _relabel(
    stream: _Stream, labels: np.ndarray, collapse: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """The next level's sequence from a stream: each node's label, collapsed
    into runs when ``collapse``; returns (symbols, times, starts, durations)."""
    seq = labels[stream.ids]
    t, st, d = stream.times, stream.starts, stream.dur
    if collapse and seq.size:
        _, first = counting.run_length(seq, st)
        seq, t, st = seq[first], t[first], st[first]
        if d is not None:
            d = np.add.reduceat(d, first)
    return seq, t, st, d


def _forward_fill(
    n: int, event_times: np.ndarray, event_labels: np.ndarray, episode_starts: np.ndarray
) -> np.ndarray:
    """Units per step: the label of the latest event at or before each step,
    -1 before the first event of the step's episode.

    Events never fall on an episode's first step (no transition ends there),
    so a -1 sentinel event is inserted at each episode start and every event's
    label is repeated until the next event: O(n)."""
    if n == 0:
        return np.full(0, -1, dtype=np.int64)
    pos = np.searchsorted(event_times, episode_starts)
    t = np.insert(event_times, pos, episode_starts)
    lab = np.insert(event_labels.astype(np.int64), pos, -1)
    return np.repeat(lab, np.diff(np.r_[t, n]))


class HierarchicalTransitionModel(BaseEstimator):
    """Hierarchy of spectrally clustered transitions (Hemion 2016).

    Parameters
    ----------
    n_clusters : sequence of int, default :data:`DEFAULT_SCHEDULE`
        Clusters per level; its length is the number of levels. The paper:
        ``(20, 18, ..., 2)``.
    n_components : int, sequence of int/None, or None, default None
        Embedding dimension per level; None = as many as the level's clusters
        (one eigenvector per cluster, the NJW recipe). The paper: 3.
    embedding : {"njw", "paper"}, default "njw"
        :func:`context_discovery.spectral.embed` variant.
    clustering : {"kmeans", "agglomerative"}, default "kmeans"
        :func:`context_discovery.spectral.cluster` method.
    weighting : {"duration", "count", "none"}, default "duration"
        Clustering weight of a node: the steps spent while it is the active
        node (what the time-weighted scores count), how often it occurs, or
        uniform.
    collapse_repeats : bool, default True
        Collapse runs of equal meta-observations into one event.
    min_count : int, default 50
        Nodes seen fewer times are left out of the embedding and take their
        strongest neighbour's label (not applied at the top level); 0 or 1
        embeds every node.
    n_init : int, default 10
        k-means restarts within each level.
    n_restarts : int, default 5
        Whole-hierarchy restarts with different seeds; the one kept is the
        one whose top-level partition has the smallest normalised cut
        (:func:`normalized_cut`) of the top level's transition graph, an
        unsupervised criterion computed on the training data alone (on
        validation walks it picked the most accurate of 6 restarts 3 times
        out of 3).
    random_state : int, RandomState or None, default 0
        Seeds k-means and ARPACK, one derived seed per level and restart.

    Attributes
    ----------
    levels_ : list of :class:`Level`
    n_levels_ : int
    n_events_ : ndarray of int64, shape (n_levels_,)
        Events (node occurrences) per level in the training data.
    n_observations_ : int
        Distinct training observations.
    restart_scores_ : ndarray of float64, shape (n_restarts,)
        Top-level normalised cut of each restart (lower is better).
    best_restart_ : int
        The restart kept.
    """

    def __init__(
        self,
        n_clusters: Sequence[int] = DEFAULT_SCHEDULE,
        n_components: int | Sequence[int | None] | None = None,
        embedding: str = "njw",
        clustering: str = "kmeans",
        weighting: str = "duration",
        collapse_repeats: bool = True,
        min_count: int = 50,
        n_init: int = 10,
        n_restarts: int = 5,
        random_state: object = 0,
    ) -> None:
        self.n_clusters = n_clusters
        self.n_components = n_components
        self.embedding = embedding
        self.clustering = clustering
        self.weighting = weighting
        self.collapse_repeats = collapse_repeats
        self.min_count = min_count
        self.n_init = n_init
        self.n_restarts = n_restarts
        self.random_state = random_state

    @classmethod
    def paper(cls, random_state: object = 0) -> HierarchicalTransitionModel:
        """The paper's settings exactly: 10 levels of 20, 18, ..., 2 clusters,
        a 3-dimensional spectral space of the row-stochastic ``T`` (paper
        Eqs. 3-4), agglomerative (Ward) clustering of all nodes, no frequency
        weighting, repeats collapsed (the paper's levels span ever longer
        stretches of time)."""
        return cls(
            n_clusters=PAPER_SCHEDULE,
            n_components=3,
            embedding="paper",
            clustering="agglomerative",
            weighting="none",
            collapse_repeats=True,
            min_count=0,
            n_restarts=1,
            random_state=random_state,
        )

    # ------------------------------------------------------------------ fit
    def _validate(self) -> tuple[tuple[int, ...], list[int | None]]:
        sched = _check_schedule(self.n_clusters)
        comps = _per_level(self.n_components, len(sched), "n_components")
        if self.embedding not in ("njw", "paper"):
            raise ValueError(f"embedding must be 'njw' or 'paper', got {self.embedding!r}")
        if self.clustering not in ("kmeans", "agglomerative"):
            raise ValueError(
                f"clustering must be 'kmeans' or 'agglomerative', got {self.clustering!r}"
            )
        if self.weighting not in ("count", "duration", "none"):
            raise ValueError(
                f"weighting must be 'count', 'duration' or 'none', got {self.weighting!r}"
            )
        if isinstance(self.min_count, bool) or not isinstance(self.min_count, int | np.integer):
            raise TypeError("min_count must be an integer")
        if self.min_count < 0:
            raise ValueError("min_count must be non-negative")
        for name in ("n_init", "n_restarts"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        return sched, comps

    def fit(
        self,
        observations: np.ndarray | Sequence[np.ndarray],
        y: None = None,
        progress: ProgressCallback | None = None,
    ) -> HierarchicalTransitionModel:
        """Build the hierarchy from observation sequences.

        Parameters
        ----------
        observations : array_like of int, shape (n,), or list of such arrays
            Non-negative integer symbols; a list is a set of episodes (no
            transition is counted across episodes).
        y : None
            Ignored (scikit-learn convention).
        progress : callable(done, total), optional
            Called after each fitted level: ``done`` counts fitted levels over
            all restarts, ``total = n_restarts * n_levels``.

        Returns
        -------
        self

        Raises
        ------
        ValueError
            When the data cannot support the schedule: fewer than two
            observations, or a level whose sequence has no transition left
            (e.g. everything collapsed into one event); the message names the
            level, so a shorter schedule or more data can be used.
        """
        sched, comps = self._validate()
        seq, starts = _as_input(observations)
        if seq.shape[0] < 2:
            raise ValueError(
                f"need at least 2 observations to fit, got {seq.shape[0]}"
            )
        n_observations = int(
            np.count_nonzero(np.bincount(seq)) if seq.max() < 2**24 else np.unique(seq).shape[0]
        )
        rng = check_random_state(self.random_state)
        seeds = rng.randint(0, 2**31 - 1, size=(self.n_restarts, len(sched)))
        # level 0's nodes, counts and node stream do not depend on the seed:
        # compute them once for all restarts
        nodes0, pairs0 = counting.transitions(seq, starts)
        counts0 = counting.transition_counts(nodes0, pairs0.shape[0])
        stream0 = _node_stream(
            nodes0, np.arange(seq.shape[0], dtype=np.int64), starts, self.collapse_repeats,
            np.ones(seq.shape[0], dtype=np.float64),
        )
        occ0 = np.bincount(nodes0[nodes0 >= 0], minlength=pairs0.shape[0]).astype(np.float64)
        total = self.n_restarts * len(sched)
        best: list[Level] | None = None
        scores = []
        for r in range(self.n_restarts):
            def tick(li: int, r: int = r) -> None:
                if progress is not None:
                    progress(r * len(sched) + li, total)

            levels = self._fit_levels(
                seq, starts, sched, comps, seeds[r], (nodes0, pairs0, counts0, stream0, occ0),
                tick,
            )
            scores.append(normalized_cut(levels[-1].counts, levels[-1].labels))
            # keep the restart whose top level is the cleanest cut (strictly
            # better, so ties keep the earliest restart)
            if best is None or scores[-1] < min(scores[:-1]):
                best = levels
        assert best is not None
        self.levels_ = best
        self.n_levels_ = len(best)
        self.n_events_ = np.array([lv.n_events for lv in best], dtype=np.int64)
        self.n_observations_ = n_observations
        self.restart_scores_ = np.asarray(scores, dtype=np.float64)
        self.best_restart_ = int(np.argmin(self.restart_scores_))
        return self

    def _fit_levels(
        self,
        seq: np.ndarray,
        starts: np.ndarray,
        sched: tuple[int, ...],
        comps: list[int | None],
        level_seeds: np.ndarray,
        level0: tuple[np.ndarray, np.ndarray, sp.csr_array, _Stream, np.ndarray],
        tick: Callable[[int], None],
    ) -> list[Level]:
        """One pass up the hierarchy with the given per-level seeds."""
        times = np.arange(seq.shape[0], dtype=np.int64)
        # steps each element covers (until the next element or the episode end);
        # None at level 0, where every element is one step
        dur: np.ndarray | None = None
        levels: list[Level] = []
        for li, k in enumerate(sched):
            if li == 0:
                nodes, pairs, counts, stream, occ = level0
            else:
                nodes, pairs = counting.transitions(seq, starts)
                counts, occ = None, None
            n_events = int((nodes >= 0).sum())
            if n_events < 1:
                raise ValueError(
                    f"level {li} has {n_events} event(s) and {pairs.shape[0]} distinct "
                    f"transition(s): the data supports only {li} level(s) of this schedule "
                    f"(n_clusters has {len(sched)}); use a shorter schedule or more data"
                )
            # the eigenproblems and k-means here are small (a few hundred nodes):
            # BLAS/OpenMP threads only add overhead and contention
            with threadpool_limits(limits=1):
                level = self._fit_level(
                    li, len(sched), k, comps[li], nodes, pairs, dur, int(level_seeds[li]),
                    counts, occ,
                )
            levels.append(level)
            if li + 1 < len(sched):
                if li > 0:
                    stream = _node_stream(nodes, times, starts, self.collapse_repeats, dur)
                seq, times, starts, d = _relabel(stream, level.labels, self.collapse_repeats)
                assert d is not None
                dur = d
            tick(li + 1)
        return levels

    def _fit_level(
        self,
        li: int,
        n_levels: int,
        k: int,
        n_comp: int | None,
        nodes: np.ndarray,
        pairs: np.ndarray,
        dur: np.ndarray | None,
        seed: int,
        counts: sp.csr_array | None = None,
        occ: np.ndarray | None = None,
    ) -> Level:
        m = pairs.shape[0]
        if counts is None:
            counts = counting.transition_counts(nodes, m)
        valid = nodes >= 0
        if occ is None:
            occ = np.bincount(nodes[valid], minlength=m).astype(np.float64)
        if self.weighting == "count" or (self.weighting == "duration" and dur is None):
            weights = occ  # dur None: every element lasts one step (level 0)
        elif self.weighting == "duration":
            # node t -> t+1 is active while its target element lasts
            assert dur is not None
            weights = np.bincount(nodes[valid], weights=dur[1:][valid], minlength=m)
        else:
            weights = np.ones(m)
        threshold = self.min_count if li < n_levels - 1 else 0
        embedded = occ >= max(threshold, 1)
        if embedded.sum() < min(k, m):  # keep at least k nodes: the most frequent
            top = np.argsort(-occ, kind="stable")[: min(k, m)]
            embedded = np.zeros(m, dtype=bool)
            embedded[top] = True
        idx = np.flatnonzero(embedded)
        sub = counts[idx][:, idx]
        n_comp = k if n_comp is None else n_comp
        emb_sub, lam = spectral.embed(
            sub, n_comp, variant=self.embedding, return_eigenvalues=True, random_state=seed
        )
        lab_sub = spectral.cluster(
            emb_sub, k, method=self.clustering,
            weights=None if self.weighting == "none" else weights[idx],
            random_state=seed, n_init=self.n_init,
        )
        labels = np.full(m, -1, dtype=np.int64)
        labels[idx] = lab_sub
        if (~embedded).any():
            labels = _propagate_labels(counts, labels)
        labels = spectral.canonical_labels(labels, weights if self.weighting != "none" else occ)
        embedding = np.zeros((m, emb_sub.shape[1]))
        embedding[idx] = emb_sub
        return Level(
            nodes=pairs.astype(np.int64),
            labels=labels,
            counts=counts,
            eigenvalues=np.asarray(lam),
            embedding=embedding,
            embedded=embedded,
            weights=np.asarray(weights, dtype=np.float64),
            n_events=int(valid.sum()),
            n_clusters=int(labels.max()) + 1,
        )

    # ------------------------------------------------------------ transform
    def _check_fitted(self) -> None:
        if not hasattr(self, "levels_"):
            raise NotFittedError(
                "This HierarchicalTransitionModel is not fitted yet: call fit() first"
            )

    def transform(self, observations: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
        """The unit active at every level and step.

        Parameters
        ----------
        observations : array_like of int, shape (n,), or list of episodes
            Any sequence of non-negative integers; transitions never seen in
            ``fit`` emit no event (the unit stays the last known one).

        Returns
        -------
        units : ndarray of int64, shape (n_levels_, n)
            ``units[l, t]``: the cluster of level ``l``'s latest node known at
            or before step ``t`` (episodes concatenated), -1 before the
            level's first node in the step's episode.
        """
        self._check_fitted()
        seq, starts = _as_input(observations)
        n = seq.shape[0]
        out = np.full((self.n_levels_, n), -1, dtype=np.int64)
        if n == 0:
            return out
        ep_starts = np.flatnonzero(starts)
        times = np.arange(n, dtype=np.int64)
        for li, level in enumerate(self.levels_):
            if seq.shape[0] < 2:
                break
            nodes = _map_pairs(level.nodes, seq, starts)
            stream = _node_stream(nodes, times, starts, self.collapse_repeats)
            out[li] = _forward_fill(n, stream.times, level.labels[stream.ids], ep_starts)
            if li + 1 < self.n_levels_:
                seq, times, starts, _ = _relabel(stream, level.labels, self.collapse_repeats)
        return out

    def fit_transform(
        self, observations: np.ndarray | Sequence[np.ndarray], y: None = None, **fit_params: Any
    ) -> np.ndarray:
        """``fit(observations).transform(observations)``."""
        return self.fit(observations, **fit_params).transform(observations)

    # ---------------------------------------------------------- persistence
    def _fitted_arrays(self) -> dict[str, np.ndarray]:
        """The fitted state as a flat dict of plain numpy arrays (no pickle)."""
        self._check_fitted()
        out: dict[str, np.ndarray] = {
            "n_levels": np.array(self.n_levels_, dtype=np.int64),
            "n_events": np.asarray(self.n_events_, dtype=np.int64),
            "n_observations": np.array(self.n_observations_, dtype=np.int64),
            "restart_scores": np.asarray(self.restart_scores_, dtype=np.float64),
            "best_restart": np.array(self.best_restart_, dtype=np.int64),
        }
        for i, lv in enumerate(self.levels_):
            p = f"level{i}/"
            out[p + "nodes"] = lv.nodes
            out[p + "labels"] = lv.labels
            out[p + "counts/data"] = lv.counts.data
            out[p + "counts/indices"] = lv.counts.indices
            out[p + "counts/indptr"] = lv.counts.indptr
            out[p + "counts/shape"] = np.array(lv.counts.shape, dtype=np.int64)
            out[p + "eigenvalues"] = lv.eigenvalues
            out[p + "embedding"] = lv.embedding
            out[p + "embedded"] = lv.embedded
            out[p + "weights"] = lv.weights
            out[p + "n_events"] = np.array(lv.n_events, dtype=np.int64)
            out[p + "n_clusters"] = np.array(lv.n_clusters, dtype=np.int64)
        return out

    def _restore_fitted(self, arrays: dict[str, np.ndarray]) -> None:
        """Inverse of :meth:`_fitted_arrays`."""
        n_levels = int(arrays["n_levels"])
        levels = []
        for i in range(n_levels):
            p = f"level{i}/"
            shape = tuple(int(s) for s in arrays[p + "counts/shape"])
            counts = sp.csr_array(
                (arrays[p + "counts/data"], arrays[p + "counts/indices"],
                 arrays[p + "counts/indptr"]),
                shape=shape,
            )
            levels.append(
                Level(
                    nodes=np.asarray(arrays[p + "nodes"], dtype=np.int64),
                    labels=np.asarray(arrays[p + "labels"], dtype=np.int64),
                    counts=counts,
                    eigenvalues=np.asarray(arrays[p + "eigenvalues"]),
                    embedding=np.asarray(arrays[p + "embedding"], dtype=np.float64),
                    embedded=np.asarray(arrays[p + "embedded"], dtype=bool),
                    weights=np.asarray(arrays[p + "weights"], dtype=np.float64),
                    n_events=int(arrays[p + "n_events"]),
                    n_clusters=int(arrays[p + "n_clusters"]),
                )
            )
        self.levels_ = levels
        self.n_levels_ = n_levels
        self.n_events_ = np.asarray(arrays["n_events"], dtype=np.int64)
        self.n_observations_ = int(arrays["n_observations"])
        # absent in arrays written before restarts existed: one restart
        self.restart_scores_ = np.asarray(
            arrays.get("restart_scores", np.full(1, np.nan)), dtype=np.float64
        )
        self.best_restart_ = int(arrays.get("best_restart", 0))

    def save(self, path: str | os.PathLike[str]) -> Any:
        """Save with :func:`context_discovery.persistence.save_model`."""
        from .persistence import save_model  # type: ignore[import-not-found]

        return save_model(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> HierarchicalTransitionModel:
        """Load with :func:`context_discovery.persistence.load_model`."""
        from .persistence import load_model  # type: ignore[import-not-found]

        model = load_model(path)
        if not isinstance(model, cls):
            raise TypeError(f"{path} holds a {type(model).__name__}, not a {cls.__name__}")
        return model


def normalized_cut(counts: sp.csr_array, labels: np.ndarray) -> float:
    """Normalised cut of a partition of a transition graph: the sum over
    clusters of (weight leaving the cluster) / (cluster volume) in the
    symmetrised graph ``C + C^T``. 0 for perfectly separated clusters; a
    cluster of zero volume contributes nothing."""
    sym = sp.csr_array(counts + counts.T).tocoo()
    labels = np.asarray(labels, dtype=np.int64)
    k = int(labels.max()) + 1 if labels.size else 0
    vol = np.bincount(labels[sym.row], weights=sym.data, minlength=k)
    inside = np.bincount(
        labels[sym.row], weights=np.where(labels[sym.row] == labels[sym.col], sym.data, 0.0),
        minlength=k,
    )
    ok = vol > 0
    return float(np.sum((vol[ok] - inside[ok]) / vol[ok]))


def _propagate_labels(counts: sp.csr_array, labels: np.ndarray) -> np.ndarray:
    """Give each unlabelled node (-1) the label of its strongest labelled
    neighbour in ``C + C^T``; repeat until no label changes (a few rounds);
    nodes cut off from every labelled node get the largest cluster's label."""
    sym = sp.csr_array(counts + counts.T).tocsr()
    labels = labels.copy()
    while True:
        todo = np.flatnonzero(labels < 0)
        if todo.size == 0:
            break
        sub = sym[todo].tocoo()
        lab_nb = labels[sub.col]
        ok = lab_nb >= 0
        if not ok.any():
            break
        rows, vals, labs = sub.row[ok], sub.data[ok], lab_nb[ok]
        # strongest neighbour per row: sort by (row, -weight, neighbour label)
        order = np.lexsort((labs, -vals, rows))
        rows, labs = rows[order], labs[order]
        first = np.r_[True, rows[1:] != rows[:-1]]
        labels[todo[rows[first]]] = labs[first]
    if (labels < 0).any():
        biggest = np.bincount(labels[labels >= 0]).argmax() if (labels >= 0).any() else 0
        labels[labels < 0] = biggest
    return labels
