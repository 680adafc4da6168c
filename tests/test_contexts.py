"""The context layer: the number of contexts found from the data, and the
contexts separated, on quick versions of suite worlds (measured values in the
comments; each threshold is well below them and well above chance)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import context_discovery as cd
from context_discovery.learning.contexts import (
    MAX_EM_EVENTS,
    MIN_ITER,
    ContextCandidate,
    ContextLayer,
    ContextSelection,
    count_unit_events,
    fit_context_layer,
    select_contexts,
    supported_contexts,
    unit_events,
)
from context_discovery.learning.contexts.em import _prefix
from context_discovery.learning.contexts.layer import _fill_steps
from context_discovery.learning.contexts.selection import (
    AUTO_CONTEXT_LEVELS,
    HELD_OUT_SHARE,
    MIN_STAY_RATIO,
    RANDOM_START_BLOCKS,
    random_blocks,
)
from context_discovery.learning.metrics import context_accuracy
from context_discovery.worlds.suite import SUITE


def fitted(name: str, n_steps: int) -> tuple[cd.HierarchicalTransitionModel, object]:
    world = SUITE[name]
    train, test = world.walk(n_steps, world.train_seeds[0]), world.walk(300_000,
                                                                         world.test_seeds[0])
    return cd.HierarchicalTransitionModel().fit(train.episodes), test


@pytest.mark.parametrize(("name", "n_steps", "threshold"), [
    ("shared-small", 1_000_000, 0.70),  # rare cues: 0.76 measured (top level alone: 0.68)
    ("shared-rare", 1_000_000, 0.70),   # the rarest cues: 0.82 (one context before #23)
    ("fourrooms", 1_000_000, 0.90),     # the four-room map: 0.998 (one context before #23)
    ("noisy-0.01", 1_000_000, 0.90),    # sensor noise: 0.992
    ("map-three", 1_000_000, 0.85),     # three rooms: 0.98 (top level alone: 0.67)
    ("three-types", 3_000_000, 0.85),   # three room types: 0.99 at 3M (top level: 0.59)
    ("chains-2", 1_000_000, 0.90),      # a non-grid source: 1.00 (top level: 0.98)
])
def test_contexts_found_and_separated(name: str, n_steps: int, threshold: float) -> None:
    model, test = fitted(name, n_steps)
    assert model.n_contexts_ == SUITE[name].n_contexts
    labels = model.predict(test.episodes)  # type: ignore[attr-defined]
    accuracy = context_accuracy(labels, test.context, test.informed)  # type: ignore[attr-defined]
    assert accuracy >= threshold


def test_a_single_markov_source_gets_one_context() -> None:
    model, test = fitted("chain-1", 1_000_000)
    assert model.n_contexts_ == 1
    selection = model.context_selection_
    assert selection is not None and selection.rule == "persistence"
    assert selection.candidates[0].accepted and not selection.candidates[1].accepted
    assert "1 context(s)" in selection.reason
    labels = model.predict(test.episodes)  # type: ignore[attr-defined]
    assert set(np.unique(labels)) <= {-1, 0}


@pytest.fixture(scope="module")
def small() -> tuple[cd.HierarchicalTransitionModel, np.ndarray]:
    walk = cd.simulate(cd.RoomsWorld(), 200_000, seed=0).observations
    return cd.HierarchicalTransitionModel(n_clusters=(30, 30, 30, 30, 2), n_restarts=1,
                                          n_contexts=2).fit(walk), walk


def test_the_contexts_are_causal_and_apart_from_the_levels(
        small: tuple[cd.HierarchicalTransitionModel, np.ndarray]) -> None:
    model, walk = small
    levels, contexts = model.transform(walk), model.predict(walk)
    assert levels.shape == (model.n_levels_, len(walk)) and contexts.shape == (len(walk),)
    assert contexts.dtype == levels.dtype
    assert model.n_contexts_ == 2 and model.context_selection_.rule == "given"
    assert set(np.unique(contexts)) <= {-1, 0, 1}
    for k in (1, 1000, 54_321):
        np.testing.assert_array_equal(model.predict(walk[:k]), contexts[:k])
    np.testing.assert_array_equal(model.transform(walk, levels=[-1, 0]), levels[[-1, 0]])
    # the filter of the layer's level's units, as the layer gives it
    layer = model.context_layer_
    np.testing.assert_array_equal(contexts, layer.labels(levels[layer.level], None,
                                                         dtype=levels.dtype))


def test_chunks_and_episodes_of_the_contexts(small: tuple[cd.HierarchicalTransitionModel,
                                                          np.ndarray]) -> None:
    model, walk = small
    levels, contexts = model.transform(walk), model.predict(walk)
    parts = [walk[:1], walk[1:70_000], walk[70_000:]]
    np.testing.assert_array_equal(np.concatenate(model.transform(cd.Chunks(parts)), axis=1),
                                  levels)
    np.testing.assert_array_equal(np.concatenate(model.predict(cd.Chunks(parts))), contexts)
    assert [c.shape for c in model.predict(cd.Chunks(parts))] == [(len(p),) for p in parts]
    # an episode starts afresh: its first steps have no context yet
    episodes = model.predict([walk[:100_000], walk[100_000:]])
    assert episodes[100_000] == -1
    np.testing.assert_array_equal(episodes[:100_000], contexts[:100_000])


def test_save_and_load_keep_the_context_layer(small: tuple[cd.HierarchicalTransitionModel,
                                                           np.ndarray], tmp_path) -> None:
    model, walk = small
    again = cd.HierarchicalTransitionModel.load(model.save(tmp_path / "m.npz"))
    np.testing.assert_array_equal(again.transform(walk), model.transform(walk))
    np.testing.assert_array_equal(again.predict(walk), model.predict(walk))
    np.testing.assert_array_equal(again.predict_proba(walk), model.predict_proba(walk))
    assert again.context_selection_ == model.context_selection_


def test_the_paper_model_has_no_context_layer() -> None:
    walk = cd.simulate(cd.RoomsWorld(), 50_000, seed=1).observations
    model = cd.HierarchicalTransitionModel.paper().fit(walk)
    assert model.context_layer_ is None and model.n_contexts_ is None
    assert model.transform(walk).shape == (10, len(walk))
    # predict gives the top level's units
    np.testing.assert_array_equal(model.predict(walk), model.transform(walk, levels=[-1])[0])


def test_unit_events_mark_changes_and_episode_starts() -> None:
    units = np.array([-1, 2, 2, 0, 0, -1, 1, 1, 3])
    starts = np.zeros(9, dtype=bool)
    starts[5] = True
    ev = unit_events(units, starts, n_units=4)
    np.testing.assert_array_equal(ev.steps, [1, 3, 6, 8])
    np.testing.assert_array_equal(ev.units, [2, 0, 1, 3])
    np.testing.assert_array_equal(ev.previous, [4, 2, 4, 1])
    np.testing.assert_array_equal(ev.starts, [True, False, True, False])


def _random_row(seed: int, low: int, high: int, n_units: int, start_rate: float
                ) -> tuple[np.random.Generator, int, np.ndarray, np.ndarray | None, int]:
    """A level's row of ``n_units`` units and -1s, ``low <= n < high`` steps,
    with episode starts (none for every third seed) and a unit before it
    (none for odd seeds); the generator goes on for the test's own draws."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(low, high))
    units = rng.integers(-1, n_units, n).astype(np.int8)
    starts = None if seed % 3 == 0 else rng.random(n) < start_rate
    before = -1 if seed % 2 else int(rng.integers(0, n_units))
    return rng, n, units, starts, before


@pytest.mark.parametrize("seed", range(30))
def test_the_first_unit_events_and_their_count_are_found_block_by_block(
        seed: int, monkeypatch) -> None:
    # blocks of 7 steps: events, episode starts and -1s fall across their edges
    from context_discovery.learning.contexts import layer
    monkeypatch.setattr(layer, "_EVENT_BLOCK", 7)
    _, n, units, starts, before = _random_row(seed, 0, 90, 3, 0.1)
    every = unit_events(units, starts, 3, before=before)
    assert count_unit_events(units, starts) == unit_events(units, starts, 3).units.shape[0]
    for m in (0, 1, 5, every.units.shape[0], every.units.shape[0] + 3):
        first = unit_events(units, starts, 3, before=before, max_events=m)
        for name in ("units", "previous", "starts", "steps"):
            np.testing.assert_array_equal(getattr(first, name), getattr(every, name)[:m])
        assert first.n_steps == n and first.step_starts is starts


def _held_labels(at_events, steps, step_starts, n, carry):
    """_fill_steps step by step: the latest event's label within the episode."""
    out, label, k = [], carry, 0
    for t in range(n):
        if step_starts is not None and step_starts[t] and t > steps[0]:
            label = -1  # a new episode after the first event: nothing known yet
        if k < len(steps) and steps[k] == t:
            label, k = int(at_events[k]), k + 1
        out.append(label)
    return out


@pytest.mark.parametrize("seed", range(40))
def test_fill_steps_holds_each_event_within_its_episode(seed: int) -> None:
    rng, n, units, starts, before = _random_row(seed, 1, 80, 4, 0.15)
    events = unit_events(units, starts, 4, before=before)
    if events.steps.size == 0:
        return
    at_events = rng.integers(0, 3, events.steps.size)
    carry = -1 if seed % 4 < 2 else 2
    for dtype in (np.int64, np.int8):
        got = _fill_steps(at_events, events, carry=carry, dtype=dtype)
        assert got.dtype == dtype
        assert got.tolist() == _held_labels(at_events, events.steps, starts, n, carry)


def _two_regimes(n_events: int = 20_000, dwell: int = 400, seed: int = 0,
                 ) -> tuple[object, np.ndarray]:
    """Unit events of two regimes over 6 shared units (one cycles up, the
    other down), switching every ``dwell`` events; and the true regime."""
    rng = np.random.default_rng(seed)
    regime = (np.arange(n_events) // dwell) % 2
    units = np.empty(n_events, dtype=np.int64)
    units[0] = 0
    for t in range(1, n_events):
        step = 1 if regime[t] == 0 else -1
        units[t] = (units[t - 1] + (step if rng.random() < 0.8 else 3)) % 6
    return unit_events(units, None, n_units=6), regime


def test_em_finds_two_lasting_regimes_and_more_iterations_do_not_lose() -> None:
    events, regime = _two_regimes()
    init = np.random.default_rng(1).integers(0, 2, len(regime))  # an uninformative start
    _, short_cand = fit_context_layer(events, init, 2, 6, 50.0, 0.02, min_iter=2, max_iter=2)
    layer, cand = fit_context_layer(events, init, 2, 6, 50.0, 0.02)
    assert min(cand.dwell) >= 50 and min(cand.share) >= 0.02  # a persistent iterate kept
    assert cand.log_likelihood >= short_cand.log_likelihood - 1e-9  # EM never loses
    # per-event likelihoods of each regime's chain, shape (e, 2)
    lik = layer.emission[:, events.previous, events.units].T
    agree = np.mean(np.argmax(lik, axis=1) == regime[events.steps])
    assert max(agree, 1 - agree) > 0.75  # each event's chain alone already tells the regimes


def test_em_without_a_persistent_iterate_returns_the_last_one() -> None:
    events, regime = _two_regimes()
    init = (np.arange(len(regime)) // 400) % 2
    never, cand = fit_context_layer(events, init, 2, 6, min_dwell=1e9, min_share=0.0)
    always, _ = fit_context_layer(events, init, 2, 6, min_dwell=0.0, min_share=0.0)
    assert min(cand.dwell) < 1e9  # nothing lasts 1e9 events
    # both run until the gain falls below tol: the same last iterate
    np.testing.assert_array_equal(never.transmat, always.transmat)


def test_em_reads_the_first_max_events_events() -> None:
    events, regime = _two_regimes()
    init = (np.arange(len(regime)) // 400) % 2
    head = _prefix(events, 5_000)
    assert head.units.shape[0] == 5_000 and head.n_steps == events.steps[5_000]
    capped, cand = fit_context_layer(events, init, 2, 6, max_events=5_000)
    alone, alone_cand = fit_context_layer(head, init[:5_000], 2, 6, max_events=None)
    np.testing.assert_array_equal(capped.emission, alone.emission)
    assert cand == alone_cand and cand.steps_per_event == head.n_steps / 5_000
    whole, whole_cand = fit_context_layer(events, init, 2, 6, max_events=None)
    assert whole_cand.steps_per_event == events.n_steps / events.units.shape[0]
    assert not np.array_equal(whole.emission, capped.emission)  # more events, other counts


def _candidate(dwell: tuple[float, ...], log_likelihood: float,
               held_out: float = float("nan")) -> ContextCandidate:
    k = len(dwell)
    return ContextCandidate(k, dwell, (1 / k,) * k, log_likelihood, False, 1.0, held_out)


def _select(candidates: list[ContextCandidate], min_dwell: float = 30.0) -> ContextSelection:
    layers = {c.n_contexts: c for c in candidates}

    def fit_k(k: int):  # type: ignore[no-untyped-def]
        return ContextLayer(-1, np.full((k, 2, 1), 1.0), np.eye(k), np.full(k, 1 / k)), layers[k]

    return select_contexts(fit_k, len(candidates), min_dwell, 0.02)[1]


def test_a_split_must_last_as_long_as_the_contexts_it_splits() -> None:
    # the four-room map at 10M steps, level 0 (events): K = 4 lasts 43-55
    # events, the fifth context 8 (a split of the level's own structure)
    rooms = [_candidate((math.inf,), -1.76), _candidate((94, 100), -1.61),
             _candidate((49, 92, 92), -1.54), _candidate((43, 47, 50, 55), -1.46),
             _candidate((8, 43, 47, 50, 55), -1.45)]
    selection = _select(rooms)
    assert selection.n_contexts == 4
    assert [c.accepted for c in selection.candidates] == [True, True, True, True, False]
    assert "a context of 5 lasts 8 events (< 30)" in selection.reason
    # the ratio rule, not the floor: a fifth context of 30 events (>= min_dwell)
    # under MIN_STAY_RATIO of the least lasting of four (43) is refused too
    short = [*rooms[:4], _candidate((10, 43, 47, 50, 55), -1.45)]
    assert _select(short, min_dwell=5.0).n_contexts == 4
    assert (f"a context of 5 lasts 10 events, under {MIN_STAY_RATIO:.2f} of the 43"
            in _select(short, min_dwell=5.0).reason)
    # a split as long as those before it is kept: its stays compare
    even = [*rooms[:4], _candidate((40, 43, 47, 50, 55), -1.45)]
    assert _select(even).n_contexts == 5


def test_a_split_must_explain_the_held_out_events_better() -> None:
    # chains-2 at 1M steps, level 5: two contexts fit EM's own events better
    # (-2.608 against -2.615) but the held-out ones worse (-2.635 against -2.630)
    one, two = _candidate((math.inf,), -2.615, -2.630), _candidate((207, 255), -2.608, -2.635)
    selection = _select([one, two])
    assert selection.n_contexts == 1
    assert "2 contexts explain the held-out events no better than 1" in selection.reason
    # without held-out events the training log-likelihood decides
    assert _select([_candidate((math.inf,), -2.615), _candidate((207, 255), -2.608)]
                   ).n_contexts == 2


def test_em_is_started_several_ways_and_keeps_the_most_likely(monkeypatch) -> None:
    events, regime = _two_regimes()
    calls: list[np.ndarray] = []
    real = fit_context_layer

    def spy(events, init, *args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(init)
        return real(events, init, *args, **kwargs)

    from context_discovery.learning.contexts import selection as sel
    monkeypatch.setattr(sel, "fit_context_layer", spy)
    top = np.zeros(len(regime), dtype=np.int64)  # a start that says nothing
    layer, cand = sel.best_start(events, 2, 6, None, lambda: top)
    # each start runs MIN_ITER iterations, then the most likely one goes on
    # (from its parameters: no labels)
    assert len(calls) == 1 + len(RANDOM_START_BLOCKS) + 1 and calls[-1] is None
    calls.pop()
    n_fit = len(calls[0])
    assert n_fit == len(regime) - int(len(regime) * HELD_OUT_SHARE)
    for init, block in zip(calls[1:], RANDOM_START_BLOCKS, strict=True):
        np.testing.assert_array_equal(init, random_blocks(n_fit, 2, block))
        assert np.all(init[:block] == init[0])  # one context a block
    # the kept start is the most likely one, and its held-out events scored
    fits = [real(_prefix(events, n_fit), init, 2, 6, max_events=None, max_iter=MIN_ITER)[1]
            for init in calls]
    assert cand.log_likelihood >= max(c.log_likelihood for c in fits) - 1e-12
    assert np.isfinite(cand.held_out_log_likelihood)
    assert min(cand.dwell) > 100  # the regimes last 400 events


def test_an_auto_context_level_keeps_the_layer_with_the_most_contexts() -> None:
    world = SUITE["chains-2"]
    train, test = world.walk(500_000, world.train_seeds[0]), world.walk(100_000,
                                                                         world.test_seeds[0])
    models = {level: cd.HierarchicalTransitionModel(n_restarts=1, context_level=level).fit(
        train.episodes) for level in (*AUTO_CONTEXT_LEVELS, "auto")}
    auto = models.pop("auto")
    found = {level: m.n_contexts_ for level, m in models.items()}
    # the most contexts; on a tie the one whose least lasting context lasts
    # the most steps (here 2 contexts on every level)
    lasting = {level: min(m.context_selection_.chosen.dwell_steps)
               for level, m in models.items()}
    kept = max(found, key=lambda level: (found[level], lasting[level], level))
    assert auto.context_layer_ is not None and auto.context_layer_.level == kept
    assert auto.n_contexts_ == found[kept]
    # (measured: 2 on levels 0 and 3; level 5 splits nothing that generalises)
    assert ("level 0: 2 context(s), level 3: 2 context(s), level 5: 1 context(s)"
            in auto.context_selection_.reason)
    # the layer kept is the one a model fixed at that level fits
    np.testing.assert_array_equal(auto.predict(test.episodes),
                                  models[kept].predict(test.episodes))


def test_em_reads_fewer_events_of_a_level_below_the_reference(monkeypatch) -> None:
    # level 0 of chains-2 changes unit about every step: EM reads (the first
    # 80% of) the first MAX_EM_EVENTS_LOW of its events (here lowered to
    # 20,000), the levels from the reference (3) up of the first MAX_EM_EVENTS
    from context_discovery.learning.contexts import selection

    calls: list[tuple[int, int]] = []
    real = selection.best_start

    def spy(events, n_contexts, n_units, max_events, top, *args):  # type: ignore[no-untyped-def]
        calls.append((max_events, events.units.shape[0]))
        return real(events, n_contexts, n_units, max_events, top, *args)

    monkeypatch.setattr(selection, "best_start", spy)
    monkeypatch.setattr(selection, "MAX_EM_EVENTS_LOW", 20_000)
    world = SUITE["chains-2"]
    cd.HierarchicalTransitionModel(n_restarts=1).fit(world.walk(300_000, world.train_seeds[0])
                                                     .episodes)
    low = [c for c in calls if c[0] == 20_000]
    high = [c for c in calls if c[0] == MAX_EM_EVENTS]
    assert low and high and len(low) + len(high) == len(calls)
    assert all(n > 20_000 for _, n in low)


def test_the_contexts_a_level_supports_are_five_events_per_cell() -> None:
    # five events per cell of each context's (30 + 1) x 30 table
    assert supported_contexts(2 * 5 * 31 * 30, 30) == 2
    assert supported_contexts(2 * 5 * 31 * 30 - 1, 30) == 1
    assert supported_contexts(0, 30) == 1


def test_an_auto_level_with_too_few_events_is_not_tried() -> None:
    # 1M steps of the paper's world: level 5 changes unit too rarely to fill
    # the tables of max_contexts = 6 contexts, so only level 3's layer is fitted
    walk = cd.simulate(cd.RoomsWorld(), 1_000_000, seed=0).observations
    model = cd.HierarchicalTransitionModel(n_restarts=1).fit(walk)
    assert model.context_layer_ is not None and model.context_layer_.level == 3
    n_units = model.levels_[5].n_units
    n_events = unit_events(model.transform(walk, levels=[5])[0], None, n_units).units.shape[0]
    supported = supported_contexts(n_events, n_units)
    assert supported < model.max_contexts
    assert (f"level 5: not tried ({n_events:,} events support {supported} of 6 contexts)"
            in model.context_selection_.reason)
    # the layer kept is the one a model fixed on level 3 fits
    fixed = cd.HierarchicalTransitionModel(n_restarts=1, context_level=3).fit(walk)
    assert model.n_contexts_ == fixed.n_contexts_ == 2
    np.testing.assert_array_equal(model.predict(walk[:50_000]),
                                  fixed.predict(walk[:50_000]))


def test_contexts_the_events_cannot_tell_apart_are_not_found() -> None:
    # issue #26: 0, 1, 0, 1, ... has no hidden context; every context of K > 1
    # had the same emissions, so EM kept its sticky start (a "dwell" of 100
    # events) and the rule reported 6 contexts that transform never told apart
    x = np.tile([0, 1], 50_000)
    model = cd.HierarchicalTransitionModel().fit(x)
    assert model.n_contexts_ == 1
    selection = model.context_selection_
    assert selection is not None
    assert "2 contexts explain the held-out events no better than 1" in selection.reason
    two = selection.candidates[1]
    assert not two.accepted
    assert two.held_out_log_likelihood <= selection.candidates[0].held_out_log_likelihood
    assert set(np.unique(model.predict(x))) <= {-1, 0}
