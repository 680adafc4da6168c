"""Next-observation prediction: ``NextObservationModel`` and the estimator's
``predict_next_proba`` / ``log_likelihood`` / ``score``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import context_discovery as cd
from context_discovery import metrics
from context_discovery.learning.evaluation import n_rows, unit_rows
from context_discovery.learning.hierarchy import HierarchicalTransitionModel
from context_discovery.learning.prediction import NextObservationModel

LN2 = np.log(2)

Rooms = tuple[HierarchicalTransitionModel, cd.Trajectory, cd.Trajectory]


@pytest.fixture(scope="module")
def rooms() -> Rooms:
    world = cd.RoomsWorld()
    train = cd.simulate(world, 500_000, seed=3)
    test = cd.simulate(world, 100_000, seed=103)
    model = HierarchicalTransitionModel(n_clusters=(30, 30, 30, 2), n_restarts=1)
    return model.fit(train.observations), train, test


def _markov_chain(transition: np.ndarray, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    cumulative = transition.cumsum(axis=1)
    draws = rng.random(n)
    x = np.zeros(n, dtype=np.int64)
    for t in range(1, n):
        x[t] = min(np.searchsorted(cumulative[x[t - 1]], draws[t]), len(transition) - 1)
    return x


def test_hand_computed_distribution() -> None:
    # train 0 1 0 1: n(0->1) = 2, n(1->0) = 1; P0 = (n(x') + 1) / (3 + 3)
    model = NextObservationModel().fit([0, 1, 0, 1])
    np.testing.assert_array_equal(model.vocabulary_, [0, 1])
    rows = model.proba([0, 7, 1])
    p0 = np.array([2, 3, 1]) / 6  # columns: 0, 1, unseen
    np.testing.assert_allclose(rows[0], (np.array([0, 2, 0]) + p0) / 3)  # after 0
    np.testing.assert_allclose(rows[1], p0)  # after an unseen observation: the base
    np.testing.assert_allclose(model.proba_of([0, 7, 1]), [p0[2] / 3, p0[1]])


def test_rows_sum_to_one_and_match_the_observed_probabilities(rooms: Rooms) -> None:
    model, _, test = rooms
    obs = test.observations[:20_000]
    for given in (None, 0, -1, "context", "predict"):
        rows = model.predict_next_proba(obs, given=given)
        assert rows.dtype == np.float64 and rows.shape == (len(obs) - 1, len(model.vocabulary_) + 1)
        np.testing.assert_allclose(rows.sum(axis=1), 1.0, rtol=0, atol=1e-12)
        cols = np.searchsorted(model.vocabulary_, obs[1:])
        # the per-step likelihood is the matrix's entry, bit for bit
        np.testing.assert_array_equal(np.log(rows[np.arange(len(cols)), cols]),
                                      model.log_likelihood(obs, given=given))


def test_score_agrees_with_bits_per_step(rooms: Rooms) -> None:
    model, train, test = rooms
    train_units, test_units = unit_rows(model, train.observations), unit_rows(
        model, test.observations)
    # the levels' rows, then the contexts'
    givens: list[int | str] = [*range(model.n_levels_), "context"]
    assert len(givens) == n_rows(model)
    for row, given in enumerate(givens):
        bits = metrics.bits_per_step(train.observations, train_units[row],
                                     test.observations, test_units[row])
        assert -model.score(test.observations, given=given) / LN2 == pytest.approx(
            bits["conditioned"], rel=1e-12)
        assert -model.score(test.observations, given=None) / LN2 == pytest.approx(
            bits["flat"], rel=1e-12)
    # by default: given what predict gives, the contexts
    assert model.score(test.observations) == model.score(test.observations, given="context")


def test_conditioned_beats_flat_on_the_rooms_world(rooms: Rooms) -> None:
    model, _, test = rooms
    flat = -model.score(test.observations, given=None) / LN2
    top = -model.score(test.observations) / LN2
    # measured: 0.853 -> 0.836 bits (top), ~0.75 at level 0
    assert top < flat - 0.01
    assert -model.score(test.observations, given=0) / LN2 < flat - 0.05


def test_no_gain_without_hidden_context() -> None:
    """A first-order Markov chain has no hidden context: the units can only
    add estimation noise. The conditioned counts' extra parameters cost about
    (free parameters) / (2 N ln 2) bits per step on held-out data (measured
    0.0002-0.0008 bits here, 6 symbols, 200k training steps), and in
    expectation they cannot help."""
    transition = np.random.default_rng(0).dirichlet(np.full(6, 0.5), size=6)
    train, test = _markov_chain(transition, 200_000, 1), _markov_chain(transition, 100_000, 2)
    model = HierarchicalTransitionModel(n_clusters=(10, 10, 2), min_count=0,
                                        n_restarts=1).fit(train)
    flat = -model.score(test, given=None) / LN2
    for level in range(model.n_levels_):
        cost = -model.score(test, given=level) / LN2 - flat
        assert -0.0005 < cost < 0.002


def test_episodes_are_predicted_separately(rooms: Rooms) -> None:
    model, _, test = rooms
    a, b = test.observations[:3000], test.observations[3000:5000]
    both = model.predict_next_proba([a, b])
    assert both.shape[0] == len(a) - 1 + len(b) - 1  # nothing across the boundary
    np.testing.assert_array_equal(both, np.vstack([model.predict_next_proba(a),
                                                   model.predict_next_proba(b)]))
    assert model.score([a, b]) == pytest.approx(np.mean(np.r_[model.log_likelihood(a),
                                                              model.log_likelihood(b)]))


def test_training_episodes_count_no_transition_across_the_boundary() -> None:
    rng = np.random.default_rng(2)
    first, second = rng.integers(0, 2, 300), rng.integers(2, 4, 300)
    model = HierarchicalTransitionModel(n_clusters=(4, 2), min_count=0, n_restarts=1)
    counts = model.fit([first, second]).next_observation_model_
    assert counts.n_transitions_ == 598
    # 1 -> 2 never happens inside an episode: alpha P0(2) / (n(1) + alpha)
    n_from_1 = np.count_nonzero(first[:-1] == 1)
    n_to_2 = np.count_nonzero(second[1:] == 2)
    p0_of_2 = (n_to_2 + 1) / (598 + 5)  # V = 4 plus the unseen slot
    rows = model.predict_next_proba(np.array([1, 2]), given=None)
    assert rows[0, 2] == pytest.approx(p0_of_2 / (n_from_1 + 1))


def test_fit_is_unchanged_by_the_prediction_counts(rooms: Rooms) -> None:
    """The counts are those of the levels' units and the contexts on the
    training walk."""
    model, train, _ = rooms
    units = unit_rows(model, train.observations)
    again = NextObservationModel().fit(train.observations, units)
    for name, arr in again.to_arrays().items():
        np.testing.assert_array_equal(model.next_observation_model_.to_arrays()[name], arr)


def test_save_load_round_trip(rooms: Rooms, tmp_path: Path) -> None:
    model, _, test = rooms
    loaded = HierarchicalTransitionModel.load(model.save(tmp_path / "m.npz"))
    np.testing.assert_array_equal(loaded.vocabulary_, model.vocabulary_)
    obs = test.observations[:5000]
    for given in (None, 1, -1, "context"):
        np.testing.assert_array_equal(loaded.predict_next_proba(obs, given=given),
                                      model.predict_next_proba(obs, given=given))
    assert loaded.score(test.observations) == model.score(test.observations)


def test_proba_of_levels_is_proba_of_each_level() -> None:
    rng = np.random.default_rng(1)
    x, units = rng.integers(0, 5, 400), rng.integers(-1, 3, (2, 400))
    model = NextObservationModel(alpha=0.5, beta=2.0).fit(x, units)
    y, test_units = rng.integers(0, 6, 100), rng.integers(-1, 4, (2, 100))
    rows = model.proba_of_levels(y, test_units)
    np.testing.assert_array_equal(rows[0], model.proba_of(y))
    for level in range(2):
        np.testing.assert_array_equal(rows[level + 1],
                                      model.proba_of(y, test_units[level], level=level))
        full = model.proba(y, test_units[level], level=level)
        np.testing.assert_allclose(full.sum(axis=1), 1.0, rtol=0, atol=1e-12)
        cols = np.minimum(np.searchsorted(model.vocabulary_, y[1:]), 5)
        cols[~np.isin(y[1:], model.vocabulary_)] = 5
        np.testing.assert_array_equal(full[np.arange(99), cols], rows[level + 1])


def test_unit_minus_one_and_unseen_units_back_off_to_flat() -> None:
    model = NextObservationModel().fit([0, 1, 0, 2, 0, 1], [[0, 0, 1, 1, 0, 0]])
    flat = model.proba([0, 1, 0, 2])
    np.testing.assert_array_equal(model.proba([0, 1, 0, 2], [-1, -1, -1, -1], level=0), flat)
    np.testing.assert_array_equal(model.proba([0, 1, 0, 2], [5, 5, 5, 5], level=0), flat)
    assert not np.array_equal(model.proba([0, 1, 0, 2], [0, 0, 0, 0], level=0), flat)
