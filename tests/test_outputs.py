"""The estimator's outputs in the field's conventions: ``transform`` the
levels' units, ``predict`` the contexts, ``predict_proba`` their filtered
posteriors, ``predict_next_proba`` / ``score`` the next observation given
what they name; the tracker splits its outputs the same way."""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np
import pytest

import context_discovery as cd
from context_discovery.errors import InvalidParameterError

Fitted = tuple[cd.HierarchicalTransitionModel, np.ndarray, np.ndarray]


def _digest(row: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(row, dtype=np.int64).tobytes()).hexdigest()


@pytest.fixture(scope="module")
def defaults() -> Fitted:
    """The defaults on a 200k-step rooms walk (6 levels, 2 contexts on level 3)."""
    walk = cd.simulate(cd.RoomsWorld(), 200_000, seed=0).observations
    test = cd.simulate(cd.RoomsWorld(), 50_000, seed=1).observations
    return cd.HierarchicalTransitionModel().fit(walk), walk, test


@pytest.fixture(scope="module")
def paper() -> Fitted:
    walk = cd.simulate(cd.RoomsWorld(), 50_000, seed=1).observations
    test = cd.simulate(cd.RoomsWorld(), 20_000, seed=2).observations
    return cd.HierarchicalTransitionModel.paper().fit(walk), walk, test


def test_predict_is_the_context_row_transform_gave(defaults: Fitted) -> None:
    # sha256 of the int64 bytes of transform(...)[-1] at 559f6b4, before
    # transform lost its context row (the same numbers, under a new name)
    model, walk, test = defaults
    assert (model.n_levels_, model.n_contexts_, model.context_layer_.level) == (6, 2, 3)
    assert _digest(model.predict(test)) == (
        "5d8589781f56bd6da9cadcf6a1d0e2e4ec7198ea58a3170112958b1981c8a7d7")
    assert _digest(model.predict(walk)) == (
        "439d1c14f2af73b3a945ff76a4feaa1cdaf020dd71fc15bd68c34edb103a2929")
    assert model.transform(test).shape == (model.n_levels_, len(test))
    # and the scores of 559f6b4's score(test, level=...) ("predict" was level=-1)
    assert model.score(test) == model.score(test, given="context") == -0.6397745032088861
    assert model.score(test, given=0) == -0.5825052680445538
    assert model.score(test, given=None) == -0.6284029311767978
    assert model.score(test, given=-1) == -0.6431083465070848  # the top level now


def test_predict_proba_is_the_filtered_posterior(defaults: Fitted) -> None:
    model, _, test = defaults
    proba, contexts = model.predict_proba(test), model.predict(test)
    assert proba.dtype == np.float64 and proba.shape == (len(test), model.n_contexts_)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    known = contexts >= 0
    assert 0 < np.count_nonzero(~known) < 100
    # predict is the most probable context wherever a step has an event behind it
    np.testing.assert_array_equal(proba[known].argmax(axis=1), contexts[known])
    # before the first event: the layer's start distribution (the prior)
    np.testing.assert_array_equal(proba[~known], np.tile(model.context_layer_.start,
                                                         (np.count_nonzero(~known), 1)))
    # causal: a prefix has the same posteriors
    np.testing.assert_array_equal(model.predict_proba(test[:12_345]), proba[:12_345])
    # the posterior changes only at the layer's events (held in between)
    level = model.transform(test, levels=[model.context_layer_.level])[0]
    same = np.r_[False, level[1:] == level[:-1]]
    np.testing.assert_array_equal(proba[1:][same[1:]], proba[:-1][same[1:]])


def test_predict_proba_of_episodes_and_chunks(defaults: Fitted) -> None:
    model, _, test = defaults
    whole = model.predict_proba(test)
    episodes = model.predict_proba([test[:20_000], test[20_000:]])
    np.testing.assert_array_equal(episodes[:20_000], whole[:20_000])
    # the second episode starts from the prior again
    np.testing.assert_array_equal(episodes[20_000], model.context_layer_.start)
    np.testing.assert_array_equal(episodes[20_000:], model.predict_proba(test[20_000:]))
    chunks = cd.Chunks([test[:1_000], test[1_000:]])
    np.testing.assert_array_equal(model.predict_proba(chunks), whole)


def test_given_names_what_the_next_observation_is_conditioned_on(defaults: Fitted,
                                                                 paper: Fitted) -> None:
    model, _, test = defaults
    rows = model.predict_next_proba(test[:5_000])
    np.testing.assert_array_equal(rows, model.predict_next_proba(test[:5_000], given="context"))
    assert not np.array_equal(rows, model.predict_next_proba(test[:5_000], given=-1))
    np.testing.assert_array_equal(model.predict_next_proba(test[:5_000], given=-1),
                                  model.predict_next_proba(test[:5_000],
                                                           given=model.n_levels_ - 1))
    # without a context layer "predict" is the top level, as predict is
    pmodel, _, ptest = paper
    assert pmodel.score(ptest) == pmodel.score(ptest, given=-1) == pmodel.score(ptest, given=9)
    with pytest.raises(InvalidParameterError, match="given='context' needs a context layer"):
        pmodel.score(ptest, given="context")
    with pytest.raises(InvalidParameterError, match="predict_proba needs a context layer"):
        pmodel.predict_proba(ptest)


def test_fit_predict_is_fit_then_predict() -> None:
    walk = cd.simulate(cd.RoomsWorld(), 60_000, seed=4).observations
    model = cd.HierarchicalTransitionModel(n_clusters=(30, 30, 2), n_restarts=1)
    np.testing.assert_array_equal(model.fit_predict(walk), model.predict(walk))


def test_the_tracker_gives_the_levels_and_the_context_apart(defaults: Fitted) -> None:
    model, _, test = defaults
    levels, contexts = model.transform(test[:3_000]), model.predict(test[:3_000])
    tracker = model.tracker()
    assert tracker.n_levels == model.n_levels_
    assert tracker.context == -1  # no event yet
    got_units, got_contexts = [], []
    for x in test[:1_000]:
        got_units.append(tracker.update(int(x)))
        got_contexts.append(tracker.context)
    assert got_units[0].shape == (model.n_levels_,)
    np.testing.assert_array_equal(np.array(got_units).T, levels[:, :1_000])
    np.testing.assert_array_equal(got_contexts, contexts[:1_000])
    units, labels = tracker.update_many(test[1_000:2_000], contexts=True)
    np.testing.assert_array_equal(units, levels[:, 1_000:2_000])
    np.testing.assert_array_equal(labels, contexts[1_000:2_000])
    assert labels.dtype == units.dtype
    np.testing.assert_array_equal(tracker.update_many(test[2_000:3_000]), levels[:, 2_000:])
    assert tracker.context == contexts[2_999]  # filtered in update_many without contexts=True
    tracker.reset()
    assert tracker.context == -1


def test_a_tracker_without_a_context_layer_has_no_context(paper: Fitted) -> None:
    model, _, test = paper
    tracker = model.tracker()
    np.testing.assert_array_equal(tracker.update_many(test[:500]),
                                  model.transform(test[:500]))
    with pytest.raises(InvalidParameterError, match="the tracker has no context"):
        _ = tracker.context
    with pytest.raises(InvalidParameterError, match="contexts=True needs a context layer"):
        tracker.update_many(test[:10], contexts=True)


def _counting_checks(monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """Count the checks of observations: ``as_sequence`` (behind
    ``as_episodes``, and behind every public counting function) and the
    public next-observation model's own check of its symbols."""
    from context_discovery.learning import counting
    from context_discovery.learning.prediction import NextObservationModel

    calls = {"as_sequence": 0, "NextObservationModel._symbols": 0}

    def counted(name: str, f: Any) -> Any:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            calls[name] += 1
            return f(*args, **kwargs)
        return wrapper

    monkeypatch.setattr(counting, "as_sequence", counted("as_sequence", counting.as_sequence))
    monkeypatch.setattr(NextObservationModel, "_symbols", staticmethod(
        counted("NextObservationModel._symbols", NextObservationModel._symbols)))
    return calls


@pytest.mark.parametrize("episodes", [False, True])
def test_observations_are_checked_once_at_the_edge(monkeypatch: pytest.MonkeyPatch,
                                                   episodes: bool) -> None:
    # each public method checks its observations once (as_episodes) and the
    # kernels below do not check them again
    from context_discovery.learning.evaluation import unit_rows

    walk = cd.simulate(cd.RoomsWorld(), 30_000, seed=0).observations
    obs: Any = [walk[:10_000], walk[10_000:]] if episodes else walk
    short: Any = [walk[:1_000], walk[1_000:2_000]] if episodes else walk[:2_000]
    calls = _counting_checks(monkeypatch)
    model = cd.HierarchicalTransitionModel(n_clusters=(20, 8, 2), n_restarts=2)
    methods = {
        "fit": lambda: model.fit(obs),
        "transform": lambda: model.transform(obs),
        "predict": lambda: model.predict(obs),
        "predict_proba": lambda: model.predict_proba(obs),
        "predict_next_proba": lambda: model.predict_next_proba(short),
        "log_likelihood": lambda: model.log_likelihood(obs, given=0),
        "score": lambda: model.score(obs),
        "fit_predict": lambda: model.fit_predict(obs),
        "fit_transform": lambda: model.fit_transform(obs),
        "unit_rows": lambda: unit_rows(model, obs),
    }
    for name, method in methods.items():
        for key in calls:
            calls[key] = 0
        method()
        assert calls == {"as_sequence": 1, "NextObservationModel._symbols": 0}, name
    assert model.context_layer_ is not None  # the context layer's paths were taken
