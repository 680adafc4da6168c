"""Metrics on hand-made sequences with known answers."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import context_discovery as cd
from context_discovery import metrics


def test_context_accuracy_perfect_up_to_relabelling() -> None:
    units = np.array([0, 0, 1, 1, -1, 1])
    ctx = np.array([1, 1, 0, 0, 0, -1])
    assert metrics.context_accuracy(units, ctx) == 1.0  # -1 steps ignored


def test_context_accuracy_known_value_and_mask() -> None:
    units = np.array([0, 0, 0, 1, 1, 1, 1, 0])
    ctx = np.array([0, 0, 1, 1, 1, 1, 0, 0])
    # best map 0->0, 1->1: steps 0,1,3,4,5,7 right = 6 / 8
    assert metrics.context_accuracy(units, ctx) == pytest.approx(6 / 8)
    mask = np.array([True] * 4 + [False] * 4)
    assert metrics.context_accuracy(units, ctx, mask) == pytest.approx(3 / 4)


def test_context_accuracy_one_to_one_not_many_to_one() -> None:
    # three units, two contexts: one unit must stay unmatched (its steps wrong)
    units = np.array([0, 0, 1, 1, 2, 2])
    ctx = np.array([0, 0, 1, 1, 1, 1])
    assert metrics.context_accuracy(units, ctx) == pytest.approx(4 / 6)
    assert metrics.context_purity(units, ctx) == 1.0


def test_context_accuracy_errors() -> None:
    with pytest.raises(ValueError, match="no step"):
        metrics.context_accuracy(np.array([-1, -1]), np.array([0, 1]))
    with pytest.raises(ValueError):
        metrics.context_accuracy(np.array([0, 1]), np.array([0]))
    with pytest.raises(TypeError):
        metrics.context_accuracy(np.array([0.5, 1.0]), np.array([0, 1]))
    with pytest.raises(ValueError, match="mask"):
        metrics.context_accuracy(np.array([0, 1]), np.array([0, 1]), np.array([1, 0]))


def test_ari_nmi_helpers() -> None:
    a = np.array([0, 0, 1, 1, -1])
    b = np.array([1, 1, 0, 0, 0])
    assert metrics.adjusted_rand(a, b) == pytest.approx(1.0)
    assert metrics.normalized_mutual_info(a, b) == pytest.approx(1.0)
    c = np.array([0, 1, 0, 1, 0])
    assert metrics.adjusted_rand(c, b) < 0.1


def test_informed_mask_hand_made() -> None:
    # room 0 (type 0): specific obs 7 appears at step 3; room 1 (type 1):
    # obs 7 is not specific to type 1, obs 9 is, at step 8; -1 = corridor
    traj = SimpleNamespace(
        observations=np.array([0, 0, 1, 7, 0, 5, 0, 7, 9, 0, 0]),
        context=np.array([-1, 0, 0, 0, 0, -1, 1, 1, 1, 1, -1]),
        room_ids=np.array([0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1]),
    )
    specific = {0: np.array([7]), 1: np.array([9])}
    got = cd.worlds.informed_mask(traj, specific)
    expected = np.array([0, 0, 0, 1, 1, 0, 0, 0, 1, 1, 0], dtype=bool)
    np.testing.assert_array_equal(got, expected)
    # a flat list: any specific observation informs
    got = cd.worlds.informed_mask(traj, np.array([7, 9]))
    np.testing.assert_array_equal(got, np.array([0, 0, 0, 1, 1, 0, 0, 1, 1, 1, 0], dtype=bool))
    # default: specific observations derived from the trajectory itself: 1 only
    # in type 0, 7 in both, 9 only in type 1
    got = cd.worlds.informed_mask(traj)
    np.testing.assert_array_equal(got, np.array([0, 0, 1, 1, 1, 0, 0, 0, 1, 1, 0], dtype=bool))


def test_bits_per_step_conditioning_helps_when_units_know_the_context() -> None:
    # context A: 0 -> 1 -> 0 -> 1; context B: 0 -> 2 -> 0 -> 2
    rng = np.random.default_rng(0)
    obs, units = [], []
    for _ in range(200):
        ctx = int(rng.integers(2))
        obs += [0, 1 + ctx] * 10
        units += [ctx] * 20
    x = np.array(obs)
    u = np.array(units)
    res = metrics.bits_per_step(x, u, x, u)
    assert res["flat"] > 0.4  # after 0 the flat model is unsure: ~1 bit, half the steps
    assert res["conditioned"] < 0.05
    assert res["gain"] == pytest.approx(res["flat"] - res["conditioned"])
    # uninformative units: no gain beyond smoothing noise
    res0 = metrics.bits_per_step(x, np.zeros_like(u), x, np.zeros_like(u))
    assert res0["conditioned"] == pytest.approx(res0["flat"], abs=1e-3)


def test_bits_per_step_exact_small_case() -> None:
    # train: 0 1 0 1 (transitions 0->1, 1->0, 0->1); V = 2
    tr = np.array([0, 1, 0, 1])
    te = np.array([0, 1])
    res = metrics.bits_per_step(tr, -np.ones(4, int), te, -np.ones(2, int), alpha=1.0)
    # P0(1) = (2 + 1) / (3 + 3) = 0.5; P(1|0) = (2 + 0.5) / (2 + 1)
    assert res["flat"] == pytest.approx(-np.log2(2.5 / 3))
    assert res["conditioned"] == res["flat"]  # unit -1: flat model
    # an unseen observation still gets a finite cost
    res = metrics.bits_per_step(tr, np.zeros(4, int), np.array([0, 5]), np.zeros(2, int))
    assert np.isfinite(res["flat"]) and np.isfinite(res["conditioned"])


def test_bits_per_step_errors() -> None:
    with pytest.raises(ValueError):
        metrics.bits_per_step(np.array([0]), np.array([0]), np.array([0, 1]), np.array([0, 0]))
    with pytest.raises(ValueError):
        metrics.bits_per_step(np.array([0, 1]), np.array([0]), np.array([0, 1]), np.array([0, 0]))


def test_neighborhood_codes_match_simulation() -> None:
    room = cd.RoomsWorld(size=16, n_objects=3).sample_room(0, seed=1)
    traj = cd.simulate(room, 2000, seed=0)
    codes = cd.worlds.neighborhood_codes(room.layout)
    r, c = traj.positions[:, 0], traj.positions[:, 1]
    np.testing.assert_array_equal(codes[r, c], traj.observations)


def test_type_specific_observations_default_world() -> None:
    spec = cd.RoomsWorld().type_specific_observations(n_rooms=20)
    assert set(spec) == {0, 1}
    assert len(spec[0]) > 5 and len(spec[1]) > 5
    assert not set(spec[0].tolist()) & set(spec[1].tolist())
    assert 0 not in spec[0] and 0 not in spec[1]  # empty floor is shared


def test_bits_per_level_equals_bits_per_step_of_each_level() -> None:
    rng = np.random.default_rng(0)
    x_tr, x_te = rng.integers(0, 6, 500), rng.integers(0, 7, 200)
    u_tr, u_te = rng.integers(-1, 3, (3, 500)), rng.integers(-1, 4, (3, 200))
    mask = rng.random(199) < 0.7
    per_level = metrics.bits_per_level(x_tr, u_tr, x_te, u_te, mask=mask)
    assert len(per_level) == 3
    for level, res in enumerate(per_level):
        assert res == metrics.bits_per_step(x_tr, u_tr[level], x_te, u_te[level], mask=mask)
    assert len({res["flat"] for res in per_level}) == 1  # one flat model for all levels
    with pytest.raises(ValueError, match="matching shapes"):
        metrics.bits_per_level(x_tr, u_tr[0], x_te, u_te[0])


def test_score_or_none() -> None:
    assert metrics.score_or_none(lambda a, b=0: a + b, 1, b=2) == 3
    assert metrics.score_or_none(metrics.context_accuracy, np.array([-1]), np.array([0])) is None


def test_bits_per_step_is_the_next_observation_model() -> None:
    """One model for one job: bits_per_step is -mean log2 of
    NextObservationModel.proba_of, bit for bit."""
    from context_discovery.learning.prediction import NextObservationModel

    rng = np.random.default_rng(3)
    x_tr, x_te = rng.integers(0, 8, 700), rng.integers(0, 9, 300)
    u_tr, u_te = rng.integers(-1, 4, 700), rng.integers(-1, 5, 300)
    res = metrics.bits_per_step(x_tr, u_tr, x_te, u_te, alpha=0.5, beta=3.0)
    model = NextObservationModel(alpha=0.5, beta=3.0).fit(x_tr, [u_tr])
    assert res["flat"] == float(-np.mean(np.log2(model.proba_of(x_te))))
    assert res["conditioned"] == float(-np.mean(np.log2(model.proba_of(x_te, u_te, level=0))))
    assert res["n_steps"] == 299
