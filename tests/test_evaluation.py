"""learning.evaluation: the one per-level scoring function, on hand-made
arrays (exact values) and on a fitted model (every level, bits per step)."""

from __future__ import annotations

import numpy as np
import pytest

import context_discovery as cd
from context_discovery.learning import metrics
from context_discovery.learning.evaluation import (
    LevelSize,
    evaluate_levels,
    level_sizes,
    n_rows,
    score_level,
    unit_rows,
)

SIZE = LevelSize(n_units=2, n_nodes=5, n_events=7)


def test_score_level_exact_values() -> None:
    units = np.array([-1, 0, 0, 1, 1, 1, 0, 0], dtype=np.int64)
    context = np.array([0, 0, 0, 1, 1, -1, 1, 0], dtype=np.int64)
    informed = np.array([True, True, False, True, True, False, True, False])
    s = score_level(3, SIZE, units, context, informed)
    assert s.level == 3 and s.size == SIZE
    assert s.n_unit_changes == 3  # -1 -> 0 counts once, then 0 -> 1 and 1 -> 0
    assert s.coverage == pytest.approx(7 / 8)
    # scored steps (unit and context >= 0): 1..4, 6, 7; unit 0 -> context 0 wins 3 of 4
    assert s.accuracy == pytest.approx(5 / 6)
    assert s.purity == pytest.approx(5 / 6)
    # informed: steps 0 (no unit), 1, 3, 4, 6 -> scored 1, 3, 4, 6: 3 of 4 right
    assert s.accuracy_informed == pytest.approx(3 / 4)
    assert s.coverage_informed == pytest.approx(4 / 5)
    assert s.accuracy_informed_strict == pytest.approx(3 / 4 * 4 / 5)
    assert s.ari == pytest.approx(metrics.adjusted_rand(units, context))
    assert s.nmi == pytest.approx(metrics.normalized_mutual_info(units, context))
    assert s.bits is None


def test_score_level_without_mask_or_events() -> None:
    units = np.full(6, -1, dtype=np.int64)  # the level never fired
    context = np.array([0, 1, 0, 1, 0, 1], dtype=np.int64)
    s = score_level(0, SIZE, units, context, ari_nmi=False)
    assert s.coverage == 0.0 and s.n_unit_changes == 0
    assert s.accuracy is None and s.purity is None
    assert s.ari is None and s.nmi is None
    assert s.accuracy_informed is None and s.coverage_informed is None
    assert s.to_json()["accuracy"] is None


def test_evaluate_levels_on_a_fitted_model() -> None:
    world = cd.RoomsWorld()
    train = cd.simulate(world, 60_000, seed=3)
    test = cd.simulate(world, 20_000, seed=4)
    model = cd.HierarchicalTransitionModel(n_clusters=(10, 2), n_restarts=1).fit(
        train.observations)
    informed = cd.worlds.informed_mask(test, world.type_specific_observations())
    result = evaluate_levels(model, test.observations, test.context, informed,
                             train.observations)
    # two levels and the context layer
    assert len(result.levels) == n_rows(model) == model.n_levels_ + 1 == 3
    assert result.units.shape == (3, len(test))
    # the levels' units, then the contexts
    np.testing.assert_array_equal(result.units, unit_rows(model, test.observations))
    np.testing.assert_array_equal(result.units[:-1], model.transform(test.observations))
    np.testing.assert_array_equal(result.units[-1], model.predict(test.observations))
    assert [lv.size for lv in result.levels] == level_sizes(model)
    assert result.levels[0].size.n_events == int(model.n_events_[0])
    expected_bits = metrics.bits_per_level(train.observations,
                                           unit_rows(model, train.observations),
                                           test.observations, result.units)
    for lv, bits in zip(result.levels, expected_bits, strict=True):
        assert lv.bits == bits
        assert lv.accuracy_informed == metrics.context_accuracy(
            result.units[lv.level], test.context.astype(np.int64), informed)
    assert result.seconds_transform >= 0 and result.seconds_score >= 0


def test_bits_from_the_models_own_counts_equal_a_refit_on_its_training_walk():
    world = cd.RoomsWorld(size=16, n_objects=4)
    train = cd.simulate(world, 40_000, seed=5).observations
    test = cd.simulate(world, 10_000, seed=6).observations
    model = cd.HierarchicalTransitionModel(n_clusters=(12, 2), n_restarts=1).fit(train)
    units = unit_rows(model, test)  # the levels' units and the contexts
    refit = cd.metrics.bits_per_level(train, unit_rows(model, train), test, units)
    own = cd.metrics.bits_of(model.next_observation_model_, test, units)
    assert own == refit
