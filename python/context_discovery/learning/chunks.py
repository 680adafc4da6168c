"""One long sequence given in pieces: :class:`Chunks`, and the chunk-by-chunk
passes that let ``fit`` and ``transform`` read it without a full-length copy.

A plain list of arrays means *episodes* (no transition between them);
``Chunks(arrays)`` means *one* sequence cut into pieces: the transition from
the last element of a chunk to the first of the next one is a transition like
any other, and a run of repeats may span a boundary. ``fit`` and ``transform``
of ``Chunks`` give exactly what they give for the concatenated array::

    chunks = Chunks([x[:400], x[400:401], x[401:]])      # a re-iterable sequence
    chunks = Chunks(lambda: (load(i) for i in range(n)))  # or a fresh iterator each time

The passes here read the chunks with the last one or two elements before each
chunk prepended (:func:`with_tail`), so every transition and every
transition of transitions is seen exactly once, and add counts up by value
(:class:`RowCounter`), because a chunk's own node ids mean nothing outside it.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from .. import _native
from ..errors import InvalidTypeError, SequenceError
from ..validation import as_int_array

__all__ = ["Chunks", "SameEveryPass", "RowCounter", "TransitionTables", "PieceCounts", "with_tail",
           "transition_tables", "next_level_of_chunks", "piece_counts", "symbol_pair_keys",
           "concatenated", "filled_rows"]

ChunkSource = Sequence[object] | Callable[[], Iterable[object]]

#: Rows buffered by a :class:`RowCounter` before they are added up.
_BUFFER_ROWS = 1 << 20


class Chunks:
    """One sequence of non-negative integer symbols, split into chunks.

    Parameters
    ----------
    source : sequence of array_like of int, or callable
        The chunks in order, each 1-D (any integer dtype, any length,
        including 0 and 1): a re-iterable sequence (a list or tuple), or a
        zero-argument callable returning a fresh iterable of chunks on every
        call, so chunks can be made on the fly (loaded from disk, or simulated
        with :func:`~context_discovery.simulate`, one seed per chunk). ``fit``
        reads the chunks several times (once to count, once per restart, once
        or more for the context layer, once for the prediction counts), so
        the callable must give the same chunks every time: ``fit`` checks
        that every pass gives as many chunks as the first, each with the same
        number of steps and the same sum of symbols, and raises
        :class:`SequenceError` naming the pass and the chunk otherwise. With
        ``n_jobs`` > 1 the restarts read the chunks from that many threads at
        once, each pass calling the callable for its own iterable: it must be
        safe to call, and its iterables to read, from several threads.

    Raises
    ------
    InvalidTypeError
        When ``source`` is a one-shot iterator (a generator: wrap it in a
        function), a single array, or not iterable.
    SequenceError
        When ``source`` is an empty sequence. Each chunk is checked as it is
        read: :class:`~context_discovery.errors.InvalidParameterError` for a
        chunk that is not 1-D, :class:`InvalidTypeError` for one that does not
        hold integers, :class:`SequenceError` for negative symbols or a
        callable that gives no chunk.
    """

    def __init__(self, source: ChunkSource) -> None:
        if isinstance(source, np.ndarray | str | bytes):
            raise InvalidTypeError(f"Chunks needs a sequence of arrays or a callable, got a "
                                   f"single {type(source).__name__}")
        if isinstance(source, Iterator):
            raise InvalidTypeError(f"Chunks must be re-readable: give a sequence of arrays or "
                                   f"a function returning a fresh iterator, not a one-shot "
                                   f"{type(source).__name__}")
        if callable(source):
            self._source: Callable[[], Iterable[object]] = source
        elif isinstance(source, Sequence):
            if len(source) == 0:
                raise SequenceError("Chunks got an empty sequence: give at least one chunk")
            self._source = lambda: source
        else:
            raise InvalidTypeError(f"Chunks needs a sequence of arrays or a callable, got "
                                   f"{type(source).__name__}")

    def __iter__(self) -> Iterator[np.ndarray]:
        """The chunks, each checked: a 1-D array of non-negative integers."""
        return self._chunks(None)

    def _chunks(self, seen: Callable[[int, np.ndarray | None], None] | None
                ) -> Iterator[np.ndarray]:
        """:meth:`__iter__`, calling ``seen(i, chunk)`` for each checked
        chunk and ``seen(count, None)`` once the source is exhausted."""
        made = self._source()
        if isinstance(made, np.ndarray) or not isinstance(made, Iterable):
            raise InvalidTypeError(f"the chunk source must return an iterable of arrays, got "
                                   f"{type(made).__name__}")
        i = -1
        for i, chunk in enumerate(made):
            arr = as_int_array(chunk, f"chunk {i}")
            if arr.size and arr.min() < 0:
                raise SequenceError(f"chunk {i} must hold non-negative integers, got "
                                    f"{arr.min()}")
            if seen is not None:
                seen(i, arr)
            yield arr
        if i < 0:
            raise SequenceError("the chunk source gave no chunk: give at least one chunk")
        if seen is not None:
            seen(i + 1, None)

    def same_every_pass(self) -> Chunks:
        """These chunks, for one ``fit``: every pass after the first is
        checked to give the same chunks (:class:`SameEveryPass`)."""
        return SameEveryPass(self._source)

    def __repr__(self) -> str:
        return f"Chunks({self._source!r})"


class _Print(NamedTuple):
    """What a pass saw of one chunk: its steps, the sum of its symbols
    (modulo ``2**64``) and its first and last symbols (-1 when empty)."""

    steps: int
    total: int
    first: int
    last: int

    @classmethod
    def of(cls, chunk: np.ndarray) -> _Print:
        if not chunk.size:
            return cls(0, 0, -1, -1)
        # one reduction, as cheap as the negativity check of the same chunk
        return cls(chunk.shape[0], int(chunk.sum(dtype=np.uint64)), int(chunk[0]),
                   int(chunk[-1]))

    def text(self) -> str:
        return (f"{self.steps:,} steps summing to {self.total} (from {self.first} to "
                f"{self.last})")


class SameEveryPass(Chunks):
    """:class:`Chunks` that check that every pass gives the data of the
    first: as many chunks, each with the same number of steps, the same sum
    of symbols and the same first and last symbols (computed as each chunk is
    read, no extra pass). A pass that differs raises :class:`SequenceError`
    naming the pass and the chunk, at the first chunk that differs; passes
    may run at once from several threads (each keeps its own place)."""

    def __init__(self, source: ChunkSource) -> None:
        super().__init__(source)
        self._first: list[_Print] | None = None
        self._passes = itertools.count(1)

    def __iter__(self) -> Iterator[np.ndarray]:
        number = next(self._passes)  # atomic: passes may start on several threads
        reference = self._first
        prints: list[_Print] = []

        def seen(i: int, chunk: np.ndarray | None) -> None:
            if reference is None:  # the first pass: record
                if chunk is None:
                    self._first = prints
                else:
                    prints.append(_Print.of(chunk))
                return
            n_first = len(reference)
            if chunk is None:
                if i != n_first:
                    raise SequenceError(_changed(number, f"it gave {i} chunk(s), the first "
                                                         f"pass {n_first}"))
                return
            if i >= n_first:
                raise SequenceError(_changed(number, f"it gave more than the first pass's "
                                                     f"{n_first} chunk(s)"))
            got = _Print.of(chunk)
            if got != reference[i]:
                raise SequenceError(_changed(number, f"chunk {i} has {got.text()}, on the "
                                                     f"first pass {reference[i].text()}"))

        return self._chunks(seen)

    @property
    def n_steps(self) -> int:
        """Steps of all the chunks, as the first pass read them (a pass
        must have finished)."""
        if self._first is None:
            raise RuntimeError("n_steps is known once a pass over the chunks has finished")
        return sum(p.steps for p in self._first)


def _changed(number: int, how: str) -> str:
    """The message of a pass that does not give the first pass's chunks."""
    return (f"Chunks gave other data on pass {number} of fit than on the first: {how}; the "
            f"source must give the same chunks on every pass (fit reads them several times)")


def with_tail(chunks: Iterable[np.ndarray], k: int) -> Iterator[tuple[int, int, np.ndarray]]:
    """Each non-empty chunk with the last ``k`` elements of the sequence before
    it prepended: ``(step of its first element, elements prepended, array)``.

    The chunk itself is passed through when nothing is prepended; otherwise
    the joined array is a copy in the chunks' common integer dtype.
    """
    tail = np.empty(0, dtype=np.int64)
    n_seen = 0
    for chunk in chunks:
        if not chunk.size:
            continue
        joined = chunk if not tail.size else _joined(tail, chunk)
        yield n_seen - tail.shape[0], tail.shape[0], joined
        n_seen += chunk.shape[0]
        tail = joined[-k:].copy()  # a copy: a view would keep the whole chunk alive


def _joined(tail: np.ndarray, chunk: np.ndarray) -> np.ndarray:
    return np.concatenate([tail, chunk], dtype=_common_dtype([tail, chunk]))


def _common_dtype(arrays: Sequence[np.ndarray]) -> np.dtype[Any]:
    """The integer dtype that holds every array's values (symbols are below
    ``2**32``, so int64 where uint64 meets a signed type)."""
    dtype: np.dtype[Any] = functools.reduce(np.promote_types, (a.dtype for a in arrays),
                                            np.dtype(np.uint8))
    return dtype if np.issubdtype(dtype, np.integer) else np.dtype(np.int64)


class RowCounter:
    """Counts of integer rows (tuples of values), added up over many calls
    with the rows of each call in any order; O(total rows log) overall."""

    def __init__(self, width: int) -> None:
        self._rows: list[np.ndarray] = [np.empty((0, width), dtype=np.int64)]
        self._counts: list[np.ndarray] = [np.empty(0, dtype=np.int64)]
        self._pending = 0

    def add(self, rows: np.ndarray, counts: np.ndarray) -> None:
        """Add ``counts[i]`` to row ``rows[i]`` (int64 of shape (r, width))."""
        self._rows.append(rows)
        self._counts.append(counts.astype(np.int64, copy=False))
        self._pending += rows.shape[0]
        if self._pending > max(_BUFFER_ROWS, self._rows[0].shape[0]):
            self._compact()

    def _compact(self) -> None:
        rows, counts = np.concatenate(self._rows), np.concatenate(self._counts)
        keep = counts > 0
        rows, counts = rows[keep], counts[keep]
        order = np.lexsort(rows.T[::-1])  # the first column is the primary key
        rows, counts = rows[order], counts[order]
        new = np.ones(rows.shape[0], dtype=bool)
        new[1:] = np.any(rows[1:] != rows[:-1], axis=1)
        first = np.flatnonzero(new)
        summed = np.add.reduceat(counts, first) if first.size else counts[:0]
        self._rows, self._counts, self._pending = [rows[first]], [summed], 0

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        """The distinct rows, sorted lexicographically (int64 of shape (r,
        width)), and their counts (int64 of shape (r,), all >= 1)."""
        self._compact()
        return self._rows[0], self._counts[0]


class TransitionTables(NamedTuple):
    """Level 0 of a chunked sequence: its node table ``pairs`` (int64 (m, 2),
    sorted), node -> next node ``counts`` (CSR int64 (m, m)), events per node
    ``occurrences`` (float64 (m,)) and the sequence's length ``n``."""

    pairs: np.ndarray
    counts: sp.csr_array
    occurrences: np.ndarray
    n: int


def transition_tables(chunks: Iterable[np.ndarray]) -> TransitionTables:
    """What :func:`~context_discovery.learning.levels.level_data` gives for the
    concatenated chunks, in one pass: each chunk read with the two elements
    before it, so the node -> node step across the boundary is counted once
    (the first node, counted with the chunk before, is skipped)."""
    pair_counter, step_counter = RowCounter(2), RowCounter(3)
    n = 0
    for start, n_prepended, seq in with_tail(chunks, 2):
        n = start + seq.shape[0]
        nodes, pairs = _native.transitions(seq, None)
        if not nodes.size:
            continue
        pair_counter.add(pairs, np.bincount(nodes[max(n_prepended - 1, 0):],
                                            minlength=pairs.shape[0]))
        indptr, indices, data = _native.transition_counts(nodes, pairs.shape[0])
        source = np.repeat(np.arange(pairs.shape[0]), np.diff(indptr))
        # node (a, b) -> node (b, c) is the triple (a, b, c)
        step_counter.add(np.column_stack([pairs[source], pairs[indices, 1]]), data)
    pairs, occurrences = pair_counter.result()
    steps, step_counts = step_counter.result()
    keys = symbol_pair_keys(pairs)
    rows = np.searchsorted(keys, symbol_pair_keys(steps[:, :2]))
    cols = np.searchsorted(keys, symbol_pair_keys(steps[:, 1:]))
    # rows and columns are sorted (a, b, c order), so this CSR is canonical
    m = pairs.shape[0]
    indptr = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=m), out=indptr[1:])
    counts = sp.csr_array((step_counts, cols.astype(np.int64), indptr), shape=(m, m))
    counts.has_sorted_indices = True
    return TransitionTables(pairs, counts, occurrences.astype(np.float64), n)


def symbol_pair_keys(pairs: np.ndarray) -> np.ndarray:
    """One sortable uint64 per pair of symbols below ``2**32``."""
    return (pairs[:, 0].astype(np.uint64) << np.uint64(32)) | pairs[:, 1].astype(np.uint64)


def next_level_of_chunks(chunks: Iterable[np.ndarray], pairs: np.ndarray, units: np.ndarray,
                         collapse: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Level 1's sequence (symbols, starts, durations) from the chunks of
    level 0 with node table ``pairs`` and node ``units``: one native pass
    per chunk (read with the element before it), the pieces joined, a
    collapsed run that spans a boundary merged into one element. The
    symbols are kept in the smallest integer dtype that holds the units
    (level 1 of a long walk is long: a byte an element, not eight)."""
    units = np.ascontiguousarray(units, dtype=np.int64)
    small = np.min_scalar_type(int(units.max()) if units.size else 0)
    pieces: list[list[np.ndarray]] = []
    for _, n_prepended, seq in with_tail(chunks, 1):
        first = np.zeros(seq.shape[0], dtype=bool)
        first[0] = True
        symbols, starts, durations = _native.next_level(
            _native.lookup_transitions(seq, pairs, None), first, None, units, collapse)
        piece = [symbols.astype(small), starts, durations]
        if n_prepended and pieces:
            piece[1][0] = False  # the walk goes on: not an episode start
            last = pieces[-1]
            if collapse and last[0][-1] == piece[0][0]:
                last[2][-1] += piece[2][0]  # the run is one element
                piece = [a[1:] for a in piece]
        if piece[0].size:
            pieces.append(piece)
    # column by column, each column's pieces freed once joined: the peak is
    # the pieces and one joined column, not the pieces and a joined copy
    columns = [[p[i] for p in pieces] for i in range(3)]
    del pieces
    joined = []
    while columns:
        joined.append(np.concatenate(columns.pop(0)))
    symbols, starts, durations = joined
    return symbols, starts, durations


def filled_rows(pieces: Iterable[np.ndarray], shape: tuple[int, int],
                dtype: npt.DTypeLike) -> np.ndarray:
    """Pieces of rows (each of shape ``(shape[0], n_i)``, in order, their
    ``n_i`` adding up to ``shape[1]``) as one array of ``shape``, filled in
    place: joining them would hold the pieces and a copy, twice the rows."""
    out = np.empty(shape, dtype=dtype)
    at = 0
    for piece in pieces:
        out[:, at:at + piece.shape[1]] = piece
        at += piece.shape[1]
    if at != shape[1]:
        raise SequenceError(f"the pieces hold {at:,} steps, not {shape[1]:,}")
    return out


def concatenated(chunks: Iterable[np.ndarray]) -> np.ndarray:
    """The chunks as one array (a copy), in their common integer dtype."""
    arrays = list(chunks)
    return np.concatenate(arrays, dtype=_common_dtype(arrays))


class PieceCounts(NamedTuple):
    """The counts of :meth:`NextObservationModel.fit
    <context_discovery.learning.prediction.NextObservationModel.fit>` for a
    walk given in pieces, keyed by value: the distinct ``(x, x')`` pairs
    (int64 (p, 2), sorted) and their counts; per level the distinct
    ``(x, x', u)`` triples with ``u >= 0`` (int64 (q, 3), sorted) and their
    counts, and the largest unit active at a step with a successor (-1 for
    none); ``n`` steps in all."""

    pairs: np.ndarray
    pair_counts: np.ndarray
    triples: list[tuple[np.ndarray, np.ndarray]]
    highest: list[int]
    n: int


def piece_counts(pieces: Iterable[tuple[np.ndarray, np.ndarray]], n_levels: int) -> PieceCounts:
    """Count the pairs and (pair, unit) triples of consecutive pieces of one
    walk (a piece: observations of shape (n_i,), units of shape (n_levels,
    n_i)), each read with the step before it, so the step across a boundary
    is counted once with the unit active at its source."""
    pair_counter = RowCounter(2)
    counters = [RowCounter(3) for _ in range(n_levels)]
    highest = [-1] * n_levels
    tail_units = np.empty((n_levels, 0), dtype=np.int64)
    pending: list[np.ndarray] = []  # the units of the chunk with_tail reads

    def observations() -> Iterator[np.ndarray]:
        for x, u in pieces:
            if x.size:
                pending.append(u)
            yield x

    n = 0
    for start, n_prepended, seq in with_tail(observations(), 1):
        n = start + seq.shape[0]
        units = pending.pop()
        units = np.concatenate([tail_units, units], axis=1) if n_prepended else units
        tail_units = units[:, -1:].copy()
        pair_of_step, pairs = _native.transitions(seq, None)
        pair_counter.add(pairs, np.bincount(pair_of_step, minlength=pairs.shape[0]))
        for li in range(n_levels):
            u = units[li, :-1].astype(np.int64)
            highest[li] = max(highest[li], int(u.max()) if u.size else -1)
            known = u >= 0
            width = highest[li] + 1
            distinct, counts = np.unique(pair_of_step[known] * width + u[known],
                                         return_counts=True)
            counters[li].add(np.column_stack([pairs[distinct // width], distinct % width]),
                             counts)
    pairs, pair_counts = pair_counter.result()
    return PieceCounts(pairs, pair_counts, [c.result() for c in counters], highest, n)
