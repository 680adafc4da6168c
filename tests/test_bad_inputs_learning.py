"""Bad inputs of the library (counting, metrics, the estimator): each raises
the documented error class with a message naming the argument and value."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from context_discovery import Chunks, counting, metrics
from context_discovery.errors import (
    CapacityError,
    FitError,
    InvalidParameterError,
    InvalidTypeError,
    SequenceError,
)
from context_discovery.learning.hierarchy import HierarchicalTransitionModel as H
from context_discovery.learning.prediction import NextObservationModel

X = np.tile(np.arange(6), 50)
FITTED = H(n_clusters=(3, 2), min_count=0, n_restarts=1).fit(X)


def _fit(**params: object) -> Callable[[], object]:
    return lambda: H(**params).fit(X)  # type: ignore[arg-type]


def _changing(later: object, first: object = None) -> Chunks:
    """Chunks whose source gives ``first`` (default ``[X]``) on the first
    call and ``later`` (an array: one chunk) on every later one."""
    calls: list[int] = []

    def source() -> list[np.ndarray]:
        calls.append(1)
        if len(calls) == 1:
            return [X] if first is None else first  # type: ignore[return-value]
        return [later] if isinstance(later, np.ndarray) else later  # type: ignore[return-value]

    return Chunks(source)


BAD_INPUTS: list[tuple[str, Callable[[], object], type[BaseException], str]] = [
    ("n_clusters string", _fit(n_clusters="30,2"), InvalidTypeError,
     r"n_clusters must be a sequence of integers .*'30,2'"),
    ("n_clusters int", _fit(n_clusters=5), InvalidTypeError, r"n_clusters must be a sequence"),
    ("n_clusters empty", _fit(n_clusters=()), InvalidParameterError, r"at least 1"),
    ("n_clusters zero", _fit(n_clusters=(3, 0)), InvalidParameterError, r"n_clusters\[1\]"),
    ("n_clusters float", _fit(n_clusters=(3.0, 2)), InvalidTypeError, r"n_clusters\[0\]"),
    ("one cluster before the last", _fit(n_clusters=(1, 2)), InvalidParameterError,
     r"n_clusters\[0\] must be >= 2 .*collapses everything above it"),
    ("collapse_repeats string", _fit(collapse_repeats="false"), InvalidTypeError,
     r"collapse_repeats must be True or False, got str 'false'"),
    ("collapse_repeats int", _fit(collapse_repeats=0), InvalidTypeError, r"collapse_repeats"),
    ("n_components short", _fit(n_clusters=(3, 2), n_components=(3,)), InvalidParameterError,
     r"n_components has 1 entries"),
    ("n_components zero", _fit(n_components=0), InvalidParameterError, r"n_components"),
    ("embedding unknown", _fit(embedding="pca"), InvalidParameterError, r"embedding .*'pca'"),
    ("clustering unknown", _fit(clustering="dbscan"), InvalidParameterError, r"clustering"),
    ("weighting unknown", _fit(weighting="magic"), InvalidParameterError, r"weighting"),
    ("min_count negative", _fit(min_count=-1), InvalidParameterError, r"min_count .* -1"),
    ("min_count float", _fit(min_count=5.0), InvalidTypeError, r"min_count"),
    ("n_init zero", _fit(n_init=0), InvalidParameterError, r"n_init"),
    ("n_restarts zero", _fit(n_restarts=0), InvalidParameterError, r"n_restarts"),
    ("n_restarts bool", _fit(n_restarts=True), InvalidTypeError, r"n_restarts"),
    ("random_state negative", _fit(random_state=-1), InvalidParameterError, r"random_state"),
    ("random_state string", _fit(random_state="0"), InvalidTypeError, r"random_state"),
    ("check_params without data", lambda: H(weighting="x").check_params(),
     InvalidParameterError, r"weighting"),
    ("negative observations", lambda: H().fit(np.array([0, -3, 1])), SequenceError,
     r"observations must be non-negative integers, got -3"),
    ("ragged episode in fit", lambda: H().fit([[0, 1], [0, [1, 2]]]), SequenceError,
     r"observations: episode 1 must be a 1-D array of integers, got a ragged list"),
    ("ragged episode in transform", lambda: FITTED.transform([[0, [1]], [2, 3]]),
     SequenceError, r"observations: episode 0 must be a 1-D array of integers, got a ragged"),
    ("ragged observations in transform", lambda: FITTED.transform([0, [1, 2]]),
     SequenceError, r"observations must be a 1-D array of integers, got a ragged list"),
    ("one observation", lambda: H().fit(np.array([4])), FitError, r"at least 2 observations"),
    ("float observations", lambda: H().fit(np.array([0.5, 1.0])), InvalidTypeError, r"dtype"),
    ("schedule too long", lambda: H(n_clusters=(2, 2), min_count=0).fit(np.zeros(50, int)),
     FitError, r"supports only 1 level"),
    ("chunk of floats", lambda: H().fit(Chunks([X[:10], np.array([0.5, 1.0])])),
     InvalidTypeError, r"chunk 1 must hold integers, got dtype float64"),
    ("2-D chunk", lambda: H().fit(Chunks([np.zeros((2, 3), int)])), InvalidParameterError,
     r"chunk 0 must be 1-D, got shape \(2, 3\)"),
    ("negative chunk", lambda: H().fit(Chunks([X, np.array([1, -2])])), SequenceError,
     r"chunk 1 must hold non-negative integers, got -2"),
    ("chunks of nothing", lambda: Chunks([]), SequenceError, r"empty sequence"),
    ("chunk source giving nothing", lambda: H().fit(Chunks(lambda: iter([]))), SequenceError,
     r"the chunk source gave no chunk"),
    ("chunk source returning an int", lambda: H().fit(Chunks(lambda: 5)),  # type: ignore[arg-type,return-value]
     InvalidTypeError, r"chunk source must return an iterable of arrays, got int"),
    ("chunk source returning scalars", lambda: H().fit(Chunks(lambda: [1, 2, 3])),
     InvalidParameterError, r"chunk 0 must be 1-D, got shape \(\)"),
    ("chunk source returning an array", lambda: H().fit(Chunks(lambda: X)),
     InvalidTypeError, r"chunk source must return an iterable of arrays, got ndarray"),
    ("chunks from a generator", lambda: Chunks(c for c in [X]),  # type: ignore[arg-type]
     InvalidTypeError, r"Chunks must be re-readable: .* not a one-shot generator"),
    ("chunks of one array", lambda: Chunks(X), InvalidTypeError,
     r"Chunks needs a sequence of arrays or a callable, got a single ndarray"),
    ("chunks of an int", lambda: Chunks(3), InvalidTypeError,  # type: ignore[arg-type]
     r"Chunks needs a sequence of arrays or a callable, got int"),
    ("chunks of one step", lambda: H().fit(Chunks([X[:1], X[:0]])), FitError,
     r"need at least 2 observations to fit, got 1"),
    ("chunk source shorter on a later pass", lambda: H(n_clusters=(3, 2), min_count=0,
                                                      n_restarts=1).fit(_changing(X[:-10])),
     SequenceError, r"Chunks gave other data on pass 2 of fit than on the first: chunk 0 has "
     r"290 steps summing to .*, on the first pass 300 steps"),
    ("chunk source of other symbols on a later pass", lambda: H(
        n_clusters=(3, 2), min_count=0, n_restarts=1).fit(_changing(X + 100)),
     SequenceError, r"pass 2 of fit .*chunk 0 has 300 steps summing to 30750 \(from 100 to "
     r"105\), on the first pass 300 steps summing to 750 \(from 0 to 5\)"),
    ("chunk source with fewer chunks on a later pass", lambda: H(
        n_clusters=(3, 2), min_count=0, n_restarts=1).fit(_changing([X[:100]], [X[:100], X])),
     SequenceError, r"pass 2 of fit .*: it gave 1 chunk\(s\), the first pass 2"),
    ("chunk source with more chunks on a later pass", lambda: H(
        n_clusters=(3, 2), min_count=0, n_restarts=1).fit(_changing([X, X[:5]], [X])),
     SequenceError, r"pass 2 of fit .*: it gave more than the first pass's 1 chunk"),
    ("transform of a float chunk", lambda: FITTED.transform(Chunks([X, X * 0.5])),
     InvalidTypeError, r"chunk 1 must hold integers"),
    ("symbol_counts n_symbols float",
     lambda: counting.symbol_counts(np.array([0, 1]), 2.0), InvalidTypeError, r"n_symbols"),
    ("transition_counts n_nodes 2**64",
     lambda: counting.transition_counts(np.array([0, 1]), 2**64), InvalidParameterError,
     r"n_nodes .* got 18446744073709551616"),
    ("transition_counts n_nodes float",
     lambda: counting.transition_counts(np.array([0, 1]), 2.0), InvalidTypeError, r"n_nodes"),
    ("transition_counts n_nodes None",
     lambda: counting.transition_counts(np.array([0, 1]), None), InvalidTypeError, r"n_nodes"),
    ("transition_counts uint64 above 2**63",
     lambda: counting.transition_counts(np.array([0, 2**63 + 5], dtype=np.uint64), 3),
     SequenceError, r"got 9223372036854775813"),
    ("pair_unit_counts n_pairs 2**64",
     lambda: counting.pair_unit_counts(np.array([0, 1]), np.array([0, 1]), 2**64, 2),
     InvalidParameterError, r"n_pairs .* got 18446744073709551616"),
    ("pair_unit_counts float units",
     lambda: counting.pair_unit_counts(np.array([0, 1]), np.array([0.5, 1.0]), 2, 2),
     InvalidTypeError, r"units must hold integers"),
    ("pair_unit_counts 2-D pairs",
     lambda: counting.pair_unit_counts(np.zeros((2, 2), dtype=np.int64), np.array([0, 1]), 2, 2),
     InvalidParameterError, r"pairs"),
    ("node_occurrences id too large",
     lambda: counting.node_occurrences(np.array([0, 3]), 3), SequenceError,
     r"node ids must be in \[-1, 2\] \(n_nodes = 3\), got 0 to 3"),
    ("node_occurrences id below -1",
     lambda: counting.node_occurrences(np.array([-2, 1]), 3), SequenceError, r"got -2 to 1"),
    ("node_occurrences float ids",
     lambda: counting.node_occurrences(np.array([0.0, 1.0]), 3), InvalidTypeError,
     r"nodes must hold integers"),
    ("prediction units above 2**63",
     lambda: NextObservationModel().fit(np.array([0, 1, 0]),
                                        [np.array([0, 2**63 + 5, 1], dtype=np.uint64)]),
     InvalidParameterError, r"n_units .* got 9223372036854775814"),
    ("coverage no scored step", lambda: metrics.coverage(np.array([0, 1]), np.zeros(2, bool)),
     InvalidParameterError, r"no step to score"),
    ("coverage mask of ints", lambda: metrics.coverage(np.array([0, 1]), np.array([1, 0])),
     InvalidTypeError, r"mask must be a bool array"),
    ("coverage float units", lambda: metrics.coverage(np.array([0.5])), InvalidTypeError,
     r"units must hold integers"),
    ("n_contexts a word", _fit(n_contexts="many"), InvalidTypeError, r"n_contexts must be"),
    ("n_contexts zero", _fit(n_contexts=0), InvalidParameterError, r"n_contexts must be"),
    ("n_contexts too many", _fit(n_contexts=200), InvalidParameterError, r"n_contexts must be"),
    ("max_contexts zero", _fit(max_contexts=0), InvalidParameterError, r"max_contexts"),
    ("context_level above the top", _fit(n_clusters=(4, 2), context_level=2),
     InvalidParameterError, r"context_level must be an integer in \[-2, 1\], got 2"),
    ("context_level beyond the levels the depth rule made", _fit(context_level=8),
     FitError, r"context_level=8 names no level: the depth rule made 2 level\(s\) \(2 of 9 "
     r"levels: .*min_events=5,000.*\); give a context_level in \[-2, 1\]"),
    ("context_level a float", _fit(context_level=1.5), InvalidTypeError, r"context_level"),
    ("context_level an unknown word", _fit(context_level="deep"), InvalidParameterError,
     r"context_level must be one of 'auto', got 'deep'"),
    ("min_dwell below one", _fit(min_dwell=0.5), InvalidParameterError, r"min_dwell"),
    ("min_dwell a string", _fit(min_dwell="50"), InvalidTypeError, r"min_dwell"),
    ("min_events zero", _fit(min_events=0), InvalidParameterError,
     r"min_events must be a positive integer, got 0"),
    ("min_events a float", _fit(min_events=1e3), InvalidTypeError, r"min_events"),
    ("n_jobs zero", _fit(n_jobs=0), InvalidParameterError, r"n_jobs must be an integer >= 1"),
    ("n_jobs a float", _fit(n_jobs=2.0), InvalidTypeError, r"n_jobs"),
]


@pytest.mark.parametrize(("call", "error", "match"), [row[1:] for row in BAD_INPUTS],
                         ids=[row[0] for row in BAD_INPUTS])
def test_bad_input(call: Callable[[], object], error: type[BaseException], match: str) -> None:
    with pytest.raises(error, match=match):
        call()


def test_symbol_counts_of_unsigned_symbols() -> None:
    """Used to raise OverflowError (``np.max(..., initial=-1)`` on uint64)."""
    counts = counting.symbol_counts(np.array([1, 2, 1], dtype=np.uint64))
    assert counts.shape == (3, 3) and counts[1, 2] == 1 and counts[2, 1] == 1


def test_coverage_is_the_share_of_steps_with_a_unit() -> None:
    units = np.array([-1, -1, 0, 1, 1, 0])
    assert metrics.coverage(units) == pytest.approx(4 / 6)
    mask = np.array([True, False, False, True, True, True])
    assert metrics.coverage(units, mask) == pytest.approx(3 / 4)


def test_a_schedule_is_checked_against_memory_before_the_embedding(monkeypatch) -> None:
    # issue #26 row 11: a level's embedding has a column per cluster for each
    # node (zero past the nodes): 100,000 clusters of 6 nodes need 14.4 MB
    monkeypatch.setenv("CONTEXT_DISCOVERY_MEMORY_LIMIT", "1000000")
    with pytest.raises(CapacityError, match=r"n_clusters\[0\]=100000 needs 14\.4 MB \(24 bytes "
                                            r"per node and dimension, 6 nodes at level 0\)"):
        H(n_clusters=(100_000, 2), min_count=0, n_restarts=1).fit(X)
    with pytest.raises(CapacityError, match=r"n_components\[0\]=100000 needs"):
        H(n_clusters=(3, 2), n_components=(100_000, None), min_count=0, n_restarts=1).fit(X)
    # more clusters than nodes, at a sensible size, still fits: one unit per node
    model = H(n_clusters=(50, 2), min_count=0, n_restarts=1).fit(X)
    assert model.levels_[0].n_units == 6 and model.levels_[0].embedding.shape == (6, 50)
