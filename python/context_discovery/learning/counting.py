"""Sequences with episodes, and sparse transition counting in the Rust core,
in O(n).

A sequence is a 1-D array of non-negative integer symbols (any integer dtype,
values below ``2**32``), or a list of such arrays: episodes, between which no
transition is counted. Instead of a list, a boolean ``starts`` mask of the
sequence's length may mark the first element of each episode.

:class:`Episodes` is such a sequence once checked: made by
:func:`as_episodes`, the one place where observations are validated (the
estimator calls it once per public method, at the edge), and read by the
library's internal kernels without any check again. The public functions
here (:func:`transitions`, :func:`transition_counts`, ...) check their
arguments and call the same kernels.

Transition ids are the row indices of the unique pairs ``(a, b)`` sorted
lexicographically; steps with no transition carry -1. ``lookup_transitions``
gives the ids of a sequence's transitions in a pair table found before (a
fitted model's), with -1 for transitions not in it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from .. import _native
from ..errors import InvalidParameterError, InvalidTypeError, SequenceError
from ..validation import as_int_array, check_int
from .chunks import Chunks, concatenated

__all__ = [
    "Episodes",
    "as_episodes",
    "transitions",
    "lookup_transitions",
    "transition_counts",
    "pair_unit_counts",
    "node_occurrences",
    "run_length",
    "as_sequence",
    "symbol_counts",
]

SequenceLike = np.ndarray | Sequence[np.ndarray] | Sequence[int]

#: The most nodes a count matrix may have (the Rust core's index limit).
_MAX_NODES = 2**32 - 1


@dataclass(frozen=True, eq=False)
class Episodes:
    """A sequence of symbols with its episode boundaries, checked.

    Made by :func:`as_episodes` (which checks the observations) and trusted
    from there on: the estimator's stages and the private kernels of the
    library read it without checking it again, so build it with
    :func:`as_episodes` (the constructor checks nothing).
    :class:`~context_discovery.learning.chunks.Chunks` (one sequence too
    long to hold) stay a different input.

    Attributes
    ----------
    symbols : ndarray of int, shape (n,)
        The non-negative symbols, 1-D, C-contiguous, in native byte order and
        in any integer dtype (the Rust core reads them all in place): the
        caller's own array when it already is one (no copy; an int64 array
        stays int64), else a new one (a list of episodes joined, a list of
        ints, a non-contiguous view).
    starts : ndarray of bool, shape (n,)
        True at the first step of each episode, and always at step 0 when
        ``n > 0`` (one array is one episode).
    """

    symbols: np.ndarray
    starts: np.ndarray

    @property
    def n_steps(self) -> int:
        """The number of steps ``n``."""
        return int(self.symbols.shape[0])

    def within(self) -> np.ndarray:
        """Which transitions ``t -> t+1`` stay inside an episode: bool of
        shape ``(n - 1,)`` (empty for ``n <= 1``)."""
        return ~self.starts[1:]


def as_episodes(observations: object, name: str = "observations") -> Episodes:
    """Check observations once and return them as :class:`Episodes`.

    The one place where the library checks observations (what ``fit``,
    ``transform``, ``predict`` and the other outputs read); the internal
    kernels take the result as it is.

    Parameters
    ----------
    observations : array_like of int, shape (n,), list of such arrays, Chunks or Episodes
        One sequence of non-negative integer symbols, or a list of episodes
        (joined: one copy). A 1-D integer array is used in place, in its own
        dtype. :class:`~context_discovery.learning.chunks.Chunks` are joined
        into one episode (a copy); an :class:`Episodes` is returned as it is.
    name : str, default "observations"
        What error messages call the argument.

    Returns
    -------
    Episodes

    Raises
    ------
    InvalidTypeError
        For a sparse matrix or symbols that are not integers.
    InvalidParameterError
        For an array that is not 1-D.
    SequenceError
        For negative symbols or a ragged nesting.
    """
    if isinstance(observations, Episodes):
        return observations
    if isinstance(observations, Chunks):
        return _episodes(concatenated(observations), None, owned=True)
    if sparse.issparse(observations):
        raise InvalidTypeError(f"{name} must be a dense sequence of integer symbols, got "
                               f"a sparse {type(observations).__name__}")
    seq, starts = as_sequence(observations, name=name)  # type: ignore[arg-type]
    if seq.size and seq.min() < 0:
        raise SequenceError(f"{name} must be non-negative integers, got {seq.min()}")
    # without a starts argument, as_sequence's mask (of a list) is a new array
    return _episodes(seq, starts, owned=True)


def _episodes(symbols: np.ndarray, starts: np.ndarray | None, owned: bool) -> Episodes:
    """Checked symbols and their starts (None: one episode) as
    :class:`Episodes`, step 0 marked a start: in place when the mask is
    ``owned`` (made by the caller), else in a copy if it is not marked yet."""
    n = symbols.shape[0]
    if starts is None:
        starts = np.zeros(n, dtype=bool)
    if n and not starts[0]:  # written only then: the caller's mask may be read-only
        if not owned:
            starts = starts.copy()
        starts[0] = True
    return Episodes(np.ascontiguousarray(symbols), starts)


def _checked(seq: SequenceLike, starts: np.ndarray | None) -> Episodes:
    """The public functions' ``seq`` and ``starts`` as :class:`Episodes`
    (:func:`as_sequence`'s checks; the Rust core refuses negative symbols
    with its own message)."""
    flat, mask = as_sequence(seq, starts)
    return _episodes(flat, mask, owned=starts is None)


def as_sequence(
    seq: SequenceLike, starts: np.ndarray | None = None, name: str = "seq"
) -> tuple[np.ndarray, np.ndarray | None]:
    """Validate a sequence (or a list of episodes) and return it as one
    C-contiguous 1-D integer array plus an episode-start mask (or None).

    A 1-D integer numpy array is passed through without a copy; a list of
    episodes is concatenated (one copy). ``name`` is what error messages call
    the sequence.
    """
    if isinstance(seq, list | tuple) and seq and all(_ndim(e, f"{name}: episode {i}") == 1
                                                     for i, e in enumerate(seq)):
        episodes = [as_int_array(e, f"episode {i}") for i, e in enumerate(seq)]
        if starts is not None:
            raise InvalidParameterError("give either a list of episodes or a starts mask, "
                                        "not both")
        lengths = np.array([len(e) for e in episodes])
        flat = np.concatenate(episodes)
        if not np.issubdtype(flat.dtype, np.integer):
            # int64 with uint64 promotes to float64; symbols are < 2**32, so int64 holds
            # them all (larger uint64 values wrap negative and are rejected as such).
            flat = np.concatenate([e.astype(np.int64) for e in episodes])
        mask = np.zeros(flat.shape[0], dtype=bool)
        mask[np.cumsum(lengths)[:-1][lengths[1:] > 0]] = True
        return np.ascontiguousarray(flat), mask
    flat = as_int_array(seq, name)
    if starts is not None:
        starts = np.asarray(starts)
        if starts.dtype != bool or starts.shape != flat.shape:
            raise SequenceError(
                f"starts must be a bool array of the sequence's shape {flat.shape}, got "
                f"{starts.dtype} {starts.shape}"
            )
        starts = np.ascontiguousarray(starts)
    return np.ascontiguousarray(flat), starts


def _ndim(value: object, name: str) -> int:
    """``np.ndim(value)``, or :class:`SequenceError` naming ``name`` for a
    ragged nesting (numpy's own ``ValueError`` says neither which argument
    nor which episode)."""
    try:
        return int(np.ndim(value))  # type: ignore[arg-type]
    except ValueError:
        raise SequenceError(f"{name} must be a 1-D array of integers, got a ragged "
                            f"{type(value).__name__}") from None


def transitions(
    seq: SequenceLike, starts: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The transition ``seq[t] -> seq[t+1]`` at every step.

    Parameters
    ----------
    seq : array_like of int, shape (n,), or list of such arrays
        The symbols (non-negative, below ``2**32``), or episodes.
    starts : ndarray of bool, shape (n,), optional
        True at the first element of each episode.

    Returns
    -------
    nodes : ndarray of int64, shape (n - 1,)
        ``nodes[t]`` is the id of the transition ``seq[t] -> seq[t+1]``, or -1
        where ``seq[t+1]`` starts a new episode.
    pairs : ndarray of int64, shape (m, 2)
        The unique transitions ``(a, b)``, sorted lexicographically; a node
        id is a row index.
    """
    return _transitions(_checked(seq, starts))


def _transitions(episodes: Episodes) -> tuple[np.ndarray, np.ndarray]:
    """:func:`transitions` of checked episodes (the kernel: no check)."""
    return _native.transitions(episodes.symbols, episodes.starts)


def lookup_transitions(
    seq: SequenceLike, pairs: np.ndarray, starts: np.ndarray | None = None
) -> np.ndarray:
    """The row of a pair table holding the transition ``seq[t] -> seq[t+1]``.

    The ids :func:`transitions` would give, but in a given table: for
    ``nodes, pairs = transitions(x)``, ``lookup_transitions(x, pairs)`` equals
    ``nodes``. O(n) for small alphabets (a dense table), else O(n log m).

    Parameters
    ----------
    seq : array_like of int, shape (n,), or list of such arrays
        The symbols (non-negative, below ``2**32``), or episodes.
    pairs : array_like of int, shape (m, 2)
        The pairs ``(a, b)``, in ``[0, 2**32 - 1]`` and strictly increasing in
        lexicographic order, such as the ``pairs`` returned by
        :func:`transitions`.
    starts : ndarray of bool, shape (n,), optional
        True at the first element of each episode.

    Returns
    -------
    nodes : ndarray of int64, shape (n - 1,)
        ``nodes[t]`` is the row of ``pairs`` equal to ``(seq[t], seq[t+1])``,
        or -1 when there is none or ``seq[t+1]`` starts a new episode.

    Raises
    ------
    ValueError
        If ``pairs`` is not of shape (m, 2), holds values outside
        ``[0, 2**32 - 1]`` or is not strictly increasing; or for a bad
        ``seq`` or ``starts`` (as in :func:`transitions`).
    TypeError
        If ``seq`` or ``pairs`` does not hold integers.
    """
    episodes = _checked(seq, starts)
    return _native.lookup_transitions(episodes.symbols, _pair_table(pairs), episodes.starts)


def _pair_table(pairs: object) -> np.ndarray:
    """``pairs`` as a C-contiguous int64 (m, 2) array. The values are checked in
    Rust (uint64 values above ``2**63 - 1`` wrap negative and are rejected)."""
    arr = np.asarray(pairs)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise SequenceError(f"pairs must have shape (m, 2), got shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise TypeError(f"pairs must hold integers, got dtype {arr.dtype}")
    return np.ascontiguousarray(arr, dtype=np.int64)


def transition_counts(nodes: np.ndarray, n_nodes: int) -> sparse.csr_array:
    """Counts of ``nodes[t] -> nodes[t+1]`` as a sparse matrix.

    Parameters
    ----------
    nodes : array_like of int, shape (n,)
        Node ids in ``[0, n_nodes)``; -1 marks a gap (no transition is
        counted into or out of it).
    n_nodes : int
        Number of nodes.

    Returns
    -------
    scipy.sparse.csr_array of int64, shape (n_nodes, n_nodes)
        Canonical: sorted indices, no explicit zeros.
    """
    n_nodes = check_int("n_nodes", n_nodes, 0, _MAX_NODES)
    arr = as_int_array(nodes, "nodes")
    if arr.dtype.kind == "u" and arr.size and int(arr.max()) >= n_nodes:
        # checked here: the int64 copy below would wrap ids above 2**63 negative
        raise SequenceError(f"node ids must be in [-1, {n_nodes - 1}] (n_nodes = {n_nodes}), "
                            f"got {int(arr.max())}")
    return _transition_counts(np.ascontiguousarray(arr, dtype=np.int64), int(n_nodes))


def _transition_counts(nodes: np.ndarray, n_nodes: int) -> sparse.csr_array:
    """:func:`transition_counts` of checked node ids (int64, C-contiguous;
    the Rust core still refuses ids out of range)."""
    indptr, indices, data = _native.transition_counts(nodes, n_nodes)
    counts = sparse.csr_array((data, indices, indptr), shape=(n_nodes, n_nodes))
    counts.has_sorted_indices = True
    return counts


def pair_unit_counts(
    pairs: np.ndarray, units: np.ndarray, n_pairs: int, n_units: int
) -> tuple[np.ndarray, np.ndarray]:
    """How often each (pair, unit) occurs: the codes ``pairs[t] * n_units +
    units[t]`` over the steps that have both, counted in one pass.

    Parameters
    ----------
    pairs : array_like of int, shape (n,)
        A pair id in ``[0, n_pairs)`` per step, -1 for none (such as the
        ``nodes`` of :func:`transitions`).
    units : array_like of int, shape (n,)
        A unit in ``[0, n_units)`` per step, -1 for none; any integer dtype
        (not copied).
    n_pairs, n_units : int
        The ranges of the ids.

    Returns
    -------
    codes : ndarray of int64, shape (m,)
        The distinct codes, increasing.
    counts : ndarray of int64, shape (m,)
        The steps with each code.
    """
    n_pairs = check_int("n_pairs", n_pairs, 0, 2**63 - 1)
    n_units = check_int("n_units", n_units, 0, 2**63 - 1)
    ids = np.ascontiguousarray(as_int_array(pairs, "pairs"), dtype=np.int64)
    return _pair_unit_counts(ids, np.ascontiguousarray(as_int_array(units, "units")), n_pairs,
                             n_units)


def _pair_unit_counts(pairs: np.ndarray, units: np.ndarray, n_pairs: int,
                      n_units: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pair_unit_counts` of checked arguments (``pairs`` int64 and
    ``units`` C-contiguous; the Rust core still refuses ids out of range)."""
    return _native.pair_unit_counts(pairs, units, n_pairs, n_units)


def node_occurrences(nodes: np.ndarray, n_nodes: int) -> np.ndarray:
    """How often each node id occurs.

    Parameters
    ----------
    nodes : ndarray of int64, shape (n,)
        Ids in ``[0, n_nodes)``; -1 marks none (such as the ``nodes`` of
        :func:`transitions`).
    n_nodes : int
        Number of ids.

    Returns
    -------
    ndarray of int64, shape (n_nodes,)
        Counted in one pass of the Rust core (no temporary as long as
        ``nodes``).

    Raises
    ------
    SequenceError
        For an id outside ``[-1, n_nodes)``.
    """
    n_nodes = check_int("n_nodes", n_nodes, 0, _MAX_NODES)
    return _node_occurrences(as_int_array(nodes, "nodes"), n_nodes)


def _node_occurrences(nodes: np.ndarray, n_nodes: int) -> np.ndarray:
    """:func:`node_occurrences` of int64 ids (the core checks their range)."""
    return _native.node_occurrences(np.ascontiguousarray(nodes, dtype=np.int64), n_nodes)


def run_length(
    seq: SequenceLike, starts: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Collapse repeats: the maximal runs of equal symbols.

    Returns
    -------
    values : ndarray of int64, shape (r,)
        The symbol of each run.
    starts : ndarray of int64, shape (r,)
        The index of each run's first element. A run also ends where an
        episode starts.
    """
    episodes = _checked(seq, starts)
    return _native.run_length(episodes.symbols, episodes.starts)


def symbol_counts(seq: SequenceLike, n_symbols: int | None = None) -> sparse.csr_array:
    """Counts of ``seq[t] -> seq[t+1]`` between the symbols themselves (not
    their transitions): the state graph of paper Figs. 1-2.

    Returns
    -------
    scipy.sparse.csr_array of float64, shape (n_symbols, n_symbols)
        ``n_symbols`` defaults to ``max(seq) + 1``.
    """
    episodes = _checked(seq, None)
    nodes, pairs = _transitions(episodes)
    occ = _node_occurrences(nodes, pairs.shape[0]).astype(np.float64)
    if n_symbols is None:
        flat = episodes.symbols
        n = int(flat.max()) + 1 if flat.size else 0
    else:
        n = check_int("n_symbols", n_symbols, 0)
    return sparse.csr_array((occ, (pairs[:, 0], pairs[:, 1])), shape=(n, n))
