"""The world suite and its runner: the registry's split, labelled walks, and
run_suite / summarize on tiny walks (serial and on two workers alike)."""

from __future__ import annotations

import numpy as np
import pytest

from context_discovery.errors import InvalidParameterError
from context_discovery.reproduction import suite
from context_discovery.worlds.suite import SPLITS, SUITE, suite_worlds


def test_the_suite_has_both_splits_and_at_least_twelve_worlds() -> None:
    assert len(SUITE) >= 12
    for split in SPLITS:
        assert {w.split for w in suite_worlds(split)} == {split}
        assert all(SUITE.split_of(w.name) == split for w in suite_worlds(split))
    assert sum(len(suite_worlds(s)) for s in SPLITS) == len(SUITE)
    # the held-out set is the world family's held-out draws
    assert len(suite_worlds("held-out")) >= 40
    assert all(w.name.startswith("family-") for w in suite_worlds("held-out"))
    # the seed splits are disjoint in every world
    for w in SUITE.values():
        train, validation, test = set(w.train_seeds), set(w.validation_seeds), set(w.test_seeds)
        assert not (train & validation or train & test or validation & test)


def test_walks_are_labelled_and_deterministic() -> None:
    for name in ("paper", "map-three", "chains-2", "noisy-0.05"):
        a, b = SUITE[name].walk(20_000, 3), SUITE[name].walk(20_000, 3)
        n = sum(len(e) for e in a.episodes)
        assert a.context.shape == a.informed.shape == (n,)
        assert all(np.array_equal(x, y) for x, y in zip(a.episodes, b.episodes, strict=True))
        assert set(np.unique(a.context)) <= set(range(-1, SUITE[name].n_contexts))
        assert not (a.informed & (a.context < 0)).any()


def test_run_suite_and_its_summary_serial_and_on_two_workers() -> None:
    worlds = suite_worlds(names=["chains-2", "chain-1"])
    args = dict(methods=("defaults", "flat-spectral"), n_steps=30_000, test_steps=20_000,
                seeds=1)
    runs = suite.run_suite(worlds, **args)
    assert [(r.world, r.method) for r in runs] == [
        ("chains-2", "defaults"), ("chains-2", "flat-spectral"),
        ("chain-1", "defaults"), ("chain-1", "flat-spectral")]
    # a world without hidden context has no informed step to score
    assert runs[2].accuracy is None and runs[0].accuracy is not None
    assert runs[0].bits_per_step is not None and runs[1].bits_per_step is None
    summary = suite.summarize(runs)
    assert summary["chains-2"]["defaults"]["contexts_true"] == 2
    assert summary["chain-1"]["defaults"]["accuracy"]["median"] is None
    parallel = suite.run_suite(worlds, n_jobs=2, **args)
    strip = [{k: v for k, v in r.to_json().items() if k != "seconds_fit"} for r in runs]
    assert strip == [{k: v for k, v in r.to_json().items() if k != "seconds_fit"}
                     for r in parallel]


def test_a_selection_names_methods_and_worlds_or_splits() -> None:
    sel = suite.SuiteSelection.parse("defaults,paper,defaults", "held-out,paper")
    assert sel.methods == ("defaults", "paper")
    # the suite's order: the paper's world, then every held-out world
    assert sel.worlds == tuple(w.name for w in suite_worlds()
                               if w.name == "paper" or w.split == "held-out")
    assert sel.worlds[1:] == tuple(w.name for w in suite_worlds("held-out"))
    development = suite.SuiteSelection.parse(None, "development").world_list()
    assert development == suite_worlds("development")
    assert {"tl", "paper", "family-0000"} <= {w.name for w in development}
    assert [w.name for w in sel.world_list()] == list(sel.worlds)
    assert sel.methods_or(suite.SUITE_METHODS) == ("defaults", "paper")
    named = suite.SuiteSelection.parse(None, "named")
    assert named.worlds == tuple(suite.SUITE.named) and len(named.worlds) == 20
    everything = suite.SuiteSelection.parse(None, None)
    assert everything.world_list() == suite_worlds()
    assert everything.methods_or(suite.PEER_METHODS) == suite.PEER_METHODS


def test_the_hierarchical_methods_record_their_levels() -> None:
    runs = suite.run_suite(suite_worlds(names=["chains-2"]), ("defaults", "flat-spectral"),
                           n_steps=30_000, test_steps=10_000, seeds=1)
    assert runs[0].n_levels is not None and 2 <= runs[0].n_levels <= 9
    assert runs[1].n_levels is None
    assert suite.summarize(runs)["chains-2"]["defaults"]["levels"] == [runs[0].n_levels]


def test_validation_runs_score_development_worlds_on_their_validation_seeds() -> None:
    world = SUITE["chains-2"]
    args = dict(methods=("flat-spectral",), n_steps=20_000, test_steps=10_000, seeds=2)
    runs = suite.run_suite([world], scored_on="validation", **args)
    assert [(r.train_seed, r.test_seed) for r in runs] == list(
        zip(world.train_seeds[:2], world.validation_seeds[:2], strict=True))
    tested = suite.run_suite([world], **args)
    assert [r.test_seed for r in tested] == list(world.test_seeds[:2])
    assert [r.accuracy for r in runs] != [r.accuracy for r in tested]


def test_validation_runs_refuse_held_out_worlds_and_unknown_seed_splits() -> None:
    with pytest.raises(InvalidParameterError, match=r"held-out: family-10000"):
        suite.run_suite(suite_worlds(names=["paper", "family-10000"]), ("flat-spectral",),
                        n_steps=1_000, seeds=1, scored_on="validation")
    with pytest.raises(InvalidParameterError, match=r"scored_on"):
        suite.run_suite(suite_worlds(names=["paper"]), ("flat-spectral",), n_steps=1_000,
                        seeds=1, scored_on="train")


def test_the_ceiling_is_a_default_method_of_the_suite_marked_reference() -> None:
    assert "ceiling" in suite.SUITE_METHODS and "ceiling" in suite.PEER_METHODS
    assert suite.REFERENCE_METHODS == ("ceiling",)
    runs = suite.run_suite(suite_worlds(names=["chains-2"]), ("flat-spectral", "ceiling"),
                           n_steps=30_000, test_steps=10_000, seeds=1)
    assert [r.reference for r in runs] == [False, True]
    assert runs[1].accuracy is not None and runs[1].accuracy > 0.99
    assert runs[1].bits_per_step is not None
    summary = suite.summarize(runs)["chains-2"]
    assert summary["ceiling"]["reference"] and not summary["flat-spectral"]["reference"]
