"""Context discovery from continuous observations: the range-sensor rooms
world (:class:`~context_discovery.worlds.sensors.RangeSensorWorld`) through a
k-means codebook (:class:`~context_discovery.learning.discretize.ObservationCodebook`)
into :class:`~context_discovery.HierarchicalTransitionModel` with its defaults.

Protocol, as for the discrete rooms world: per training seed, a codebook is
fitted on (a subsample of) the training episodes, the episodes are coded,
the hierarchy is fitted on the codes, and its top level is scored on the
episodes of a held-out seed (``seed + 1000``): one-to-one context accuracy
(:func:`~context_discovery.metrics.context_accuracy`) over every step but
the first of each episode (all steps are in a room), beside the share of
those steps the top level covers (:func:`~context_discovery.metrics.coverage`).

Seeds. The sensor's defaults (``noise_std`` 0.1, ``max_range`` 2) and the
codebook size (64) were chosen on the development seeds
:data:`DEVELOPMENT_SEEDS` (0, 101-104; test seeds 1000, 1101-1104) only;
the reported numbers use the held-out seeds :data:`HELD_OUT_SEEDS` (11-15;
test seeds 1011-1015). What was measured there (top-level accuracy, median
[min, max] over the development seeds unless one seed is named):

* ``max_range`` (seed 0, noise-free, 2M training steps, 64 codes): 1: 0.979,
  2: 0.948, 3: 0.516, uncapped: 0.511 (uncapped ranges mostly encode where
  in the room the robot is); with noise 0.1, 1: 0.644 and 2: 0.951, so 2.
* codebook size (2M training, 1M test steps): noise 0.1: 64 codes 0.942
  [0.895, 0.954], 32 codes 0.842 [0.832, 0.917]; noise 0.2: 64 codes 0.855
  [0.814, 0.900], 32 codes 0.550 [0.501, 0.726]; 128 codes at noise 0.2
  (seed 0): 0.536. So 64.
* noise, quick runs (300k + 300k steps): 0.1: 0.806 [0.799, 0.918], 0.15:
  0.835 [0.609, 0.866], 0.2: 0.699 [0.557, 0.795]. The default, 0.1, is the
  level at which the quick run separates the types on every development
  seed; 0.2 (about one step in ten has a reading off by more than half a
  cell) is reported beside it.

Reported (held-out seeds 11-15, 10M training and 1M test steps, median
[min, max]; ``context-discovery reproduce continuous`` on 2026-12-21, the
same report field for field, timings aside, with ``--jobs 1`` and ``--jobs
2``; 22.6 and 8.2 minutes on 2 cores shared with other work):
default 0.996 [0.788, 0.999] (coverage 0.996 [0.986, 0.996]; seed 13 is the
0.788); noise-free 0.999 [0.995, 0.999]; noise 0.2: 0.996 [0.810, 0.999];
32 codes: 0.997 [0.993, 0.998]; 128 codes: 0.999 [0.998, 1.000]. (The
numbers before the context layer, the levels' top alone, were 0.942
[0.931, 0.952] for the default.)
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, InvalidTypeError
from ..files import to_jsonable
from ..learning import metrics
from ..learning.discretize import ObservationCodebook
from ..learning.hierarchy import HierarchicalTransitionModel
from ..validation import check_bool, check_int, check_n_jobs, check_seed
from ..worlds.sensors import RangeSensorWorld, SensorEpisodes
from .results import median_min_max
from .sweep import sweep

__all__ = ["continuous", "ContinuousRun", "ContinuousResult", "CONFIGURATIONS",
           "CONFIGURATION_PARAMETERS",
           "HELD_OUT_SEEDS", "DEVELOPMENT_SEEDS", "TEST_SEED_OFFSET"]

#: Training seeds of the reported runs.
HELD_OUT_SEEDS: tuple[int, ...] = (11, 12, 13, 14, 15)

#: Training seeds on which the defaults were chosen (never reported).
DEVELOPMENT_SEEDS: tuple[int, ...] = (0, 101, 102, 103, 104)

#: Test seed = training seed + this.
TEST_SEED_OFFSET = 1000

#: The configurations measured: sensor parameters (:class:`RangeSensorWorld`)
#: and codebook size. "default" is the sensor's and the codebook's defaults.
CONFIGURATIONS: dict[str, dict[str, Any]] = {
    "default": {},
    "noise-free": {"noise_std": 0.0},
    "noise 0.2": {"noise_std": 0.2},
    "32 codes": {"n_codes": 32},
    "128 codes": {"n_codes": 128},
}


#: The parameters a configuration may set.
CONFIGURATION_PARAMETERS: tuple[str, ...] = ("noise_std", "max_range", "n_codes")


@dataclass(frozen=True)
class ContinuousRun:
    """One configuration, one training seed, scored on its held-out seed."""

    configuration: str
    seed: int
    test_seed: int
    accuracy: float | None
    coverage: float
    n_codes_used: int
    n_train_episodes: int
    n_test_episodes: int
    seconds: dict[str, float]


@dataclass(frozen=True)
class ContinuousResult:
    """Every run and, per configuration, the median / min / max over seeds
    of the top-level accuracy and coverage."""

    quick: bool
    n_steps: int
    test_steps: int
    seeds: list[int]
    test_seeds: list[int]
    configurations: dict[str, dict[str, Any]]
    runs: list[ContinuousRun]
    summary: dict[str, dict[str, dict[str, float | None]]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The result as strictly JSON-compatible data."""
        return dict(to_jsonable(asdict(self)))


def score_top_level(model: HierarchicalTransitionModel, codes: list[np.ndarray],
                    test: SensorEpisodes) -> tuple[float | None, float]:
    """Accuracy of ``model.predict`` (the contexts, or the top level's units
    without a context layer; None when it never fires) and coverage over
    every test step but each episode's first."""
    units = model.predict(codes)
    scored = ~test.first_steps()
    accuracy = metrics.score_or_none(metrics.context_accuracy, units,
                                     test.step_contexts(), scored)
    return accuracy, metrics.coverage(units, scored)


def _run(name: str, params: Mapping[str, Any], train: SensorEpisodes, test: SensorEpisodes,
         seed: int) -> ContinuousRun:
    """Codebook, codes, hierarchy and score of one configuration and seed."""
    seconds: dict[str, float] = {}
    start = time.perf_counter()
    codebook = ObservationCodebook(n_codes=params.get("n_codes", 64), random_state=seed)
    train_codes = codebook.fit_transform(train.observations)
    test_codes = codebook.transform(test.observations)
    seconds["codebook"] = time.perf_counter() - start
    start = time.perf_counter()
    model = HierarchicalTransitionModel().fit(train_codes)
    seconds["fit"] = time.perf_counter() - start
    accuracy, covered = score_top_level(model, test_codes, test)
    return ContinuousRun(
        configuration=name, seed=seed, test_seed=seed + TEST_SEED_OFFSET, accuracy=accuracy,
        coverage=covered, n_codes_used=int(model.n_observations_),
        n_train_episodes=len(train.observations), n_test_episodes=len(test.observations),
        seconds=seconds,
    )


def _checked_configurations(configurations: object) -> dict[str, dict[str, Any]]:
    """Each configuration's parameters checked (by building its sensor and
    codebook) before anything runs."""
    if not isinstance(configurations, Mapping):
        raise InvalidTypeError(f"configurations must be a mapping of name to parameters, got "
                               f"{type(configurations).__name__}")
    checked = {}
    for name, params in configurations.items():
        if not isinstance(params, Mapping):
            raise InvalidTypeError(f"configurations[{name!r}] must be a mapping of parameters, "
                                   f"got {type(params).__name__}")
        unknown = sorted(set(params) - set(CONFIGURATION_PARAMETERS))
        if unknown:
            raise InvalidParameterError(f"configurations[{name!r}] has unknown parameter(s) "
                                        f"{unknown}; use {list(CONFIGURATION_PARAMETERS)}")
        RangeSensorWorld(**{k: v for k, v in params.items() if k != "n_codes"})
        ObservationCodebook(n_codes=params.get("n_codes", 64)).check_params()
        checked[str(name)] = dict(params)
    return checked


def _by_sensor(configurations: Mapping[str, Mapping[str, Any]]
               ) -> dict[tuple[tuple[str, Any], ...], list[str]]:
    """Configuration names grouped by their sensor parameters (all but ``n_codes``)."""
    groups: dict[tuple[tuple[str, Any], ...], list[str]] = {}
    for name, params in configurations.items():
        sensor = tuple(sorted((k, v) for k, v in params.items() if k != "n_codes"))
        groups.setdefault(sensor, []).append(name)
    return groups


def _sensor_runs(sensor: Mapping[str, Any], configurations: Mapping[str, Mapping[str, Any]],
                 seed: int, n_steps: int, test_steps: int) -> list[ContinuousRun]:
    """The runs of the configurations of one sensor on one training seed,
    on episodes walked once."""
    world = RangeSensorWorld(**sensor)
    train = world.episodes(n_steps, seed)
    test = world.episodes(test_steps, seed + TEST_SEED_OFFSET)
    return [_run(name, params, train, test, seed) for name, params in configurations.items()]


def continuous(
    seeds: Sequence[int] = HELD_OUT_SEEDS,
    quick: bool = False,
    n_steps: int = 10_000_000,
    test_steps: int = 1_000_000,
    configurations: Mapping[str, Mapping[str, Any]] | None = None,
    log: Callable[[str], None] | None = None,
    n_jobs: int = 1,
) -> ContinuousResult:
    """Context discovery on the range-sensor world, over training seeds.

    Parameters
    ----------
    seeds : sequence of int, default :data:`HELD_OUT_SEEDS`
        Training seeds; each is scored on ``seed + 1000``.
    quick : bool, default False
        300k training and 300k test steps, the default configuration only.
    n_steps, test_steps : int
        Steps of training and of test episodes (ignored when ``quick``).
    configurations : mapping, optional
        Name -> ``RangeSensorWorld`` parameters (``noise_std``,
        ``max_range``) and/or ``n_codes``; default :data:`CONFIGURATIONS`.
        Configurations with the same sensor share their episodes.
    log : callable(str), optional
        Called with one line per run, in run order.
    n_jobs : int, default 1
        Seeds x sensors at once (:func:`~context_discovery.reproduction.sweep.sweep`;
        -1: every core); the result does not depend on it.

    Returns
    -------
    ContinuousResult
    """
    quick = check_bool("quick", quick)
    n_jobs = check_n_jobs(n_jobs)
    seeds = [check_seed(s, f"seeds[{i}]") for i, s in enumerate(seeds)]
    for i, s in enumerate(seeds):
        check_seed(s + TEST_SEED_OFFSET, f"seeds[{i}] + {TEST_SEED_OFFSET} (its test seed)")
    if quick:
        n_steps, test_steps = 300_000, 300_000
        configurations = {"default": {}} if configurations is None else configurations
    n_steps, test_steps = check_int("n_steps", n_steps, 2), check_int("test_steps", test_steps, 2)
    configurations = _checked_configurations(
        CONFIGURATIONS if configurations is None else configurations)
    # configurations of one sensor share its episodes, simulated once per seed
    tasks = [(dict(sensor), {name: configurations[name] for name in names}, seed, n_steps,
              test_steps) for seed in seeds for sensor, names in _by_sensor(configurations).items()]
    runs: list[ContinuousRun] = []
    for group in sweep(_sensor_runs, tasks, n_jobs):
        runs.extend(group)
        if log is not None:
            for run in group:
                log(f"{run.configuration} seed {run.seed}: top accuracy {run.accuracy}, "
                    f"coverage {run.coverage:.3f}")
    summary = {
        name: {"accuracy": median_min_max([r.accuracy for r in runs if r.configuration == name]),
               "coverage": median_min_max([r.coverage for r in runs if r.configuration == name])}
        for name in configurations
    }
    return ContinuousResult(quick=quick, n_steps=n_steps, test_steps=test_steps, seeds=seeds,
                            test_seeds=[s + TEST_SEED_OFFSET for s in seeds],
                            configurations=configurations,
                            runs=runs, summary=summary)
