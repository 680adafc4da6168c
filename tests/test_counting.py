"""Sparse transition counting: the Rust-backed context_discovery.counting agrees
with the pure-Python reference on random sequences, gives the known answers on
small cases, and rejects bad input."""

import subprocess
import sys

import numpy as np
import pytest
import reference
import scipy.sparse
from hypothesis import given, settings
from hypothesis import strategies as st

import context_discovery as cd
from context_discovery import counting

DTYPES = [np.uint8, np.uint16, np.int32, np.int64, np.int8, np.uint32, np.uint64]


@st.composite
def sequences(draw, min_size=0):
    """A 1-D array of small symbols (so that pairs repeat) of one of DTYPES."""
    dtype = draw(st.sampled_from(DTYPES))
    n_symbols = draw(st.integers(1, 12))
    values = draw(st.lists(st.integers(0, n_symbols - 1), min_size=min_size, max_size=300))
    if draw(st.booleans()):  # sometimes large symbols, within the dtype and below 2**32
        top = min(int(np.iinfo(dtype).max), 2**32 - 1)
        offset = draw(st.integers(0, top - n_symbols + 1))
        values = [v + offset for v in values]
    return np.array(values, dtype=dtype)


@st.composite
def sequences_with_starts(draw):
    seq = draw(sequences())
    starts = np.array(draw(st.lists(st.booleans(), min_size=len(seq), max_size=len(seq))),
                      dtype=bool)
    return seq, starts


@st.composite
def episode_lists(draw):
    dtype = draw(st.sampled_from(DTYPES))
    n_symbols = draw(st.integers(1, 8))
    episodes = draw(
        st.lists(st.lists(st.integers(0, n_symbols - 1), min_size=0, max_size=60), min_size=1,
                 max_size=6)
    )
    return [np.array(e, dtype=dtype) for e in episodes]


def assert_transitions_equal(got, expected):
    (nodes, pairs), (ref_nodes, ref_pairs) = got, expected
    assert nodes.dtype == np.int64 and pairs.dtype == np.int64
    assert pairs.ndim == 2 and pairs.shape[1] == 2
    np.testing.assert_array_equal(nodes, ref_nodes)
    np.testing.assert_array_equal(pairs, ref_pairs)


def assert_csr_equal(got, expected):
    assert isinstance(got, scipy.sparse.csr_array)
    assert got.shape == expected.shape
    assert got.dtype == np.int64
    assert got.has_canonical_format
    assert np.all(got.data != 0)
    np.testing.assert_array_equal(got.indptr, expected.indptr)
    np.testing.assert_array_equal(got.indices, expected.indices)
    np.testing.assert_array_equal(got.data, expected.data)


def check_all(seq, starts=None):
    """Rust vs reference for the three functions on one input."""
    got = counting.transitions(seq, starts)
    ref = reference.transitions(seq, starts)
    assert_transitions_equal(got, ref)
    nodes, pairs = ref
    assert_csr_equal(counting.transition_counts(got[0], len(pairs)),
                     reference.transition_counts(nodes, len(pairs)))
    for a, b in zip(counting.run_length(seq, starts), reference.run_length(seq, starts),
                    strict=True):
        assert a.dtype == np.int64
        np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------ properties


@settings(max_examples=200, deadline=None)
@given(sequences())
def test_random_sequences(seq):
    check_all(seq)


@settings(max_examples=200, deadline=None)
@given(sequences_with_starts())
def test_random_sequences_with_starts(seq_starts):
    seq, starts = seq_starts
    check_all(seq, starts)


@settings(max_examples=200, deadline=None)
@given(episode_lists())
def test_random_episode_lists(episodes):
    check_all(episodes)
    # A list of episodes is the concatenation with a starts mask at each episode's start.
    seq = np.concatenate(episodes)
    starts = np.array([t == 0 for e in episodes for t in range(len(e))], dtype=bool)
    assert_transitions_equal(counting.transitions(episodes), counting.transitions(seq, starts))
    for a, b in zip(counting.run_length(episodes), counting.run_length(seq, starts), strict=True):
        np.testing.assert_array_equal(a, b)


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.integers(1, 40), st.integers(2049, 6000)).flatmap(
    lambda n: st.tuples(st.just(n), st.lists(st.integers(-1, n - 1), max_size=300))))
def test_random_node_sequences(n_nodes_and_nodes):
    n_nodes, nodes = n_nodes_and_nodes
    nodes = np.array(nodes, dtype=np.int64)
    assert_csr_equal(counting.transition_counts(nodes, n_nodes),
                     reference.transition_counts(nodes, n_nodes))


UNIT_DTYPES = [np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint64]


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(UNIT_DTYPES), st.one_of(st.integers(1, 30), st.integers(150_000, 200_000)),
       st.integers(1, 40), st.integers(0, 300), st.randoms(use_true_random=False))
def test_random_pair_unit_counts(dtype, n_pairs, n_units, n, rnd):
    # n_pairs * n_units above 2**22 takes the sorted path instead of the dense table
    low = -1 if np.issubdtype(dtype, np.signedinteger) else 0
    pairs = np.array([rnd.randint(-1, n_pairs - 1) for _ in range(n)], dtype=np.int64)
    units = np.array([rnd.randint(low, n_units - 1) for _ in range(n)], dtype=dtype)
    got = counting.pair_unit_counts(pairs, units, n_pairs, n_units)
    ref = reference.pair_unit_counts(pairs, units, n_pairs, n_units)
    for a, b in zip(got, ref, strict=True):
        assert a.dtype == np.int64
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("n, n_nodes", [(0, 3), (10, 4), (3_000_000, 7), (2_500_000, 2_000_000)])
def test_node_occurrences_is_the_bincount_of_the_valid_ids(n, n_nodes):
    # above 2**20 ids it counts in pieces (of n_nodes when that is larger)
    nodes = np.random.default_rng(n).integers(-1, n_nodes, n)
    expected = np.bincount(nodes[nodes >= 0], minlength=n_nodes)
    got = counting.node_occurrences(nodes, n_nodes)
    assert got.dtype == np.int64 and got.shape == (n_nodes,)
    np.testing.assert_array_equal(got, expected)


def test_pair_unit_counts_known():
    pairs = np.array([0, 2, 2, -1, 1, 2, 0])
    units = np.array([1, 0, 0, 1, -1, 0, 1], dtype=np.int8)
    for impl in (counting, reference):
        codes, counts = impl.pair_unit_counts(pairs, units, 3, 2)
        assert codes.tolist() == [1, 4] and counts.tolist() == [2, 3]


@settings(max_examples=100, deadline=None)
@given(sequences(min_size=1))
def test_invariants(seq):
    nodes, pairs = counting.transitions(seq)
    assert len(nodes) == len(seq) - 1
    # Every node decodes back to its pair; pairs are unique and sorted.
    np.testing.assert_array_equal(pairs[nodes], np.stack([seq[:-1], seq[1:]], axis=1))
    assert len(np.unique(pairs, axis=0)) == len(pairs)
    assert np.all(np.lexsort(pairs.T[::-1]) == np.arange(len(pairs)))
    counts = counting.transition_counts(nodes, len(pairs))
    assert counts.sum() == max(len(nodes) - 1, 0)
    values, first = counting.run_length(seq)
    np.testing.assert_array_equal(seq[first], values)
    np.testing.assert_array_equal(np.repeat(values, np.diff(np.append(first, len(seq)))), seq)


@st.composite
def lookup_cases(draw):
    """A sequence (with a starts mask, or a list of episodes, or neither) and a pair
    table: a random subset of the pairs it contains plus pairs it does not."""
    kind = draw(st.sampled_from(["plain", "starts", "episodes"]))
    if kind == "episodes":
        seq, starts = draw(episode_lists()), None
        flat = np.concatenate(seq)
    elif kind == "starts":
        seq, starts = draw(sequences_with_starts())
        flat = seq
    else:
        seq, starts = draw(sequences()), None
        flat = seq
    seen = sorted({(int(a), int(b)) for a, b in zip(flat[:-1], flat[1:], strict=True)})
    keep = draw(st.lists(st.booleans(), min_size=len(seen), max_size=len(seen)))
    lo = int(flat.min()) if flat.size else 0
    symbol = st.integers(max(lo - 2, 0), min(lo + 14, 2**32 - 1))
    unseen = draw(st.lists(st.tuples(symbol, symbol), max_size=12))
    table = sorted({p for p, k in zip(seen, keep, strict=True) if k} | set(unseen))
    dtype = draw(st.sampled_from([np.int64, np.uint32, np.uint64]))
    pairs = np.array(table, dtype=dtype).reshape(len(table), 2)
    return seq, pairs, starts


@settings(max_examples=300, deadline=None)
@given(lookup_cases())
def test_random_lookups(case):
    seq, pairs, starts = case
    got = counting.lookup_transitions(seq, pairs, starts)
    ref = reference.lookup_transitions(seq, pairs, starts)
    assert got.dtype == np.int64 and got.shape == ref.shape
    np.testing.assert_array_equal(got, ref)


@settings(max_examples=200, deadline=None)
@given(st.one_of(sequences().map(lambda s: (s, None)), sequences_with_starts(),
                 episode_lists().map(lambda e: (e, None))))
def test_lookup_of_own_pairs_gives_the_nodes(seq_starts):
    seq, starts = seq_starts
    nodes, pairs = counting.transitions(seq, starts)
    np.testing.assert_array_equal(counting.lookup_transitions(seq, pairs, starts), nodes)
    np.testing.assert_array_equal(reference.lookup_transitions(seq, pairs, starts), nodes)


# ------------------------------------------------------------------ known answers


@pytest.mark.parametrize("dtype", DTYPES)
def test_transitions_known(dtype):
    seq = np.array([0, 1, 0, 1, 1], dtype=dtype)
    for impl in (counting, reference):
        nodes, pairs = impl.transitions(seq)
        assert nodes.tolist() == [0, 1, 0, 2]
        assert pairs.tolist() == [[0, 1], [1, 0], [1, 1]]


def test_transitions_known_unsorted_symbols():
    for impl in (counting, reference):
        nodes, pairs = impl.transitions(np.array([2, 0, 2, 0, 1]))
        assert pairs.tolist() == [[0, 1], [0, 2], [2, 0]]
        assert nodes.tolist() == [2, 1, 2, 0]


def test_transitions_known_with_starts_and_episodes():
    seq = np.array([0, 1, 0, 1, 1])
    starts = np.array([True, False, True, False, False])
    for impl in (counting, reference):
        for nodes, pairs in (impl.transitions(seq, starts),
                             impl.transitions([np.array([0, 1]), np.array([0, 1, 1])])):
            assert nodes.tolist() == [0, -1, 0, 1]
            assert pairs.tolist() == [[0, 1], [1, 1]]


def test_starts_first_element_is_irrelevant():
    seq = np.array([3, 3, 4])
    for impl in (counting, reference):
        a = impl.transitions(seq, np.array([True, False, False]))
        b = impl.transitions(seq, np.array([False, False, False]))
        assert_transitions_equal(a, b)


def test_transition_counts_known():
    nodes = np.array([0, 1, 1, -1, 1, 0, 1, 2])
    expected = np.array([[0, 2, 0], [1, 1, 1], [0, 0, 0]])
    for impl in (counting, reference):
        counts = impl.transition_counts(nodes, 3)
        assert isinstance(counts, scipy.sparse.csr_array)
        assert counts.dtype == np.int64 and counts.has_canonical_format
        np.testing.assert_array_equal(counts.toarray(), expected)
        assert counts.nnz == 4


def test_transition_counts_of_transitions():
    nodes, pairs = counting.transitions(np.array([0, 1, 0, 1, 1]))
    counts = counting.transition_counts(nodes, len(pairs))
    # (0,1)->(1,0)->(0,1)->(1,1)
    np.testing.assert_array_equal(counts.toarray(), [[0, 1, 1], [1, 0, 0], [0, 0, 0]])


@pytest.mark.parametrize("dtype", [np.uint32, np.int64, np.uint64])
def test_symbols_near_the_limit(dtype):
    # The largest symbols allowed (2**32 - 1): pair codes a * k + b need all 64 bits.
    top = 2**32 - 1
    seq = np.array([top, 0, top, top - 1, top], dtype=dtype)
    for impl in (counting, reference):
        nodes, pairs = impl.transitions(seq)
        assert pairs.tolist() == [[0, top], [top - 1, top], [top, 0], [top, top - 1]]
        assert nodes.tolist() == [2, 0, 3, 1]
        values, first = impl.run_length(seq)
        assert values.tolist() == seq.tolist() and first.tolist() == [0, 1, 2, 3, 4]


def test_lookup_transitions_known():
    pairs = np.array([[0, 1], [1, 1], [2, 0], [7, 7]])
    seq = np.array([2, 0, 1, 1, 0, 2], dtype=np.uint8)
    starts = np.array([False, False, True, False, False, False])
    for impl in (counting, reference):
        assert impl.lookup_transitions(seq, pairs).tolist() == [2, 0, 1, -1, -1]
        assert impl.lookup_transitions(seq, pairs, starts).tolist() == [2, -1, 1, -1, -1]
        episodes = [seq[:2], seq[2:]]
        assert impl.lookup_transitions(episodes, pairs).tolist() == [2, -1, 1, -1, -1]
        assert impl.lookup_transitions(seq, np.zeros((0, 2), dtype=np.int64)).tolist() == [-1] * 5
        assert impl.lookup_transitions(seq[:1], pairs).shape == (0,)
        assert impl.lookup_transitions(seq[:0], pairs).dtype == np.int64
        # Not C-contiguous, other integer dtypes and an empty float table are fine.
        wide = np.asfortranarray(np.array([[0, 1, 9], [1, 1, 9], [2, 0, 9]], dtype=np.int32))
        assert impl.lookup_transitions(seq, wide[:, :2]).tolist() == [2, 0, 1, -1, -1]
        assert impl.lookup_transitions(seq, np.zeros((0, 2))).tolist() == [-1] * 5


@pytest.mark.parametrize("dtype", [np.uint32, np.int64, np.uint64])
def test_lookup_symbols_near_the_limit(dtype):
    top = 2**32 - 1
    seq = np.array([top, 0, top, top - 1, top], dtype=dtype)
    pairs = np.array([[0, top], [top - 1, top], [top, top - 1]], dtype=dtype)
    for impl in (counting, reference):
        assert impl.lookup_transitions(seq, pairs).tolist() == [-1, 0, 2, 1]


def test_run_length_known():
    for impl in (counting, reference):
        values, first = impl.run_length(np.array([3, 3, 1, 1, 1, 3], dtype=np.uint16))
        assert values.tolist() == [3, 1, 3] and first.tolist() == [0, 2, 5]
        assert values.dtype == np.int64 and first.dtype == np.int64
        starts = np.array([True, False, False, True, False, False])
        values, first = impl.run_length(np.array([3, 3, 1, 1, 1, 3]), starts)
        assert values.tolist() == [3, 1, 1, 3] and first.tolist() == [0, 2, 3, 5]
        values, first = impl.run_length([np.array([1, 1]), np.array([1, 2])])
        assert values.tolist() == [1, 1, 2] and first.tolist() == [0, 2, 3]


@pytest.mark.parametrize("seq", [np.array([], dtype=np.int64), np.array([5], dtype=np.uint8)])
def test_short_sequences(seq):
    for impl in (counting, reference):
        nodes, pairs = impl.transitions(seq)
        assert nodes.shape == (0,) and pairs.shape == (0, 2)
        assert impl.transition_counts(nodes, 0).shape == (0, 0)
        values, first = impl.run_length(seq)
        assert values.tolist() == seq.tolist() and first.tolist() == list(range(len(seq)))
        starts = np.ones(len(seq), dtype=bool)
        nodes, pairs = impl.transitions(seq, starts)
        assert nodes.shape == (0,) and pairs.shape == (0, 2)
        values, first = impl.run_length(seq, starts)
        assert values.tolist() == seq.tolist()
        nodes, pairs = impl.transitions([seq])
        assert nodes.shape == (0,) and pairs.shape == (0, 2)


def test_large_sequence_matches_numpy():
    rng = np.random.default_rng(0)
    seq = rng.integers(0, 50, size=200_000).astype(np.uint16)
    nodes, pairs = counting.transitions(seq)
    codes = seq[:-1].astype(np.int64) * 50 + seq[1:]
    unique, inverse = np.unique(codes, return_inverse=True)
    np.testing.assert_array_equal(pairs, np.stack([unique // 50, unique % 50], axis=1))
    np.testing.assert_array_equal(nodes, inverse)
    counts = counting.transition_counts(nodes, len(pairs))
    dense = np.zeros((len(pairs), len(pairs)), dtype=np.int64)
    np.add.at(dense, (nodes[:-1], nodes[1:]), 1)
    np.testing.assert_array_equal(counts.toarray(), dense)


# ------------------------------------------------------------------ bad input

IMPLS = pytest.mark.parametrize("impl", [counting, reference], ids=["rust", "reference"])


@IMPLS
@pytest.mark.parametrize("func", ["transitions", "run_length"])
def test_negative_values_rejected(impl, func):
    with pytest.raises(ValueError, match=r"\[0, 2\*\*32 - 1\]"):
        getattr(impl, func)(np.array([1, 2, -3], dtype=np.int32))


@IMPLS
@pytest.mark.parametrize("func", ["transitions", "run_length"])
def test_2d_rejected(impl, func):
    with pytest.raises(ValueError, match="1-D"):
        getattr(impl, func)(np.zeros((3, 2), dtype=np.int64))


@IMPLS
@pytest.mark.parametrize("func", ["transitions", "run_length"])
def test_float_rejected(impl, func):
    with pytest.raises(TypeError, match="integer"):
        getattr(impl, func)(np.array([0.0, 1.0, 2.0]))


@IMPLS
@pytest.mark.parametrize("func", ["transitions", "run_length"])
@pytest.mark.parametrize(
    "starts",
    [np.array([True, False]), np.array([True, False, False, False]), np.zeros((3, 1), dtype=bool),
     np.array([1, 0, 0])],
    ids=["short", "long", "2-D", "int"],
)
def test_bad_starts_rejected(impl, func, starts):
    with pytest.raises(ValueError, match="starts"):
        getattr(impl, func)(np.array([0, 1, 2]), starts)


@IMPLS
def test_episodes_and_starts_together_rejected(impl):
    with pytest.raises(ValueError, match="starts"):
        impl.transitions([np.array([0, 1]), np.array([1])], np.array([True, False, True]))


@IMPLS
@pytest.mark.parametrize("n_nodes", [-1])  # wrong types: tests/test_bad_inputs_learning.py
def test_bad_n_nodes_rejected(impl, n_nodes):
    with pytest.raises(ValueError, match="n_nodes"):
        impl.transition_counts(np.array([0, 1]), n_nodes)


@IMPLS
def test_symbols_too_large_rejected(impl):
    with pytest.raises(ValueError, match=r"\[0, 2\*\*32 - 1\]"):
        impl.transitions(np.array([0, 2**32], dtype=np.uint64))


@IMPLS
def test_plain_list_of_ints_is_one_sequence(impl):
    nodes, pairs = impl.transitions([0, 1, 0])
    assert nodes.tolist() == [0, 1] and pairs.tolist() == [[0, 1], [1, 0]]


@IMPLS
def test_empty_episodes_are_skipped(impl):
    a = impl.transitions([np.array([0, 1]), np.array([], dtype=np.int64), np.array([1, 1])])
    b = impl.transitions([np.array([0, 1]), np.array([1, 1])])
    assert_transitions_equal(a, b)


@IMPLS
@pytest.mark.parametrize("func", ["transitions", "run_length"])
def test_bad_episode_rejected(impl, func):
    with pytest.raises(ValueError, match=r"\[0, 2\*\*32 - 1\]"):
        getattr(impl, func)([np.array([0, 1]), np.array([2, -1])])
    # Not all items 1-D: not a list of episodes, and not a 1-D sequence either.
    with pytest.raises(ValueError):
        getattr(impl, func)([np.array([0, 1]), np.zeros((2, 2), dtype=np.int64)])
    with pytest.raises(ValueError, match="1-D"):
        getattr(impl, func)([np.zeros((2, 2), dtype=np.int64), np.zeros((2, 2), dtype=np.int64)])


@IMPLS
@pytest.mark.parametrize("bad", [3, 7, -2])
def test_node_ids_out_of_range_rejected(impl, bad):
    with pytest.raises(ValueError, match="node"):
        impl.transition_counts(np.array([0, 1, bad, 2]), 3)


@IMPLS
def test_transition_counts_2d_rejected(impl):
    with pytest.raises(ValueError, match="1-D"):
        impl.transition_counts(np.zeros((2, 2), dtype=np.int64), 3)


@IMPLS
@pytest.mark.parametrize(
    "pairs, error, match",
    [
        (np.array([0, 1]), ValueError, r"\(m, 2\)"),
        (np.zeros((2, 3), dtype=np.int64), ValueError, r"\(m, 2\)"),
        (np.zeros((1, 2, 2), dtype=np.int64), ValueError, r"\(m, 2\)"),
        (np.array([[0.0, 1.0]]), TypeError, "integer"),
        (np.array([[0, 1], [-1, 2]]), ValueError, r"\[0, 2\*\*32 - 1\]; row 1"),
        (np.array([[0, 2**32]]), ValueError, r"\[0, 2\*\*32 - 1\]; row 0"),
        (np.array([[2**63, 0]], dtype=np.uint64), ValueError, r"\[0, 2\*\*32 - 1\]"),
        (np.array([[0, 2], [0, 1]]), ValueError, r"strictly increasing.*row 1 \(0, 1\)"),
        (np.array([[1, 0], [0, 5]]), ValueError, "strictly increasing"),
        (np.array([[0, 1], [0, 1]]), ValueError, "strictly increasing"),
    ],
    ids=["1-D", "3-columns", "3-D", "float", "negative", "too-large", "uint64-wrap",
         "unsorted-second", "unsorted-first", "duplicate"],
)
def test_bad_pair_tables_rejected(impl, pairs, error, match):
    with pytest.raises(error, match=match):
        impl.lookup_transitions(np.array([0, 1, 0]), pairs)


@IMPLS
def test_lookup_bad_sequence_rejected(impl):
    pairs = np.array([[0, 1]])
    with pytest.raises(ValueError, match=r"\[0, 2\*\*32 - 1\]"):
        impl.lookup_transitions(np.array([0, -1]), pairs)
    with pytest.raises(TypeError, match="integer"):
        impl.lookup_transitions(np.array([0.0, 1.0]), pairs)
    with pytest.raises(ValueError, match="1-D"):
        impl.lookup_transitions(np.zeros((2, 2), dtype=np.int64), pairs)
    with pytest.raises(ValueError, match="starts"):
        impl.lookup_transitions(np.array([0, 1, 0]), pairs, np.array([True, False]))
    with pytest.raises(ValueError, match="starts"):
        impl.lookup_transitions([np.array([0, 1])], pairs, np.array([True, False]))


@pytest.mark.parametrize(
    "call",
    ["transition_counts(np.array([0, 1]), 2**40)",
     "transition_counts(np.array([2**33, 2**33 + 1, 5]), 2**33 + 2)"],
)
def test_huge_n_nodes_is_an_error_not_an_abort(call):
    # A matrix too large to allocate must raise (MemoryError or ValueError), never abort
    # the interpreter; run in a subprocess so that an abort cannot take pytest down.
    code = (
        "import numpy as np\n"
        "from context_discovery import counting\n"
        "try:\n"
        f"    counting.{call}\n"
        "except (MemoryError, ValueError) as err:\n"
        "    print('MemoryError' if isinstance(err, MemoryError) else 'ValueError')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() in ("MemoryError", "ValueError")


def test_symbol_counts_counts_symbol_pairs():
    counts = counting.symbol_counts(np.array([0, 2, 0, 2, 2]), 4)
    assert counts.shape == (4, 4)
    expected = np.zeros((4, 4))
    expected[0, 2], expected[2, 0], expected[2, 2] = 2, 1, 1
    np.testing.assert_array_equal(counts.toarray(), expected)
    assert counting.symbol_counts(np.array([1, 0])).shape == (2, 2)


@IMPLS
@pytest.mark.parametrize("pairs, units", [([0, 3], [0, 0]), ([0, -2], [0, 0]),
                                          ([0, 1], [0, 2]), ([0, 1], [0, -2]), ([0], [0, 1])],
                         ids=["pair-high", "pair-low", "unit-high", "unit-low", "lengths"])
def test_pair_unit_counts_out_of_range_rejected(impl, pairs, units):
    with pytest.raises(ValueError, match="pair|unit|length"):
        impl.pair_unit_counts(np.array(pairs), np.array(units), 3, 2)


@pytest.mark.parametrize("dtype", DTYPES)
def test_as_episodes_reads_an_array_in_place(dtype):
    x = np.array([3, 1, 4, 1, 5], dtype=dtype)
    episodes = counting.as_episodes(x)
    assert episodes.symbols is x  # the caller's array, in its own dtype: no copy
    assert episodes.starts.dtype == bool and episodes.starts.tolist() == [True] + [False] * 4
    assert episodes.n_steps == 5 and episodes.within().tolist() == [True] * 4
    assert counting.as_episodes(episodes) is episodes  # checked already: as it is


def test_as_episodes_joins_a_list_of_episodes():
    episodes = counting.as_episodes([np.array([0, 1], np.uint8), np.array([], np.uint8),
                                     np.array([2, 2, 0], np.uint8)])
    assert episodes.symbols.tolist() == [0, 1, 2, 2, 0]
    assert episodes.starts.tolist() == [True, False, True, False, False]
    assert episodes.within().tolist() == [True, False, True, True]
    # as_sequence, its check, still marks only the starts after the first
    assert counting.as_sequence([np.array([0, 1]), np.array([2])])[1].tolist() == [
        False, False, True]


def test_as_episodes_of_chunks_is_one_episode():
    episodes = counting.as_episodes(cd.Chunks([np.array([1, 2]), np.array([3])]))
    assert episodes.symbols.tolist() == [1, 2, 3]
    assert episodes.starts.tolist() == [True, False, False]
    assert counting.as_episodes(np.array([], np.int64)).starts.shape == (0,)


def test_the_public_functions_do_not_change_a_mask_they_are_given():
    starts = np.array([False, False, True, False])
    counting.transitions(np.array([0, 1, 0, 1]), starts)
    assert starts.tolist() == [False, False, True, False]


def test_a_read_only_mask_is_read_not_written():
    starts = np.array([True, False, True])
    starts.setflags(write=False)
    assert counting.run_length(np.array([1, 1, 1]), starts)[1].tolist() == [0, 2]
    unmarked = np.array([False, False, True])
    unmarked.setflags(write=False)
    assert counting.run_length(np.array([1, 1, 1]), unmarked)[1].tolist() == [0, 2]
