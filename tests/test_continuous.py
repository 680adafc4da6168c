"""The continuous-observations experiment: the range-sensor world through
the codebook into the hierarchy, scored on held-out episodes."""

from __future__ import annotations

import json

import pytest

from context_discovery.reproduction.continuous import (
    DEVELOPMENT_SEEDS,
    HELD_OUT_SEEDS,
    TEST_SEED_OFFSET,
    ContinuousResult,
    continuous,
)
from context_discovery.worlds.sensors import RangeSensorWorld, SensorEpisodes


@pytest.fixture(scope="module")
def quick() -> ContinuousResult:
    return continuous(seeds=HELD_OUT_SEEDS[:1], quick=True)


def test_quick_run_separates_the_room_types_well_above_chance(quick: ContinuousResult) -> None:
    # two room types: chance is 0.5; the development seeds' quick runs gave
    # 0.80-0.92 (noise 0.1, 64 codes)
    (run,) = quick.runs
    assert run.accuracy is not None and run.accuracy > 0.7
    assert run.coverage > 0.9
    assert quick.summary["default"]["accuracy"]["median"] == run.accuracy


def test_quick_run_records_its_protocol(quick: ContinuousResult) -> None:
    assert (quick.n_steps, quick.test_steps) == (300_000, 300_000)
    assert quick.seeds == [11] and quick.test_seeds == [11 + TEST_SEED_OFFSET]
    data = quick.to_json()
    assert json.loads(json.dumps(data)) == data
    assert data["runs"][0]["configuration"] == "default"
    assert set(data["runs"][0]["seconds"]) == {"codebook", "fit"}


def test_configurations_of_one_sensor_share_their_episodes(
        monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[float] = []
    episodes = RangeSensorWorld.episodes

    def counted(self: RangeSensorWorld, n_steps: int, seed: int = 0) -> SensorEpisodes:
        calls.append(self.noise_std)
        return episodes(self, n_steps, seed)

    monkeypatch.setattr(RangeSensorWorld, "episodes", counted)
    result = continuous(seeds=[0], n_steps=40_000, test_steps=20_000,
                        configurations={"a": {"n_codes": 8}, "b": {"n_codes": 12},
                                        "c": {"noise_std": 0.0, "n_codes": 8}})
    # one training and one test simulation per sensor, not per configuration
    assert calls == [0.1, 0.1, 0.0, 0.0]
    assert [r.configuration for r in result.runs] == ["a", "b", "c"]
    assert result.runs[0].n_codes_used <= 8 and result.runs[1].n_codes_used <= 12
    assert set(result.summary) == {"a", "b", "c"}


def test_development_and_held_out_seeds_are_disjoint() -> None:
    assert not set(DEVELOPMENT_SEEDS) & set(HELD_OUT_SEEDS)


def _without_seconds(result: ContinuousResult) -> dict[str, object]:
    data = result.to_json()
    for run in data["runs"]:
        del run["seconds"]
    return data


def test_two_runs_give_the_same_result_whatever_n_jobs() -> None:
    """The experiment is a function of its seeds: run twice, serially and in
    two worker processes (one thread each, where the serial run has every
    core's threads), every number but the timings is the same."""
    kwargs = {"seeds": [11], "n_steps": 20_000, "test_steps": 10_000,
              "configurations": {"default": {}, "16 codes": {"n_codes": 16},
                                 "noise 0.2": {"noise_std": 0.2}}}
    serial = _without_seconds(continuous(**kwargs, n_jobs=1))  # type: ignore[arg-type]
    assert serial == _without_seconds(continuous(**kwargs, n_jobs=1))  # type: ignore[arg-type]
    assert serial == _without_seconds(continuous(**kwargs, n_jobs=2))  # type: ignore[arg-type]
