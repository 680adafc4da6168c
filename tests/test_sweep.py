"""Sweeps (seeds x configurations) through joblib: the same results, in the
same order, serially, on two worker processes and on a Dask cluster."""

from __future__ import annotations

from typing import Any

import joblib
import numpy as np
import pytest

import context_discovery as cd
from context_discovery.reproduction import experiments
from context_discovery.reproduction.continuous import continuous

SEEDS = (11, 12)
CONFIGS = {"default": cd.HierarchicalTransitionModel, "paper": cd.HierarchicalTransitionModel.paper}


def without_timings(data: Any) -> Any:
    """``data`` with every wall-time field left out (they differ run to run)."""
    if isinstance(data, dict):
        return {k: without_timings(v) for k, v in data.items() if "seconds" not in str(k)}
    if isinstance(data, list):
        return [without_timings(v) for v in data]
    return data


def small_sweep(n_jobs: int) -> tuple[dict[str, Any], list[str], dict[tuple[str, int], Any]]:
    """2 seeds x 2 configurations on short walks: the result without
    timings, the progress messages (without their fit times) and each fitted
    model's units on a fixed walk."""
    messages: list[str] = []
    units: dict[tuple[str, int], Any] = {}
    probe = cd.simulate(cd.RoomsWorld(), 20_000, seed=7).observations

    def on_fit(name: str, seed: int, model: cd.HierarchicalTransitionModel) -> None:
        units[(name, seed)] = model.transform(probe)

    result = experiments.rooms(n_steps=300_000, test_steps=100_000, seeds=SEEDS, configs=CONFIGS,
                               progress=lambda m: messages.append(m.split(" (fit")[0]),
                               on_fit=on_fit, n_jobs=n_jobs)
    return without_timings(result.to_json()), messages, units


@pytest.fixture(scope="module")
def serial() -> tuple[dict[str, Any], list[str], dict[tuple[str, int], Any]]:
    return small_sweep(n_jobs=1)


def assert_same_sweep(got: tuple, expected: tuple) -> None:
    assert got[0] == expected[0]
    assert got[1] == expected[1]
    assert list(got[2]) == list(expected[2])  # on_fit in the same order
    for key, units in expected[2].items():
        np.testing.assert_array_equal(got[2][key], units)


def test_the_serial_sweep_runs_configurations_then_seeds(serial: tuple) -> None:
    assert list(serial[2]) == [(name, s) for name in CONFIGS for s in SEEDS]
    assert [m.split(":")[0] for m in serial[1]] == [f"{n} seed {s}" for n in CONFIGS for s in SEEDS]


def test_two_worker_processes_give_the_serial_sweep(serial: tuple) -> None:
    assert_same_sweep(small_sweep(n_jobs=2), serial)


@pytest.mark.slow
def test_a_dask_cluster_gives_the_serial_sweep(serial: tuple) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster), joblib.parallel_config(backend="dask"):
        got = small_sweep(n_jobs=-1)
    assert_same_sweep(got, serial)


def test_the_ablation_factories_pickle_to_workers() -> None:
    changes = {"no weighting": {"weighting": "none"}, "20 clusters": {"n_clusters": (20, 2)}}
    kwargs: dict[str, Any] = {"n_steps": 200_000, "test_steps": 50_000, "changes": changes,
                              "quick": True}
    parallel = experiments.ablation(n_jobs=2, **kwargs)
    assert without_timings(parallel) == without_timings(experiments.ablation(**kwargs))


@pytest.mark.slow
def test_the_continuous_sweep_is_the_same_on_two_workers() -> None:
    kwargs: dict[str, Any] = {"seeds": SEEDS, "n_steps": 60_000, "test_steps": 30_000,
                              "configurations": {"default": {}, "32 codes": {"n_codes": 32}}}
    lines: list[str] = []
    parallel = continuous(n_jobs=2, log=lines.append, **kwargs)
    assert without_timings(parallel.to_json()) == without_timings(continuous(**kwargs).to_json())
    assert [line.split(":")[0] for line in lines] == [
        f"{name} seed {s}" for s in SEEDS for name in ("default", "32 codes")]
