"""The experiment functions run at the quick scale and return JSON-ready dicts."""

from __future__ import annotations

import json

import pytest

from context_discovery import experiments
from context_discovery.learning.hierarchy import HierarchicalTransitionModel


def _roundtrip(result: experiments.FourRoomsFullResult | experiments.FourRoomsPartialResult
               | experiments.RoomsResult) -> dict:
    text = json.dumps(result.to_json(), allow_nan=False)
    return json.loads(text)


def test_fourrooms_full_quick() -> None:
    res = _roundtrip(experiments.fourrooms_full(quick=True))
    assert res["default"] >= 0.95
    assert set(res["variants"]) == {
        "njw/kmeans", "njw/agglomerative", "paper/kmeans", "paper/agglomerative"
    }


def test_fourrooms_partial_quick() -> None:
    res = _roundtrip(experiments.fourrooms_partial(quick=True))
    assert set(res["flat"]) == {"njw", "paper"}
    levels = res["hierarchy"]["levels"]
    assert len(levels) == len(res["hierarchy"]["n_clusters"])
    assert levels[-1]["n_units"] <= 4
    for row in levels:
        assert -1.0 <= row["ari"] <= 1.0


def test_rooms_quick() -> None:
    res = _roundtrip(experiments.rooms(quick=True))
    assert set(res["configs"]) == {"default", "paper"}
    for cfg in res["configs"].values():
        assert len(cfg["runs"]) == 2
        run = cfg["runs"][0]
        acc = run["top_accuracy_informed"]
        assert acc is None or 0.0 <= acc <= 1.0
        assert {"fit", "transform", "simulate"} <= set(run["seconds"])
        assert "bits" in run["levels"][-1]
        assert run["levels"][-1]["n_units"] <= 2
    assert res["configs"]["paper"]["summary"]["n_levels"] == 10


def test_rooms_custom_configs_and_object_sets() -> None:
    res = experiments.rooms(
        quick=True,
        seeds=(1,),
        object_sets=experiments.ALTERNATIVE_OBJECT_SETS,
        configs={"tiny": lambda: HierarchicalTransitionModel(n_clusters=(10, 2))},
        bits=False,
    )
    res = _roundtrip(res)
    assert list(res["configs"]) == ["tiny"]
    assert res["object_sets"] == {k: list(v) for k, v in
                                  experiments.ALTERNATIVE_OBJECT_SETS.items()}
    assert "bits" not in res["configs"]["tiny"]["runs"][0]["levels"][0]


@pytest.mark.parametrize("name", ["TRAIN_SEEDS", "VALIDATION_SEEDS"])
def test_reported_and_validation_seeds_are_disjoint(name: str) -> None:
    train = set(experiments.TRAIN_SEEDS) | {s + 1000 for s in experiments.TRAIN_SEEDS}
    val = {s for pair in experiments.VALIDATION_SEEDS for s in pair}
    assert not train & val
    assert getattr(experiments, name)


def test_ablation_quick_runs_each_change_on_validation_seeds():
    changes = {"defaults, 1 restart": {}, "no weighting": {"weighting": "none"}}
    result = experiments.ablation(changes=changes, quick=True)
    assert set(result["changes"]) == set(changes)
    assert not set(result["seeds"]) & set(experiments.TRAIN_SEEDS)
    assert result["changes"]["no weighting"]["params"] == {"weighting": "none"}
    for entry in result["changes"].values():
        acc = entry["summary"]["top_accuracy_informed"]
        assert acc["min"] <= acc["median"] <= acc["max"] <= 1.0
    # the defaults separate the room types at this small scale too (chance: 0.5)
    assert result["changes"]["defaults, 1 restart"]["summary"]["top_accuracy_informed"][
        "median"] >= 0.75
