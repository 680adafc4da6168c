"""HierarchicalTransitionModel: estimator conventions, bad inputs, the time
semantics of transform, determinism, persistence arrays, and a fast check
that the top level separates two room types on a small world."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

import context_discovery as cd
from context_discovery import metrics
from context_discovery.errors import FitError
from context_discovery.learning import model_file
from context_discovery.learning.hierarchy import (
    DEFAULT_SCHEDULE,
    PAPER_SCHEDULE,
    HierarchicalTransitionModel,
    normalized_cut,
)

#: Levels only: the context layer has its own tests (test_contexts.py).
# the whole schedule (min_events=None): these tests are about the levels, not
# the depth (tests/test_depth.py)
SMALL = dict(n_clusters=(6, 4, 2), min_count=0, n_contexts=None, min_events=None)


@pytest.fixture(scope="module")
def walk() -> np.ndarray:
    return cd.simulate(cd.FourRooms(), 20_000, seed=3).observations


@pytest.fixture(scope="module")
def small_rooms() -> tuple[cd.RoomsWorld, dict[int, np.ndarray]]:
    world = cd.RoomsWorld(size=20, n_objects=6)
    return world, world.type_specific_observations(n_rooms=30)


def test_defaults_and_paper_settings() -> None:
    m = HierarchicalTransitionModel()
    assert tuple(m.n_clusters) == DEFAULT_SCHEDULE
    p = HierarchicalTransitionModel.paper()
    assert tuple(p.n_clusters) == PAPER_SCHEDULE == (20, 18, 16, 14, 12, 10, 8, 6, 4, 2)
    assert p.n_components == 3
    assert p.embedding == "paper"
    assert p.clustering == "agglomerative"


def test_sklearn_conventions(walk: np.ndarray) -> None:
    m = HierarchicalTransitionModel(**SMALL, random_state=1)
    c = clone(m)
    assert c.get_params() == m.get_params()
    c.set_params(min_count=5)
    assert c.min_count == 5 and m.min_count == 0
    with pytest.raises(NotFittedError):
        m.transform(walk)
    assert m.fit(walk) is m
    assert not hasattr(clone(m), "levels_")
    assert m.n_levels_ == 3 == len(m.levels_)
    assert m.n_events_.shape == (3,)
    for lv in m.levels_:
        assert lv.pairs.ndim == 2 and lv.pairs.shape[1] == 2
        assert lv.units.shape == (lv.pairs.shape[0],)
        assert lv.counts.shape == (lv.pairs.shape[0],) * 2
        assert lv.embedding.shape[0] == lv.pairs.shape[0]
        assert lv.units.min() == 0 and lv.units.max() == lv.n_units - 1


def test_transform_shape_and_time_semantics(walk: np.ndarray) -> None:
    m = HierarchicalTransitionModel(**SMALL).fit(walk)
    u = m.transform(walk)
    # the smallest dtype that holds the units and -1
    assert u.shape == (3, walk.shape[0]) and u.dtype == np.int8
    assert np.all(u[:, 0] == -1)  # no transition seen at step 0
    assert np.all(u[0, 1:] >= 0)  # level 0: a node at every later step
    for li, lv in enumerate(m.levels_):
        assert u[li].max() < lv.n_units
        first = np.argmax(u[li] >= 0)
        assert np.all(u[li, :first] == -1) and np.all(u[li, first:] >= 0)
    # causal: the units of a prefix are the prefix of the units
    np.testing.assert_array_equal(m.transform(walk[:5000]), u[:, :5000])
    # level 0 is the cluster of the node x_{t-1} -> x_t
    lv = m.levels_[0]
    code = lv.pairs[:, 0] * 1000 + lv.pairs[:, 1]
    t = 123
    x = walk.astype(np.int64)
    node = np.flatnonzero(code == x[t - 1] * 1000 + x[t])[0]
    assert u[0, t] == lv.units[node]


def test_unseen_transitions_keep_last_unit(walk: np.ndarray) -> None:
    m = HierarchicalTransitionModel(**SMALL).fit(walk)
    x = walk[:300].astype(np.int64).copy()
    x[100:110] = 999  # an observation never seen in fit
    u = m.transform(x)
    assert u.shape == (3, 300)
    assert u.max() < 6
    # transitions into/out of 999 emit no event: the unit stays the last one
    assert np.all(u[0, 100:111] == u[0, 99])


def test_episodes(walk: np.ndarray) -> None:
    m = HierarchicalTransitionModel(**SMALL).fit([walk[:8000], walk[8000:]])
    u = m.transform([walk[:100], walk[100:200]])
    assert u.shape == (3, 200)
    assert u[0, 100] == -1  # a new episode: no transition at its first step
    assert u[0, 101] >= 0


def test_determinism(walk: np.ndarray) -> None:
    a = HierarchicalTransitionModel(**SMALL, random_state=7).fit(walk)
    b = HierarchicalTransitionModel(**SMALL, random_state=7).fit(walk)
    for la, lb in zip(a.levels_, b.levels_, strict=True):
        np.testing.assert_array_equal(la.units, lb.units)
        np.testing.assert_array_equal(la.embedding, lb.embedding)
    np.testing.assert_array_equal(a.transform(walk), b.transform(walk))


@pytest.mark.parametrize(
    "bad, err",
    [
        (np.array([], dtype=np.int64), ValueError),
        (np.array([3]), ValueError),
        (np.array([0.5, 1.5, 2.5]), TypeError),
        (np.array([0, -1, 2, 3]), ValueError),
        (np.zeros((3, 3), dtype=np.int64), ValueError),
    ],
)
def test_bad_inputs(bad: np.ndarray, err: type[Exception]) -> None:
    with pytest.raises(err):
        HierarchicalTransitionModel(**SMALL).fit(bad)


def test_schedule_longer_than_data_supports() -> None:
    # a single-node level 0 (the walk stays put): level 1 is one collapsed event
    x = np.zeros(150, dtype=np.int64)
    with pytest.raises(FitError, match="supports only 1 level"):
        HierarchicalTransitionModel(n_clusters=(2, 2), min_count=0).fit(x)
    # without collapsing, the same data supports it
    m = HierarchicalTransitionModel(n_clusters=(2, 2), min_count=0, collapse_repeats=False)
    assert m.fit(x).n_levels_ == 2


@pytest.mark.parametrize(
    "params",
    [
        {"n_clusters": 5},
        {"n_clusters": ()},
        {"n_clusters": (3, 0)},
        {"n_components": (3,)},
        {"embedding": "pca"},
        {"clustering": "dbscan"},
        {"weighting": "magic"},
        {"min_count": -1},
        {"n_restarts": 0},
    ],
)
def test_bad_params(params: dict, walk: np.ndarray) -> None:
    with pytest.raises((ValueError, TypeError)):
        HierarchicalTransitionModel(**{**SMALL, **params}).fit(walk)


def test_fitted_arrays_round_trip(walk: np.ndarray) -> None:
    m = HierarchicalTransitionModel(**SMALL).fit(walk)
    arrays = model_file.fitted_arrays(m)
    assert all(isinstance(v, np.ndarray) for v in arrays.values())
    assert "level2/pairs" in arrays and "level0/counts/indptr" in arrays
    levels, n_observations, scores, prediction = model_file.restore_fitted(
        {k: v.copy() for k, v in arrays.items()}, "test", n_levels=m.n_levels_,
        n_restarts=m.n_restarts, n_outputs=m.n_levels_ + (m.context_layer_ is not None))
    for got, want in zip(levels, m.levels_, strict=True):
        np.testing.assert_array_equal(got.pairs, want.pairs)
        np.testing.assert_array_equal(got.units, want.units)
        assert got.counts.shape == want.counts.shape
    np.testing.assert_array_equal(scores, m.restart_scores_)
    assert n_observations == m.n_observations_
    np.testing.assert_array_equal(prediction.vocabulary_, m.vocabulary_)


def test_progress_callback(walk: np.ndarray) -> None:
    ticks: list[tuple[int, int]] = []
    m = HierarchicalTransitionModel(**SMALL, n_restarts=2)
    m.fit(walk, progress=lambda i, n: ticks.append((i, n)))
    # once before the first level (a long first level shows something) and after each
    assert ticks == [(i, 6) for i in range(0, 7)]


def test_restarts_keep_the_cleanest_top_level(walk: np.ndarray) -> None:
    m = HierarchicalTransitionModel(**SMALL, n_restarts=3).fit(walk)
    assert m.restart_scores_.shape == (3,)
    assert m.best_restart_ == int(np.argmin(m.restart_scores_))
    top = m.levels_[-1]
    assert normalized_cut(top.counts, top.units) == pytest.approx(m.restart_scores_.min())
    # the first restart alone is what n_restarts=1 fits
    one = HierarchicalTransitionModel(**SMALL, n_restarts=1).fit(walk)
    assert one.restart_scores_[0] == pytest.approx(m.restart_scores_[0])


def test_normalized_cut_hand_made() -> None:
    import scipy.sparse as sp

    c = sp.csr_array(np.array([[0, 3, 1], [3, 0, 0], [1, 0, 0]], dtype=float))
    # clusters {0, 1} and {2}: volumes in C + C^T 14 and 2, cut weight 2
    assert normalized_cut(c, np.array([0, 0, 1])) == pytest.approx(2 / 14 + 2 / 2)
    assert normalized_cut(c, np.array([0, 0, 0])) == 0.0


def test_paper_settings_run(walk: np.ndarray) -> None:
    m = HierarchicalTransitionModel.paper().set_params(n_clusters=(8, 4, 2)).fit(walk)
    assert m.levels_[0].embedding.shape[1] == 3
    assert np.iscomplexobj(m.levels_[0].eigenvalues)


def test_top_level_separates_room_types_on_a_small_world(
    small_rooms: tuple[cd.RoomsWorld, dict[int, np.ndarray]],
) -> None:
    """The method works: two room types told apart well above chance (0.5)."""
    world, specific = small_rooms
    train = cd.simulate(world, 300_000, seed=1)
    test = cd.simulate(world, 100_000, seed=101)
    m = HierarchicalTransitionModel(
        n_clusters=(30,) * 6 + (2,), weighting="duration", min_count=20
    ).fit(train.observations)
    contexts = m.predict(test.observations)
    informed = cd.worlds.informed_mask(test, specific)
    acc = metrics.context_accuracy(contexts, test.context.astype(np.int64), informed)
    assert acc > 0.75
    bits = metrics.bits_per_step(train.observations, m.predict(train.observations),
                                 test.observations, contexts)
    assert bits["conditioned"] < bits["flat"]


def test_a_large_alphabet_fits_in_linear_time():
    # Every symbol unique: level 0 is a chain of 300k rare nodes. Labelling them
    # round by round took minutes (one sparse slice per node); the native
    # breadth-first search takes well under a second. Run in a subprocess with
    # a timeout so that a regression fails instead of hanging the suite.
    import subprocess
    import sys

    code = (
        "import numpy as np, context_discovery as cd\n"
        "m = cd.HierarchicalTransitionModel(n_clusters=(5, 2), n_restarts=1, n_init=1)\n"
        "m.fit(np.random.default_rng(0).permutation(300_000))\n"
        "print(m.n_levels_)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "2"


def test_transform_chosen_levels(walk: np.ndarray) -> None:
    m = HierarchicalTransitionModel(**SMALL).fit(walk)
    every = m.transform(walk)
    np.testing.assert_array_equal(m.transform(walk, levels=[-1]), every[[-1]])
    np.testing.assert_array_equal(m.transform(walk, levels=[2, 0]), every[[2, 0]])
    with pytest.raises(ValueError, match=r"levels\[0\] must be an integer in \[-3, 2\], got 3"):
        m.transform(walk, levels=[3])


def test_restarts_and_em_starts_on_threads_equal_serial_ones(walk: np.ndarray) -> None:
    params = dict(n_clusters=(12, 6, 2), n_restarts=3, n_contexts=2)
    serial = HierarchicalTransitionModel(**params).fit(walk)
    calls: list[tuple[int, int]] = []
    threaded = HierarchicalTransitionModel(**params, n_jobs=2).fit(
        walk, progress=lambda done, total: calls.append((done, total)))
    np.testing.assert_array_equal(threaded.restart_scores_, serial.restart_scores_)
    assert threaded.best_restart_ == serial.best_restart_
    for a, b in zip(threaded.levels_, serial.levels_, strict=True):
        np.testing.assert_array_equal(a.units, b.units)
        np.testing.assert_array_equal(a.pairs, b.pairs)
    np.testing.assert_array_equal(threaded.transform(walk), serial.transform(walk))
    # the context layer's EM starts ran on the threads too: the same layer
    assert threaded.context_layer_ is not None and serial.context_layer_ is not None
    for name in ("emission", "transmat", "start"):
        np.testing.assert_array_equal(getattr(threaded.context_layer_, name),
                                      getattr(serial.context_layer_, name))
    np.testing.assert_array_equal(threaded.predict(walk), serial.predict(walk))
    # progress: 0, then once per finished restart, up to the total
    assert calls == [(0, 9), (3, 9), (6, 9), (9, 9)]
