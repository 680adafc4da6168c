"""The native level chain (``_native.transform_levels``) and the fit-side
level step (``_native.next_level``) against a copy of the Python logic of
``HierarchicalTransitionModel.transform`` / ``_node_stream`` / ``_relabel``
/ ``_forward_fill`` as of this commit: bit-identical on hypothesis-generated
sequences and tables (episodes, unseen transitions, collapse on and off) and
on a real fitted model."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import context_discovery as cd
from context_discovery import _native, errors


# ------------------------------------------------ a copy of today's Python logic
def py_node_stream(nodes, times, starts, collapse, dur=None):
    valid = nodes >= 0
    ids = nodes[valid]
    t = times[1:][valid]
    prev_gap = np.r_[True, ~valid[:-1]] | starts[1:]
    st_ = prev_gap[valid]
    if st_.size:
        st_[0] = True
    d = None if dur is None else dur[1:][valid]
    if collapse and ids.size:
        _, first = _native.run_length(ids, st_)
        ids, t, st_ = ids[first], t[first], st_[first]
        if d is not None:
            d = np.add.reduceat(d, first)
    return ids, t, st_, d


def py_relabel(stream, labels, collapse):
    ids, t, st_, d = stream
    seq = labels[ids]
    if collapse and seq.size:
        _, first = _native.run_length(seq, st_)
        seq, t, st_ = seq[first], t[first], st_[first]
        if d is not None:
            d = np.add.reduceat(d, first)
    return seq, t, st_, d


def py_forward_fill(n, event_times, event_labels, episode_starts):
    if n == 0:
        return np.full(0, -1, dtype=np.int64)
    pos = np.searchsorted(event_times, episode_starts)
    t = np.insert(event_times, pos, episode_starts)
    lab = np.insert(event_labels.astype(np.int64), pos, -1)
    return np.repeat(lab, np.diff(np.r_[t, n]))


def py_transform(seq, starts, pairs, units, collapse):
    """``HierarchicalTransitionModel.transform`` after ``_as_input``."""
    seq = np.asarray(seq).astype(np.int64)
    starts = np.zeros(seq.shape[0], bool) if starts is None else starts.copy()
    if seq.size:
        starts[0] = True
    n = seq.shape[0]
    out = np.full((len(pairs), n), -1, dtype=np.int64)
    if n == 0:
        return out
    ep_starts = np.flatnonzero(starts)
    times = np.arange(n, dtype=np.int64)
    for li, (p, labels) in enumerate(zip(pairs, units, strict=True)):
        if seq.shape[0] < 2:
            break
        nodes = _native.lookup_transitions(seq, p, starts)
        stream = py_node_stream(nodes, times, starts, collapse)
        out[li] = py_forward_fill(n, stream[1], labels[stream[0]], ep_starts)
        if li + 1 < len(pairs):
            seq, times, starts, _ = py_relabel(stream, labels, collapse)
    return out


def smallest_dtype(units) -> str:
    top = max((int(u.max()) for u in units if u.size), default=0)
    for name in ("int8", "int16", "int32"):
        if top <= np.iinfo(name).max:
            return name
    return "int64"


# ------------------------------------------------ hypothesis: the chain
@st.composite
def walks_and_models(draw):
    a0 = draw(st.integers(1, 6))
    n = draw(st.integers(0, 250))
    # symbols up to a0: a0 itself (and 200) are never in the level-0 table
    seq = draw(st.lists(st.sampled_from(list(range(a0 + 1)) + [200]), min_size=n, max_size=n))
    starts = draw(st.lists(st.integers(0, 15).map(lambda v: v == 0), min_size=n, max_size=n))
    pairs, units = [], []
    alpha = a0
    for _ in range(draw(st.integers(1, 5))):
        every = [(a, b) for a in range(alpha) for b in range(alpha)]
        keep = draw(st.lists(st.integers(0, 4).map(lambda v: v > 0), min_size=len(every),
                             max_size=len(every)))
        rows = [p for p, k in zip(every, keep, strict=True) if k]
        k = draw(st.integers(1, 4))
        u = draw(st.lists(st.integers(0, k - 1), min_size=len(rows), max_size=len(rows)))
        pairs.append(np.array(rows, dtype=np.int64).reshape(-1, 2))
        units.append(np.array(u, dtype=np.int64))
        alpha = k
    dtype = draw(st.sampled_from([np.uint8, np.uint16, np.int32, np.int64]))
    return (np.array(seq, dtype=dtype), np.array(starts, dtype=bool), pairs, units,
            draw(st.booleans()), draw(st.booleans()))


def check_chain_equals_python_transform(case):
    seq, starts, pairs, units, collapse, with_starts = case
    s = starts if with_starts else None
    want = py_transform(seq, s, pairs, units, collapse)
    levels = list(range(len(pairs)))
    got = _native.transform_levels(seq, s, pairs, units, collapse, levels, "int64")
    assert got.dtype == np.int64 and got.shape == want.shape
    np.testing.assert_array_equal(got, want)
    small = _native.transform_levels(seq, s, pairs, units, collapse, [-1, 0], "int8")
    assert small.dtype == np.int8
    np.testing.assert_array_equal(small, want[[-1, 0]])


#: The fast tier runs each property on a few generated cases, the slow tier
#: (``pytest -m slow``) on many.
test_chain_equals_python_transform = settings(max_examples=40, deadline=None)(
    given(walks_and_models())(check_chain_equals_python_transform))
test_chain_equals_python_transform_long = pytest.mark.slow(
    settings(max_examples=400, deadline=None)(
        given(walks_and_models())(check_chain_equals_python_transform)))


# ------------------------------------------------ hypothesis: next_level
@st.composite
def level_streams(draw):
    n = draw(st.integers(1, 200))
    m = draw(st.integers(1, 5))
    nodes = draw(st.lists(st.integers(-2, m - 1), min_size=n - 1, max_size=n - 1))
    times = np.cumsum(draw(st.lists(st.integers(1, 5), min_size=n, max_size=n)))
    starts = draw(st.lists(st.integers(0, 10).map(lambda v: v == 0), min_size=n, max_size=n))
    dur = draw(st.one_of(
        st.lists(st.integers(1, 1000).map(float), min_size=n, max_size=n),
        st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=n, max_size=n),
    ))
    units = draw(st.lists(st.integers(0, 3), min_size=m, max_size=m))
    return (np.array(nodes, dtype=np.int64), times.astype(np.int64), np.array(starts, bool),
            np.array(dur, dtype=np.float64), np.array(units, dtype=np.int64), draw(st.booleans()))


def check_next_level_equals_python(case):
    nodes, times, starts, dur, units, collapse = case
    want = py_relabel(py_node_stream(nodes, times, starts, collapse, dur), units, collapse)
    # the core makes no times (the fit never reads them): the rest of the reference's
    seq, _, want_starts, want_dur = want
    got = _native.next_level(nodes, starts, dur, units, collapse)
    for g, w in zip(got[:2], (seq, want_starts), strict=True):
        assert g.dtype == w.dtype
        np.testing.assert_array_equal(g, w)
    assert want_dur is not None
    assert got[2].tobytes() == want_dur.tobytes()  # bit for bit, signed zeros included
    # durations None: one step each, as durations of ones
    ones = np.ones(dur.shape[0])
    unit = _native.next_level(nodes, starts, None, units, collapse)
    for g, w in zip(unit, _native.next_level(nodes, starts, ones, units, collapse), strict=True):
        assert g.tobytes() == w.tobytes()


test_next_level_equals_python = settings(max_examples=40, deadline=None)(
    given(level_streams())(check_next_level_equals_python))
test_next_level_equals_python_long = pytest.mark.slow(settings(
    max_examples=400, deadline=None)(given(level_streams())(check_next_level_equals_python)))


# ------------------------------------------------ a real fitted model
@pytest.fixture(scope="module")
def fitted():
    world = cd.RoomsWorld()
    train = cd.simulate(world, 300_000, seed=0).observations
    model = cd.HierarchicalTransitionModel(n_contexts=None, min_events=None).fit(train)  # 9 levels
    return model, train, cd.simulate(world, 200_000, seed=1).observations


def tables(model):
    return [lv.pairs for lv in model.levels_], [lv.units for lv in model.levels_]


def test_chain_equals_transform_of_a_fitted_model(fitted):
    model, _, test = fitted
    pairs, units = tables(model)
    want = py_transform(test, None, pairs, units, model.collapse_repeats)
    np.testing.assert_array_equal(model.transform(test), want)  # the estimator uses the chain
    dtype = smallest_dtype(units)
    assert dtype == "int8"
    got = _native.transform_levels(test, None, pairs, units, model.collapse_repeats,
                                   list(range(model.n_levels_)), dtype)
    assert got.dtype == np.int8
    np.testing.assert_array_equal(got, want)
    # episodes, and unseen observations (the held-out walk's own symbols shifted)
    episodes = [test[:70_000], test[70_000:70_001], test[70_001:]]
    starts = np.zeros(test.shape[0], bool)
    starts[[70_000, 70_001]] = True
    want = py_transform(test, starts, pairs, units, True)
    np.testing.assert_array_equal(model.transform(episodes), want)
    got = _native.transform_levels(test, starts, pairs, units, True, [0, 4, 8], "int16")
    np.testing.assert_array_equal(got, want[[0, 4, 8]])
    odd = test.astype(np.int64) + (np.arange(test.shape[0]) % 5000 == 0) * 1000
    np.testing.assert_array_equal(
        _native.transform_levels(odd, None, pairs, units, True, [-1], "int8"),
        py_transform(odd, None, pairs, units, True)[[-1]],
    )


def test_next_level_equals_the_fit_levels_step(fitted):
    model, train, _ = fitted
    seq = train.astype(np.int64)
    starts = np.zeros(seq.shape[0], bool)
    starts[0] = True
    times = np.arange(seq.shape[0], dtype=np.int64)
    dur = np.ones(seq.shape[0])
    for level in model.levels_[:-1]:
        nodes = _native.lookup_transitions(seq, level.pairs, starts)
        want = py_relabel(py_node_stream(nodes, times, starts, True, dur), level.units, True)
        got = _native.next_level(nodes, starts, dur, level.units, True)
        for g, w in zip(got, (want[0], want[2], want[3]), strict=True):
            assert g.dtype == w.dtype
            assert g.tobytes() == w.tobytes()
        seq, times, starts, dur = got[0], want[1], got[1], got[2]


# ------------------------------------------------ errors
def test_chain_errors():
    seq = np.array([0, 1, 0, 1], np.uint8)
    pairs = [np.array([[0, 1], [1, 0]], np.int64)]
    units = [np.array([0, 200], np.int64)]
    with pytest.raises(errors.InvalidParameterError, match="dtype int8 cannot hold unit 200"):
        _native.transform_levels(seq, None, pairs, units, True, [0], "int8")
    assert _native.transform_levels(seq, None, pairs, units, True, [0], "int16").dtype == np.int16
    with pytest.raises(errors.InvalidParameterError, match="dtype must be"):
        _native.transform_levels(seq, None, pairs, units, True, [0], "uint8")
    with pytest.raises(errors.InvalidParameterError, match=r"levels\[0\] is 1"):
        _native.transform_levels(seq, None, pairs, units, True, [1], "int16")
    with pytest.raises(errors.SequenceError, match="units has 1 entries"):
        _native.transform_levels(seq, None, pairs, [np.zeros(1, np.int64)], True, [0], "int8")
    with pytest.raises(errors.SequenceError, match="unit 0 is -1"):
        _native.transform_levels(seq, None, pairs, [np.array([-1, 0])], True, [0], "int8")
    with pytest.raises(errors.SequenceError, match="pairs has 1 levels but units has 0"):
        _native.transform_levels(seq, None, pairs, [], True, [], "int8")
    with pytest.raises(errors.SequenceError, match=r"level 0: pairs must be strictly"):
        _native.transform_levels(seq, None, [pairs[0][::-1].copy()], units, True, [0], "int16")
    with pytest.raises(errors.SequenceError, match=r"pairs\[0\] must have shape"):
        _native.transform_levels(seq, None, [np.zeros((2, 3), np.int64)], units, True, [], "int8")
    with pytest.raises(errors.InvalidTypeError, match=r"pairs must be a list"):
        _native.transform_levels(seq, None, pairs[0], units, True, [0], "int16")
    with pytest.raises(errors.SequenceError, match="starts has 2 elements"):
        _native.transform_levels(seq, np.ones(2, bool), pairs, units, True, [0], "int16")
    with pytest.raises(errors.SequenceError, match=r"element 2 \(-1\)"):
        _native.transform_levels(np.array([0, 1, -1]), None, pairs, units, True, [0], "int16")
    with pytest.raises(errors.InvalidTypeError, match="seq must be"):
        _native.transform_levels(seq.astype(float), None, pairs, units, True, [0], "int16")
    out = _native.transform_levels(seq[:0], None, pairs, units, True, [0, 0], "int16")
    assert out.shape == (2, 0)


def test_next_level_errors():
    s, d = np.ones(3, bool), np.ones(3)
    with pytest.raises(errors.SequenceError, match="element 1 is 2"):
        _native.next_level(np.array([0, 2]), s, d, np.array([0, 1]), True)
    with pytest.raises(errors.SequenceError, match=r"len\(nodes\) \+ 1 = 2"):
        _native.next_level(np.array([0]), s, d, np.array([0]), True)
    with pytest.raises(errors.SequenceError, match=r"len\(nodes\) \+ 1 = 2"):
        _native.next_level(np.array([0]), s, None, np.array([0]), True)
    with pytest.raises(errors.SequenceError, match="unit 0 is -4"):
        _native.next_level(np.array([0, 0]), s, None, np.array([-4]), True)
    with pytest.raises(errors.InvalidTypeError, match="durations must be"):
        _native.next_level(np.array([0, 0]), s, np.ones(3, np.float32), np.array([0]), True)
