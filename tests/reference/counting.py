"""Transition counting in pure Python: what ``context_discovery.counting``
computes in the Rust core, with plain loops over Python ints."""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse

from context_discovery.errors import InvalidParameterError, InvalidTypeError, SequenceError
from context_discovery.validation import as_int_array

__all__ = ["transitions", "lookup_transitions", "transition_counts", "pair_unit_counts",
           "run_length"]

#: Largest symbol the counting functions accept (as the Rust core: 2**32 - 1).
_MAX_SYMBOL = (1 << 32) - 1


# --------------------------------------------------------------------------------------


def _as_int_list(values: Any, what: str) -> list[int]:
    """A 1-D integer array as a list of Python ints in ``[0, 2**32 - 1]``."""
    ints = [int(v) for v in as_int_array(values, what).tolist()]
    for t, v in enumerate(ints):
        if not 0 <= v <= _MAX_SYMBOL:
            raise SequenceError(
                f"{what}: symbols must be integers in [0, 2**32 - 1]; element {t} is {v}"
            )
    return ints


def _sequence(seq: Any, starts: Any) -> tuple[list[int], list[bool]]:
    """Flatten ``seq`` to its values and an episode-start mask (True where an
    episode starts), with the input rules of :mod:`context_discovery.counting`:
    a non-empty list or tuple whose items are all 1-D is a list of episodes
    (then ``starts`` must be None); anything else is one 1-D sequence, and
    ``starts`` an optional bool mask of its shape."""
    if isinstance(seq, list | tuple) and seq and all(np.ndim(e) == 1 for e in seq):
        if starts is not None:
            raise SequenceError("give either a list of episodes or a starts mask, not both")
        values: list[int] = []
        mask: list[bool] = []
        for i, episode in enumerate(seq):
            part = _as_int_list(episode, f"episode {i}")
            mask.extend(t == 0 for t in range(len(part)))
            values.extend(part)
        return values, mask
    values = _as_int_list(seq, "seq")
    if starts is None:
        return values, [False] * len(values)
    starts_array = np.asarray(starts)
    if starts_array.dtype != bool or starts_array.shape != (len(values),):
        raise SequenceError(
            f"starts must be a bool array of the sequence's shape ({len(values)},), got "
            f"{starts_array.dtype} {starts_array.shape}"
        )
    return values, [bool(v) for v in starts_array.tolist()]


def transitions(seq: Any, starts: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """The transition (``seq[t] -> seq[t + 1]``) taken at each step, as node ids.

    Returns ``(nodes, pairs)``: ``nodes`` int64 ``(n - 1,)``, the row of
    ``pairs`` holding ``(seq[t], seq[t + 1])``, or -1 where ``seq[t + 1]``
    starts a new episode; ``pairs`` int64 ``(m, 2)``, the unique pairs in
    lexicographic order. ``seq`` is a 1-D integer array or a list of them
    (episodes); ``starts`` an optional bool mask, True where an episode starts.
    """
    values, mask = _sequence(seq, starts)
    seen: set[tuple[int, int]] = set()
    for t in range(len(values) - 1):
        if not mask[t + 1]:
            seen.add((values[t], values[t + 1]))
    pairs = sorted(seen)
    ids = {pair: i for i, pair in enumerate(pairs)}
    nodes = []
    for t in range(len(values) - 1):
        nodes.append(-1 if mask[t + 1] else ids[(values[t], values[t + 1])])
    return (
        np.array(nodes, dtype=np.int64),
        np.array(pairs, dtype=np.int64).reshape(len(pairs), 2),
    )


def _pair_table(pairs: Any) -> list[tuple[int, int]]:
    """An (m, 2) integer table as a list of pairs of Python ints, checked to be
    in ``[0, 2**32 - 1]`` and strictly increasing in lexicographic order."""
    array = np.asarray(pairs)
    if array.ndim != 2 or array.shape[1] != 2:
        raise SequenceError(f"pairs must have shape (m, 2), got shape {array.shape}")
    if array.size and not np.issubdtype(array.dtype, np.integer):
        raise InvalidTypeError(f"pairs must hold integers, got dtype {array.dtype}")
    rows = [(int(a), int(b)) for a, b in array.tolist()]
    for i, (a, b) in enumerate(rows):
        if not (0 <= a <= _MAX_SYMBOL and 0 <= b <= _MAX_SYMBOL):
            raise SequenceError(
                f"pairs must hold integers in [0, 2**32 - 1]; row {i} ({a}, {b}) is out of "
                "range"
            )
        if i and rows[i - 1] >= (a, b):
            raise SequenceError(
                f"pairs must be strictly increasing in lexicographic order; row {i} "
                f"({a}, {b}) does not come after row {i - 1} {rows[i - 1]}"
            )
    return rows


def lookup_transitions(seq: Any, pairs: Any, starts: Any = None) -> np.ndarray:
    """The row of ``pairs`` holding ``(seq[t], seq[t + 1])`` at each step, int64
    ``(n - 1,)``; -1 where no row does or ``seq[t + 1]`` starts a new episode.
    ``pairs`` is an (m, 2) integer table, strictly increasing in lexicographic
    order (as the ``pairs`` of :func:`transitions`); ``seq`` and ``starts`` as
    in :func:`transitions`."""
    values, mask = _sequence(seq, starts)
    ids = {pair: i for i, pair in enumerate(_pair_table(pairs))}
    nodes = []
    for t in range(len(values) - 1):
        nodes.append(-1 if mask[t + 1] else ids.get((values[t], values[t + 1]), -1))
    return np.array(nodes, dtype=np.int64)


def transition_counts(nodes: Any, n_nodes: int) -> scipy.sparse.csr_array:
    """Counts of ``nodes[t] -> nodes[t + 1]`` for the ``t`` where both are ``>= 0``
    (-1 marks a gap): a canonical ``(n_nodes, n_nodes)`` int64 CSR array."""
    if isinstance(n_nodes, bool) or not isinstance(n_nodes, int | np.integer) or n_nodes < 0:
        raise InvalidParameterError(f"n_nodes must be a non-negative integer, got {n_nodes!r}")
    n_nodes = int(n_nodes)
    ids = [int(v) for v in as_int_array(nodes, "nodes").tolist()]
    for t, v in enumerate(ids):
        if not -1 <= v < n_nodes:
            raise SequenceError(
                f"node ids must be in [-1, {n_nodes - 1}] (n_nodes = {n_nodes}); "
                f"element {t} is {v}"
            )
    counts: dict[tuple[int, int], int] = {}
    for t in range(len(ids) - 1):
        a, b = ids[t], ids[t + 1]
        if a >= 0 and b >= 0:
            counts[(a, b)] = counts.get((a, b), 0) + 1
    indptr = [0] * (n_nodes + 1)
    indices: list[int] = []
    data: list[int] = []
    for (a, b), count in sorted(counts.items()):
        indptr[a + 1] += 1
        indices.append(b)
        data.append(count)
    for a in range(n_nodes):
        indptr[a + 1] += indptr[a]
    return scipy.sparse.csr_array(
        (
            np.array(data, dtype=np.int64),
            np.array(indices, dtype=np.int64),
            np.array(indptr, dtype=np.int64),
        ),
        shape=(n_nodes, n_nodes),
    )


def pair_unit_counts(pairs: Any, units: Any, n_pairs: int,
                     n_units: int) -> tuple[np.ndarray, np.ndarray]:
    """The distinct ``pairs[t] * n_units + units[t]`` over the steps where both
    are ``>= 0`` (-1 marks none), increasing, and how often each occurs."""
    a = [int(v) for v in as_int_array(pairs, "pairs").tolist()]
    u = [int(v) for v in as_int_array(units, "units").tolist()]
    if len(a) != len(u):
        raise SequenceError(f"pairs and units must have the same length, got {len(a)} and "
                            f"{len(u)}")
    counts: dict[int, int] = {}
    for t, (pair, unit) in enumerate(zip(a, u, strict=True)):
        if not (-1 <= pair < n_pairs and -1 <= unit < n_units):
            raise SequenceError(f"step {t} has pair {pair} and unit {unit}")
        if pair >= 0 and unit >= 0:
            code = pair * n_units + unit
            counts[code] = counts.get(code, 0) + 1
    codes = sorted(counts)
    return (np.array(codes, dtype=np.int64),
            np.array([counts[c] for c in codes], dtype=np.int64))


def run_length(seq: Any, starts: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Collapse repeats: the value of each maximal run and the index of its first
    element, both int64. A run also breaks where an episode starts."""
    values, mask = _sequence(seq, starts)
    run_values: list[int] = []
    run_starts: list[int] = []
    for t, v in enumerate(values):
        if t == 0 or mask[t] or v != values[t - 1]:
            run_values.append(v)
            run_starts.append(t)
    return np.array(run_values, dtype=np.int64), np.array(run_starts, dtype=np.int64)
