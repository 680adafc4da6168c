"""One level of the hierarchy: fitting it, and passing its sequence up.

Terms, used the same way everywhere in the package:

* a level's **node** is a unique transition ``a -> b`` between consecutive
  symbols of the level's sequence (a row of :class:`Level`'s ``pairs``);
* an **event** is one occurrence of a node;
* a **unit** is a cluster of nodes: the next level's symbol (the paper's
  meta-observation).

:func:`fit_level` fits one level from a :class:`LevelData` (the level's
nodes and counts) and :class:`LevelSettings` (the estimator's parameters
for that level); it is a pure function. :func:`node_stream` and
:func:`next_sequence` turn a level's events into the next level's sequence
(in the Rust core); the unit active at every step (the estimator's
``transform``) is the core's one-pass chain over all levels. The estimator
(:mod:`context_discovery.learning.hierarchy`) only strings these together.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .. import _native
from ..errors import FileFormatError, FitError
from ..files import npz_array, npz_int
from . import spectral
from .chunks import Chunks, next_level_of_chunks, transition_tables
from .counting import Episodes, _node_occurrences, _transition_counts, _transitions

__all__ = [
    "Level",
    "LevelData",
    "LevelSettings",
    "NodeStream",
    "LevelSequence",
    "level_data",
    "level0",
    "fit_level",
    "node_stream",
    "next_sequence",
    "level_sequence_of",
    "propagate_units",
    "normalized_cut",
    "units_dtype",
]

#: Symbols and pair-table entries are below this (the Rust core's limit).
_SYMBOL_LIMIT = 2**32


@dataclass(frozen=True, eq=False)
class Level:
    """What one fitted level holds.

    Attributes
    ----------
    pairs : ndarray of int64, shape (m, 2)
        The level's nodes: the unique transitions ``(a, b)`` of its sequence,
        sorted; a node id is a row.
    units : ndarray of int64, shape (m,)
        Each node's unit (the next level's symbol), ``0..n_units-1``
        numbered by decreasing weight.
    counts : scipy.sparse.csr_array of int64, shape (m, m)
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
        Number of events (node occurrences) at this level.
    n_units : int
        Units formed (fewer than ``n_clusters`` asked when the level has
        fewer nodes).
    """

    pairs: np.ndarray
    units: np.ndarray
    counts: sp.csr_array
    eigenvalues: np.ndarray
    embedding: np.ndarray
    embedded: np.ndarray
    weights: np.ndarray
    n_events: int
    n_units: int

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The level as plain numpy arrays (the inverse of :meth:`from_arrays`)."""
        return {
            "pairs": self.pairs,
            "units": self.units,
            "counts/data": self.counts.data,
            "counts/indices": self.counts.indices,
            "counts/indptr": self.counts.indptr,
            "eigenvalues": self.eigenvalues,
            "embedding": self.embedding,
            "embedded": self.embedded,
            "weights": self.weights,
            "n_events": np.array(self.n_events, dtype=np.int64),
            "n_units": np.array(self.n_units, dtype=np.int64),
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], where: str) -> Level:
        """A level from :meth:`to_arrays`' arrays, every one of them checked.

        Raises
        ------
        FileFormatError
            For a missing array, a wrong dtype or shape, an unsorted pair
            table, units outside ``[0, n_units)``, an inconsistent count
            matrix or a bad scalar; the message starts with ``where``.
        """
        raw_pairs = npz_array(arrays, "pairs", where, "iu", (None, 2))
        m = raw_pairs.shape[0]
        if m < 1 or raw_pairs.min() < 0 or raw_pairs.max() >= _SYMBOL_LIMIT:
            raise FileFormatError(f"{where}: pairs must be a non-empty table of symbols in "
                                  f"[0, 2**32)")
        pairs = raw_pairs.astype(np.int64)
        if m > 1 and not np.all((np.diff(pairs[:, 0]) > 0)
                                | ((pairs[1:, 0] == pairs[:-1, 0]) & (np.diff(pairs[:, 1]) > 0))):
            raise FileFormatError(f"{where}: pairs are not strictly increasing")
        n_units = npz_int(arrays, "n_units", where, 1, m)
        units = npz_array(arrays, "units", where, "iu", (m,))
        if units.min() < 0 or units.max() != n_units - 1:
            raise FileFormatError(f"{where}: units must lie in [0, n_units = {n_units}) and "
                                  f"reach n_units - 1, got [{units.min()}, {units.max()}]")
        eigenvalues = npz_array(arrays, "eigenvalues", where, "fc", (None,))
        embedding = npz_array(arrays, "embedding", where, "f", (m, eigenvalues.shape[0]))
        weights = npz_array(arrays, "weights", where, "f", (m,))
        if not np.all(np.isfinite(weights)) or weights.min() < 0:
            raise FileFormatError(f"{where}: weights must be finite and non-negative")
        return cls(
            pairs=pairs,
            units=units.astype(np.int64),
            counts=_counts_from_arrays(arrays, m, where),
            eigenvalues=eigenvalues,
            embedding=embedding.astype(np.float64),
            embedded=npz_array(arrays, "embedded", where, "b", (m,)),
            weights=weights.astype(np.float64),
            n_events=npz_int(arrays, "n_events", where, 1),
            n_units=n_units,
        )


def _counts_from_arrays(arrays: Mapping[str, np.ndarray], m: int, where: str) -> sp.csr_array:
    """The (m, m) CSR count matrix, checked: indptr from 0 to nnz, never
    decreasing; column indices in [0, m); non-negative integer counts."""
    indptr = npz_array(arrays, "counts/indptr", where, "iu", (m + 1,)).astype(np.int64)
    data = npz_array(arrays, "counts/data", where, "iu", (None,))
    nnz = data.shape[0]
    indices = npz_array(arrays, "counts/indices", where, "iu", (nnz,)).astype(np.int64)
    if indptr[0] != 0 or indptr[-1] != nnz or np.any(np.diff(indptr) < 0):
        raise FileFormatError(f"{where}: counts/indptr is not a valid CSR index pointer for "
                              f"{nnz} entries")
    if nnz and (indices.min() < 0 or indices.max() >= m or data.min() < 0):
        raise FileFormatError(f"{where}: counts hold a column outside [0, {m}) or a negative "
                              f"count")
    return sp.csr_array((data.astype(np.int64), indices, indptr), shape=(m, m))


@dataclass(frozen=True, eq=False)
class LevelData:
    """A level's sequence seen as nodes: what :func:`fit_level` needs.

    Attributes
    ----------
    nodes : ndarray of int64, shape (n - 1,), or None
        The node of each transition of the sequence, -1 across a gap; None
        for level 0 of :class:`~context_discovery.learning.chunks.Chunks`
        (read chunk by chunk instead).
    pairs : ndarray of int64, shape (m, 2)
        The node table (:func:`context_discovery.counting.transitions`).
    counts : scipy.sparse.csr_array, shape (m, m)
        Node -> next node counts.
    occurrences : ndarray of float64, shape (m,)
        Events per node.
    durations : ndarray of float64, shape (n,) or None
        Steps each element of the sequence covers; None when every element
        is one step (level 0).
    n_events : int
        Events (valid nodes) in the sequence.
    """

    nodes: np.ndarray | None
    pairs: np.ndarray
    counts: sp.csr_array
    occurrences: np.ndarray
    durations: np.ndarray | None
    n_events: int


def level_data(seq: np.ndarray, starts: np.ndarray, durations: np.ndarray | None) -> LevelData:
    """The :class:`LevelData` of a checked sequence (non-negative integer
    symbols, C-contiguous; bool episode starts, of which element 0 is one
    whatever it holds; and the steps each element covers or None), counted
    by the kernels of
    :mod:`~context_discovery.learning.counting` without a check again."""
    nodes, pairs = _transitions(Episodes(seq, starts))
    m = pairs.shape[0]
    occurrences = _node_occurrences(nodes, m)
    return LevelData(nodes, pairs, _transition_counts(nodes, m),
                     occurrences.astype(np.float64), durations, int(occurrences.sum()))


@dataclass(frozen=True)
class LevelSettings:
    """The estimator's parameters as they apply to one level.

    ``min_count`` is the rare-node threshold of this level (0 at the top);
    ``n_components`` None means one per cluster; ``seed`` seeds ARPACK and
    k-means.
    """

    n_clusters: int
    n_components: int | None
    embedding: spectral.Variant
    clustering: spectral.Method
    weighting: str
    min_count: int
    n_init: int
    seed: int


def _weights(data: LevelData, weighting: str) -> np.ndarray:
    """The clustering weight of each node."""
    if weighting == "count" or (weighting == "duration" and data.durations is None):
        return data.occurrences  # no durations: every element lasts one step (level 0)
    if weighting == "duration":
        assert data.durations is not None
        assert data.nodes is not None  # durations come with the nodes (levels above 0)
        # node t -> t+1 is active while its target element lasts
        return _native.node_weights(data.nodes, data.durations[1:], data.pairs.shape[0])
    return np.ones(data.pairs.shape[0])


def _embedded_nodes(occurrences: np.ndarray, k: int, min_count: int) -> np.ndarray:
    """Nodes seen at least ``min_count`` times (at least once), but at least
    the ``k`` most frequent ones."""
    m = occurrences.shape[0]
    embedded = occurrences >= max(min_count, 1)
    if embedded.sum() < min(k, m):
        top = np.argsort(-occurrences, kind="stable")[: min(k, m)]
        embedded = np.zeros(m, dtype=bool)
        embedded[top] = True
    return embedded


def fit_level(data: LevelData, settings: LevelSettings) -> Level:
    """Embed and cluster one level's nodes into units.

    Nodes seen fewer than ``settings.min_count`` times are left out of the
    embedding and take their strongest neighbour's unit
    (:func:`propagate_units`); units are numbered by decreasing weight.
    """
    m, k = data.pairs.shape[0], settings.n_clusters
    weights = _weights(data, settings.weighting)
    embedded = _embedded_nodes(data.occurrences, k, settings.min_count)
    idx = np.flatnonzero(embedded)
    n_comp = k if settings.n_components is None else settings.n_components
    emb_sub, lam = spectral.embed(data.counts[idx][:, idx], n_comp, variant=settings.embedding,
                                  return_eigenvalues=True, random_state=settings.seed)
    weighted = settings.weighting != "none"
    lab_sub = spectral.cluster(
        emb_sub, k, method=settings.clustering, weights=weights[idx] if weighted else None,
        random_state=settings.seed, n_init=settings.n_init,
    )
    units = np.full(m, -1, dtype=np.int64)
    units[idx] = lab_sub
    if (~embedded).any():
        units = propagate_units(data.counts, units)
    units = spectral.canonical_labels(units, weights if weighted else data.occurrences)
    embedding = np.zeros((m, emb_sub.shape[1]))
    embedding[idx] = emb_sub
    return Level(
        pairs=data.pairs.astype(np.int64),
        units=units,
        counts=data.counts,
        eigenvalues=np.asarray(lam),
        embedding=embedding,
        embedded=embedded,
        weights=np.asarray(weights, dtype=np.float64),
        n_events=data.n_events,
        n_units=int(units.max()) + 1,
    )


def propagate_units(counts: sp.csr_array, units: np.ndarray) -> np.ndarray:
    """Give each node without a unit (-1) the unit of its strongest
    neighbour with one in ``C + C^T`` (ties: the smaller unit), in rounds
    until no unit changes; nodes cut off from every node with a unit get the
    largest unit (by node count).

    Parameters
    ----------
    counts : scipy.sparse.csr_array, shape (m, m)
    units : ndarray of int64, shape (m,)
        -1 for the nodes to fill in.

    Returns
    -------
    ndarray of int64, shape (m,)
    """
    sym = sp.csr_array(counts + counts.T).tocsr()
    sym.sort_indices()
    # a multi-source breadth-first search in the core: O(nnz) whatever the
    # number of rounds (a chain of rare nodes needs one round per node)
    return _native.propagate_labels(sym.indptr, sym.indices,
                                    np.ascontiguousarray(sym.data, dtype=np.float64),
                                    np.ascontiguousarray(units, dtype=np.int64))


@dataclass(frozen=True, eq=False)
class NodeStream:
    """A level's events in time order: node ids, whether each starts an
    episode (after an episode boundary or a dropped node), and the steps it
    stays active (float64)."""

    ids: np.ndarray
    starts: np.ndarray
    durations: np.ndarray


@dataclass(frozen=True, eq=False)
class LevelSequence:
    """A level's sequence: symbols (any integer dtype: int64 from the core,
    the smallest that holds the units for chunks), episode starts (bool)
    and the steps each covers (float64), all of one length. No times: the
    fit never reads when an element happened."""

    symbols: np.ndarray
    starts: np.ndarray
    durations: np.ndarray


def node_stream(nodes: np.ndarray, seq: LevelSequence | Episodes,
                collapse: bool) -> NodeStream:
    """The events of a level (``nodes``, from its sequence ``seq``) as a
    :class:`NodeStream`: the valid nodes in time order, a node right after a
    gap (episode start or dropped node) starting an episode, each active while
    its target element lasts. It does not depend on the clustering, so level
    0's is computed once and shared by all restarts. With ``collapse``, runs
    of the same node are merged already (equal nodes get equal units, so this
    is exactly what collapsing the next sequence would merge). One pass in
    the Rust core. Level 0's :class:`~context_discovery.learning.counting.Episodes`
    is read as one step per element (no array of durations made for it)."""
    identity = np.arange(int(nodes.max()) + 1 if nodes.size else 0, dtype=np.int64)
    durations = None if isinstance(seq, Episodes) else seq.durations
    return NodeStream(*_native.next_level(nodes, seq.starts, durations, identity, collapse))


def next_sequence(stream: NodeStream, units: np.ndarray, collapse: bool) -> LevelSequence:
    """The next level's sequence: each event's unit, runs of equal units
    collapsed into one element (durations added up) when ``collapse``."""
    if not stream.ids.size:
        return LevelSequence(units[stream.ids], stream.starts, stream.durations)
    # the core reads node i as the transition into element i + 1: a leading
    # placeholder element puts event i at element i + 1
    return LevelSequence(*_native.next_level(
        stream.ids, np.r_[True, stream.starts], np.r_[0.0, stream.durations],
        np.ascontiguousarray(units, dtype=np.int64), collapse))


def level_sequence_of(nodes: np.ndarray, seq: LevelSequence, units: np.ndarray,
                      collapse: bool) -> LevelSequence:
    """:func:`next_sequence` of :func:`node_stream` in one pass."""
    return LevelSequence(*_native.next_level(nodes, seq.starts, seq.durations,
                                             np.ascontiguousarray(units, dtype=np.int64),
                                             collapse))


def normalized_cut(counts: sp.csr_array, units: np.ndarray) -> float:
    """Normalised cut of a partition of a transition graph: the sum over
    units of (weight leaving the unit) / (unit volume) in the symmetrised
    graph ``C + C^T``. 0 for perfectly separated units; a unit of zero
    volume contributes nothing."""
    sym = sp.csr_array(counts + counts.T).tocoo()
    units = np.asarray(units, dtype=np.int64)
    k = int(units.max()) + 1 if units.size else 0
    vol = np.bincount(units[sym.row], weights=sym.data, minlength=k)
    inside = np.bincount(
        units[sym.row], weights=np.where(units[sym.row] == units[sym.col], sym.data, 0.0),
        minlength=k,
    )
    ok = vol > 0
    return float(np.sum((vol[ok] - inside[ok]) / vol[ok]))


def units_dtype(levels: Sequence[Level]) -> str:
    """The smallest signed integer dtype that holds every unit and -1."""
    largest = max((lv.n_units - 1 for lv in levels), default=0)
    for name in ("int8", "int16", "int32"):
        if largest <= np.iinfo(name).max:
            return name
    return "int64"


def level0(observations: Episodes | Chunks, collapse: bool) -> tuple[
        LevelData, Callable[[np.ndarray], LevelSequence]]:
    """Level 0 of ``fit``: its :class:`LevelData` (which does not depend on
    the seed: computed once for all restarts) and the function making level
    1's sequence from level 0's units (what :func:`next_sequence` of level
    0's :func:`node_stream` gives), from checked
    :class:`~context_discovery.learning.counting.Episodes` (level 0's
    sequence: step ``t`` is time ``t``).

    For :class:`~context_discovery.learning.chunks.Chunks` the data is
    counted in one pass over the chunks, no node is kept, and each call of
    the function reads the chunks once more.

    Raises
    ------
    FitError
        For fewer than two observations.
    """
    if isinstance(observations, Chunks):
        chunks = observations
        tables = transition_tables(chunks)
        _check_length(tables.n)
        data = LevelData(None, tables.pairs, tables.counts, tables.occurrences, None,
                         tables.n - 1)
        return data, lambda units: LevelSequence(
            *next_level_of_chunks(chunks, data.pairs, units, collapse))
    seq = observations
    _check_length(seq.n_steps)
    data = level_data(seq.symbols, seq.starts, None)
    assert data.nodes is not None
    stream = node_stream(data.nodes, seq, collapse)
    return data, lambda units: next_sequence(stream, units, collapse)


def _check_length(n: int) -> None:
    if n < 2:
        raise FitError(f"need at least 2 observations to fit, got {n}")
