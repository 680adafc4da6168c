"""The Rust core called directly: error classes and messages, the memory
guard, races with another thread changing inputs, label propagation, and the
golden walks (bit-identical)."""

import hashlib
import threading
import time

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from propagation_reference import propagate_units_reference

from context_discovery import _native, errors
from context_discovery.worlds import FourRooms, RoomsWorld

Y = np.array([[1, 0, 1], [0, 1, 0], [0, 1, 0]], dtype=bool)
S = np.array([[0, 1, 1], [1, 1, 0]], dtype=bool)


def rooms_args(world: RoomsWorld):
    return (
        world.size,
        world.corridor_length,
        [list(s) for s in world.shapes],
        list(world.room_types),
        world.n_objects,
        world.max_attempts,
    )


def walk(walker, n):
    obs = np.empty(n, np.uint16)
    pos = np.empty((n, 2), np.int16)
    ctx = np.empty(n, np.int8)
    rid = np.empty(n, np.int32)
    walker.fill(obs, pos, ctx, rid)
    h = hashlib.sha256()
    for a, dt in ((obs, "<u2"), (pos, "<i2"), (ctx, "i1"), (rid, "<i4")):
        h.update(np.ascontiguousarray(a, dtype=dt).tobytes())
    return h.hexdigest()


# ------------------------------------------------------------------ golden walks
def test_golden_rooms_walks_are_unchanged():
    w = _native.Walker.rooms(*rooms_args(RoomsWorld()), "neighborhood", None, 2016)
    assert walk(w, 30_000) == "ff07835bd9adb633e3fd387625a9638f9bcf2589cfc37cf1b4a5f2c56248ac99"
    small = RoomsWorld(size=14, n_objects=3)
    w = _native.Walker.rooms(*rooms_args(small), "neighborhood", None, 3)
    assert walk(w, 20_000) == "c904ca138e9314742f318d3011ffb04281934d4110949cc2276644f360a7e146"


def test_golden_fourrooms_walk_is_unchanged():
    world = FourRooms()
    w = _native.Walker.grid(world.layout, world.contexts, "position", None, 1)
    assert walk(w, 10_000) == "0ae68216707c1cf935db5d5734b6f95cda542e365af73ed20869955108665f95"


# ------------------------------------------------------------------ errors
def open_map():
    layout = np.ones((5, 6), dtype=bool)
    layout[1:4, 1:5] = False
    return layout, np.zeros((5, 6), dtype=np.int8)


def test_grid_errors_are_world_errors_naming_the_cell():
    layout, ctx = open_map()
    layout[0, 3] = False
    for call in (
        lambda: _native.validate_grid(layout, ctx),
        lambda: _native.Walker.grid(layout, ctx, "neighborhood", None, 0),
    ):
        with pytest.raises(errors.WorldError) as err:
            call()
        assert str(err.value) == (
            "the map needs walls all around: cell (row 0, column 3) on the border is free"
        )
    layout, ctx = open_map()
    _native.validate_grid(layout, ctx)  # a good map passes
    with pytest.raises(errors.WorldError, match=r"^the map has no free cell$"):
        _native.validate_grid(np.ones((5, 6), bool), ctx)
    with pytest.raises(errors.WorldError, match=r"at least 3x3, got 2x6"):
        _native.validate_grid(np.ones((2, 6), bool), np.zeros((2, 6), np.int8))
    with pytest.raises(errors.WorldError, match=r"at most 32767, got 3x32768"):
        _native.validate_grid(
            np.broadcast_to(np.True_, (3, 32768)), np.broadcast_to(np.int8(0), (3, 32768))
        )
    with pytest.raises(errors.WorldError, match=r"layout's shape \(5, 6\), got \(5, 5\)"):
        _native.validate_grid(layout, np.zeros((5, 5), np.int8))
    bad = ctx.copy()
    bad[2, 1] = -5
    with pytest.raises(errors.WorldError, match=r"cell \(row 2, column 1\) has -5"):
        _native.validate_grid(layout, bad)
    with pytest.raises(errors.InvalidTypeError, match="layout must be a 2-D bool array"):
        _native.validate_grid(layout.astype(np.int8), ctx)
    with pytest.raises(errors.WorldError, match=r"start \(row 0, column 0\) is not a free cell"):
        _native.Walker.grid(layout, ctx, "neighborhood", (0, 0), 0)
    with pytest.raises(errors.InvalidParameterError, match="unknown observation model"):
        _native.Walker.grid(layout, ctx, "colour", None, 0)
    assert _native.MAX_SIDE == 2**15 - 1


def test_rooms_errors_name_values_and_room_types():
    args = (50, 3, [[Y], [S]], ["y", "s"], 20, 1000)
    _native.validate_rooms(*args)
    sets, names = [[Y], [S]], ["y", "s"]
    cases = [
        ((6, 3, sets, names, 20, 1000), "size must be in [7, 32703], got 6"),
        ((50, 65, sets, names, 20, 1000), "corridor_length must be in [1, 64], got 65"),
        ((50, 3, sets, names, -1, 1000), "n_objects must be in [0, 1000000], got -1"),
        ((50, 3, sets, names, 20, 0), "max_attempts must be in [1, 10000000], got 0"),
        ((50, 3, [], [], 20, 1000), "object_sets must name 1 to 127 room types, got 0"),
    ]
    for bad, message in cases:
        with pytest.raises(errors.InvalidParameterError) as err:
            _native.validate_rooms(*bad)
        assert str(err.value) == message
    with pytest.raises(errors.WorldError) as err:
        _native.validate_rooms(7, 3, [[Y], [np.ones((4, 1), bool)]], ["y", "s"], 1, 10)
    assert str(err.value) == (
        "object '#\\n#\\n#\\n#' of room type 's' (4x1) does not fit in a room of size 7: "
        "objects must keep a free cell to every wall"
    )
    with pytest.raises(errors.WorldError, match=r"^room type 's' has no object shape$"):
        _native.validate_rooms(50, 3, [[Y], []], ["y", "s"], 1, 10)
    with pytest.raises(errors.WorldError) as err:
        _native.generate_room(8, 3, [[Y], [S]], ["y", "s"], 50, 100, 1, 0)
    assert "in a room of type 1 ('s') after 100 attempts" in str(err.value)
    with pytest.raises(errors.WorldError, match=r"room of type \d \('[ys]'\)"):
        _native.Walker.rooms(8, 3, [[Y], [S]], ["y", "s"], 50, 100, "neighborhood", None, 0)
    with pytest.raises(errors.InvalidParameterError, match=r"room_type must be in \[0, 1\], got 2"):
        _native.generate_room(*args, 2, 0)
    with pytest.raises(errors.InvalidTypeError, match=r"object_sets\[0\]\[0\] must be"):
        _native.validate_rooms(50, 3, [[Y.astype(int)]], ["y"], 1, 10)


def test_sequence_errors():
    with pytest.raises(errors.SequenceError) as err:
        _native.transitions(np.array([1, -3]))
    assert str(err.value) == (
        "symbols must be integers in [0, 2**32 - 1]; element 1 (-3) is out of range"
    )
    with pytest.raises(errors.SequenceError, match="seq must be C-contiguous"):
        _native.run_length(np.arange(10)[::2])
    with pytest.raises(errors.InvalidTypeError, match="seq must be a 1-D array of an integer"):
        _native.transitions(np.zeros(3))
    with pytest.raises(errors.SequenceError, match=r"pairs must have shape \(m, 2\), got \(1, 3\)"):
        _native.lookup_transitions(np.arange(3), np.zeros((1, 3), np.int64))
    with pytest.raises(errors.SequenceError, match="starts has 2 elements"):
        _native.run_length(np.arange(3), np.zeros(2, bool))
    with pytest.raises(errors.SequenceError, match="element 1 is 5"):
        _native.transition_counts(np.array([0, 5]), 2)
    with pytest.raises(errors.InvalidParameterError, match="n_nodes must be at least 0"):
        _native.transition_counts(np.array([0, 1]), -1)
    with pytest.raises(errors.InvalidParameterError, match="must be C-contiguous"):
        w = _native.Walker.rooms(50, 3, [[Y], [S]], ["y", "s"], 20, 1000, "position", None, 0)
        obs = np.empty(20, np.uint16)[::2]
        w.fill(obs, np.empty((10, 2), np.int16), np.empty(10, np.int8), np.empty(10, np.int32))


# ------------------------------------------------------------------ memory
def test_huge_worlds_raise_capacity_errors(monkeypatch):
    # The guard uses MemAvailable; the variable lowers it so the test does not
    # depend on the machine (these worlds need 19 GB and 7 GB).
    monkeypatch.setenv("CONTEXT_DISCOVERY_MEMORY_LIMIT", str(2**29))
    world = RoomsWorld(size=32703, n_objects=1)
    with pytest.raises(errors.CapacityError) as err:
        _native.Walker.rooms(*rooms_args(world), "neighborhood", None, 0)
    assert "the tables of a 32707x32703 map" in str(err.value)
    assert str(32707 * 32703 * 18) in str(err.value)
    assert isinstance(err.value, MemoryError)
    layout = np.broadcast_to(np.True_, (20000, 20000))
    ctx = np.broadcast_to(np.int8(0), (20000, 20000))
    with pytest.raises(errors.CapacityError, match="the tables of a 20000x20000 map"):
        _native.Walker.grid(layout, ctx, "neighborhood", None, 0)
    with pytest.raises(errors.CapacityError, match="the occupancy of a 32707x32703 map"):
        _native.generate_room(*rooms_args(world), 0, 0)


def test_tables_larger_than_the_machine_are_refused():
    # 2**59 values of 8 bytes: below isize::MAX, above any MemAvailable.
    with pytest.raises(errors.CapacityError, match="the generator's values"):
        _native.rng_first_values(0, 2**59)
    with pytest.raises(errors.CapacityError):
        _native.rng_first_values(0, 2**62)


# ------------------------------------------------------------------ races
TOP = 2**31


def check_transitions(seq_len, nodes, pairs):
    m = pairs.shape[0]
    assert set(np.unique(pairs)) <= {0, TOP}
    codes = pairs[:, 0] * 2**32 + pairs[:, 1]
    assert np.all(np.diff(codes) > 0)
    assert nodes.shape == (seq_len - 1,) and nodes.min() >= 0 and nodes.max() < m
    # Consecutive pairs share a symbol: the result of one per-element state.
    assert np.array_equal(pairs[nodes[:-1], 1], pairs[nodes[1:], 0])
    assert np.unique(nodes).size == m


def test_inputs_changed_by_another_thread_never_panic():
    rng = np.random.default_rng(0)
    n = 2_000_000
    seq = rng.choice(np.array([0, TOP], dtype=np.int64), n)
    all_pairs = np.array([[0, 0], [0, TOP], [TOP, 0], [TOP, TOP]], dtype=np.int64)
    stop = threading.Event()

    def flip():
        i = 0
        while not stop.is_set():
            sl = slice(i % 5, None, 5)
            seq[sl] = TOP - seq[sl]
            i += 1

    flipper = threading.Thread(target=flip, daemon=True)
    flipper.start()
    outcomes = {"ok": 0, "error": 0}
    deadline = time.monotonic() + 4.0
    try:
        while time.monotonic() < deadline:
            for name in ("transitions", "lookup", "run_length", "counts"):
                try:
                    if name == "transitions":
                        check_transitions(n, *_native.transitions(seq))
                    elif name == "lookup":
                        nodes = _native.lookup_transitions(seq, all_pairs)
                        assert nodes.min() >= 0 and nodes.max() < 4
                        assert np.array_equal(all_pairs[nodes[:-1], 1], all_pairs[nodes[1:], 0])
                    elif name == "run_length":
                        values, first = _native.run_length(seq)
                        assert set(np.unique(values)) <= {0, TOP}
                        assert np.all(values[1:] != values[:-1])
                        assert first[0] == 0 and np.all(np.diff(first) > 0) and first[-1] < n
                    else:
                        indptr, indices, data = _native.transition_counts(seq, 2)
                        # Only reached if the whole array was read as 0/1 values.
                        assert data.sum() == n - 1 and indptr[-1] == data.size
                    outcomes["ok"] += 1
                except errors.ContextDiscoveryError:
                    outcomes["error"] += 1
                except BaseException as exc:  # a PanicException would land here
                    assert isinstance(exc, Exception) and not isinstance(
                        exc, errors.InternalError
                    ), repr(exc)
                    raise
    finally:
        stop.set()
        flipper.join(timeout=5)
    assert outcomes["ok"] >= 3, outcomes


# ------------------------------------------------------------------ labels
def native_propagate(counts, labels):
    sym = sp.csr_array(counts + counts.T).tocsr()
    return _native.propagate_labels(
        sym.indptr, sym.indices, sym.data.astype(np.float64), labels.astype(np.int64)
    )


@settings(max_examples=300, deadline=None)
@given(
    n=st.integers(1, 25),
    edges=st.lists(
        st.tuples(st.integers(0, 24), st.integers(0, 24), st.integers(1, 3)), max_size=60
    ),
    labels=st.lists(st.integers(-1, 3), min_size=25, max_size=25),
)
def test_propagate_labels_equals_the_reference(n, edges, labels):
    rows = [a % n for a, _, _ in edges]
    cols = [b % n for _, b, _ in edges]
    vals = [float(w) for _, _, w in edges]
    counts = sp.csr_array(sp.coo_array((vals, (rows, cols)), shape=(n, n)))
    lab = np.array(labels[:n], dtype=np.int64)
    expected = propagate_units_reference(counts, lab)
    got = native_propagate(counts, lab)
    assert got.dtype == np.int64
    assert np.array_equal(got, expected), (got, expected)


def test_propagate_labels_is_linear_on_a_chain():
    n = 1_000_000
    counts = sp.csr_array((np.ones(n - 1), (np.arange(n - 1), np.arange(1, n))), shape=(n, n))
    labels = np.full(n, -1, dtype=np.int64)
    labels[0], labels[-1] = 1, 0
    start = time.monotonic()
    out = native_propagate(counts, labels)
    assert time.monotonic() - start < 5.0
    assert out[: n // 2].tolist() == [1] * (n // 2) and out[n // 2 :].tolist() == [0] * (n // 2)


def test_propagate_labels_rejects_malformed_matrices():
    with pytest.raises(errors.SequenceError, match="indptr has 2 entries"):
        _native.propagate_labels(
            np.array([0, 0]), np.array([], np.int32), np.array([]), np.array([0, -1])
        )
    with pytest.raises(errors.InvalidTypeError, match="data must be a 1-D float64 array"):
        _native.propagate_labels(
            np.array([0, 0]), np.array([], np.int32), np.array([], np.int64), np.array([0])
        )


def _context_chain(seed: int, n: int = 40, k: int = 3, v: int = 4):
    """A random context chain and events of two episodes."""
    rng = np.random.default_rng(seed)
    units = rng.integers(0, v, n)
    starts = np.zeros(n, bool)
    starts[[0, n // 2]] = True
    previous = np.where(starts, v, np.r_[v, units[:-1]])
    emission = rng.dirichlet(np.ones(v), size=(k, v + 1))
    transmat = rng.dirichlet(np.ones(k) * 0.5, size=k) + np.eye(k)
    transmat /= transmat.sum(axis=1, keepdims=True)
    start = rng.dirichlet(np.ones(k))
    return previous, units, starts, emission, transmat, start


def _forward_reference(previous, units, starts, emission, transmat, start):
    """The normalised forward messages ``alpha`` (n, k) and their scales (n,)."""
    n, k = units.size, transmat.shape[0]
    lik = emission[:, previous, units].T
    alpha, scale = np.zeros((n, k)), np.zeros(n)
    for t in range(n):
        a = start * lik[t] if starts[t] or t == 0 else (alpha[t - 1] @ transmat) * lik[t]
        scale[t] = a.sum()
        alpha[t] = a / scale[t]
    return lik, alpha, scale


def _expected_counts_reference(previous, units, starts, emission, transmat, start):
    """Forward-backward in plain numpy, one event at a time."""
    n, k, v = units.size, transmat.shape[0], emission.shape[2]
    lik, alpha, scale = _forward_reference(previous, units, starts, emission, transmat, start)
    beta, gamma, trans = np.ones(k), np.zeros((n, k)), np.zeros((k, k))
    for t in range(n - 1, -1, -1):
        gamma[t] = alpha[t] * beta
        if starts[t] or t == 0:
            beta = np.ones(k)
            continue
        w = transmat * (lik[t] * beta / scale[t])
        trans += alpha[t - 1][:, None] * w
        beta = w.sum(axis=1)
    counts = np.zeros((k, v + 1, v))
    for t in range(n):
        counts[:, previous[t], units[t]] += gamma[t]
    firsts = gamma[starts | (np.arange(n) == 0)].sum(axis=0)
    return counts, trans, firsts, gamma.sum(axis=0), np.log(scale).sum()


# 3,000 events of likelihood ~1/4: the messages are rescaled ~60 times
@pytest.mark.parametrize(("seed", "n"), [*((s, 40) for s in range(5)), (5, 3000), (6, 3000)])
def test_context_expected_counts_equal_the_reference(seed, n):
    args = _context_chain(seed, n)
    got = _native.context_expected_counts(*args)
    want = _expected_counts_reference(*args)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g, w, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_context_filter_is_the_forward_recursion_and_continues(seed):
    args = _context_chain(seed)
    _, alpha, _ = _forward_reference(*args)
    labels, last = _native.context_filter(*args)
    # the most probable context given the events so far, and the last message
    np.testing.assert_array_equal(labels, alpha.argmax(axis=1))
    np.testing.assert_allclose(last, alpha[-1], rtol=1e-12)
    # filtering in two pieces, the second from the first's posterior, is the same
    cut = args[1].size // 4  # not an episode start: the prior is used
    previous, units, starts, emission, transmat, start = args
    head, prior = _native.context_filter(previous[:cut], units[:cut], starts[:cut], emission,
                                         transmat, start)
    tail, rest = _native.context_filter(previous[cut:], units[cut:], starts[cut:], emission,
                                        transmat, start, prior)
    np.testing.assert_array_equal(np.r_[head, tail], labels)
    np.testing.assert_allclose(rest, last, rtol=1e-12)


def test_context_chain_errors_name_the_argument():
    previous, units, starts, emission, transmat, start = _context_chain(0)
    bad_unit = units.copy()
    bad_unit[3] = 4
    with pytest.raises(errors.InvalidParameterError, match="event 3 is .* -> 4"):
        _native.context_expected_counts(previous, bad_unit, starts, emission, transmat, start)
    with pytest.raises(errors.InvalidParameterError, match="emission must be 3 x 5 x 4"):
        _native.context_filter(previous, units, starts, emission[:2], transmat, start)
    with pytest.raises(errors.InvalidTypeError, match="units must be a 1-D int64 array"):
        _native.context_filter(previous, units.astype(np.int32), starts, emission, transmat,
                               start)
    with pytest.raises(errors.InvalidParameterError, match="one value per event"):
        _native.context_expected_counts(previous[:-1], units, starts, emission, transmat, start)
    with pytest.raises(errors.InvalidParameterError, match="likelihood 0"):
        _native.context_filter(previous, units, starts, np.zeros_like(emission), transmat, start)
