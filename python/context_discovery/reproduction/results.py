"""The typed results of :mod:`context_discovery.reproduction.experiments`.

Each result's ``to_json()`` gives the experiment's part of ``report.json``
(``metrics``); objects kept for figures (walks, models) are left out of it.
Timings are explicit :class:`StageSeconds` fields.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..learning.evaluation import LevelScores
from ..learning.hierarchy import HierarchicalTransitionModel
from ..worlds.simulation import Trajectory

__all__ = ["StageSeconds", "ClusteringScore", "FourRoomsFullResult", "FlatScore",
           "FourRoomsPartialResult", "RoomsRun", "RoomsConfig", "RoomsResult",
           "PAPER_FOURROOMS_FULL", "PAPER_FOURROOMS_PARTIAL", "PAPER_ROOMS", "median_min_max"]


@dataclass
class StageSeconds:
    """Wall time (seconds) of each stage of an experiment, summed over runs:
    walking, finding the type-specific observations, flat spectral
    embedding and clustering, fitting the hierarchy, transforming the test
    walks, scoring."""

    simulate: float = 0.0
    specific: float = 0.0
    cluster: float = 0.0
    fit: float = 0.0
    transform: float = 0.0
    score: float = 0.0

    def __add__(self, other: StageSeconds) -> StageSeconds:
        return StageSeconds(**{f.name: getattr(self, f.name) + getattr(other, f.name)
                               for f in fields(self)})

    def to_json(self) -> dict[str, float]:
        """The JSON form of the result, as written into ``report.json``."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _total(parts: Iterable[StageSeconds]) -> StageSeconds:
    return sum(parts, StageSeconds())


# --------------------------------------------------------------- four rooms
@dataclass(frozen=True)
class ClusteringScore:
    """One embedding/clustering variant of
    :func:`~context_discovery.reproduction.experiments.fourrooms_full`: ARI per state and per
    step against the rooms, and its embedding + clustering time."""

    ari_states: float
    ari_steps: float
    seconds: float

    def to_json(self) -> dict[str, float]:
        """The JSON form of the result, as written into ``report.json``."""
        return {"ari_states": self.ari_states, "ari_steps": self.ari_steps,
                "seconds": self.seconds}


@dataclass(frozen=True)
class FourRoomsFullResult:
    """:func:`~context_discovery.reproduction.experiments.fourrooms_full`'s result.
    ``trajectory`` (the walk) and the counts of its unique observations and
    transitions are not in :meth:`to_json`."""

    seed: int
    n_steps: int
    n_states: int
    n_components: int
    n_clusters: int
    variants: dict[str, ClusteringScore]
    seconds: StageSeconds
    n_observations: int
    n_transitions: int
    trajectory: Trajectory = field(repr=False)

    @property
    def default(self) -> float:
        """The ARI per state of the default variant (NJW embedding, k-means)."""
        return self.variants["njw/kmeans"].ari_states

    def stage_seconds(self) -> StageSeconds:
        return self.seconds + StageSeconds(cluster=sum(v.seconds for v in self.variants.values()))

    def to_json(self) -> dict[str, Any]:
        """The JSON form of the result, as written into ``report.json``."""
        return {
            "experiment": "fourrooms_full", "seed": self.seed, "n_steps": self.n_steps,
            "n_states": self.n_states, "n_components": self.n_components,
            "n_clusters": self.n_clusters, "default": self.default,
            "variants": {k: v.to_json() for k, v in self.variants.items()},
            "seconds": self.seconds.to_json(), "paper": PAPER_FOURROOMS_FULL,
        }


#: What the paper reports for each experiment (its figures; the rooms
#: world's counts), carried into the reports beside our numbers.
PAPER_FOURROOMS_FULL = "four dense clusters, one per room (Fig. 1; no number given)"
#: See :data:`PAPER_FOURROOMS_FULL`.
PAPER_FOURROOMS_PARTIAL = "flat: rooms not recognisable (Fig. 2; no number given)"
#: See :data:`PAPER_FOURROOMS_FULL`.
PAPER_ROOMS: dict[str, Any] = {
    "n_observations": 46, "n_transitions": 376,
    "top_level": "two units: y-room and s-room (Fig. 5; no number given)",
}


@dataclass(frozen=True)
class FlatScore:
    """Flat spectral clustering of the observations: ARI and one-to-one
    accuracy against the rooms on the held-out walk."""

    ari: float
    accuracy: float

    def to_json(self) -> dict[str, float]:
        """The JSON form of the result, as written into ``report.json``."""
        return {"ari": self.ari, "accuracy": self.accuracy}


@dataclass(frozen=True)
class FourRoomsPartialResult:
    """:func:`~context_discovery.reproduction.experiments.fourrooms_partial`'s result. The
    fitted ``model`` and both walks (``train``, ``test``) are kept for figures
    and are not in :meth:`to_json`."""

    seed: int
    test_seed: int
    n_steps: int
    n_observations: int
    flat: dict[str, FlatScore]
    n_clusters: tuple[int, ...]
    params: dict[str, Any]
    levels: list[LevelScores]
    seconds: StageSeconds
    model: HierarchicalTransitionModel = field(repr=False)
    train: Trajectory = field(repr=False)
    test: Trajectory = field(repr=False)

    def stage_seconds(self) -> StageSeconds:
        return self.seconds

    def to_json(self) -> dict[str, Any]:
        """The JSON form of the result, as written into ``report.json``."""
        levels = [{"n_units": lv.size.n_units, "ari": lv.ari, "nmi": lv.nmi,
                   "purity": lv.purity, "accuracy": lv.accuracy} for lv in self.levels]
        return {
            "experiment": "fourrooms_partial", "seed": self.seed, "test_seed": self.test_seed,
            "n_steps": self.n_steps, "n_observations": self.n_observations,
            "flat": {k: v.to_json() for k, v in self.flat.items()},
            "hierarchy": {"n_clusters": list(self.n_clusters), "params": self.params,
                          "levels": levels},
            "seconds": self.seconds.to_json(), "paper": PAPER_FOURROOMS_PARTIAL,
        }


@dataclass(frozen=True)
class RoomsRun:
    """One model trained on one walk and scored on a held-out walk
    (:func:`~context_discovery.reproduction.experiments.evaluate_rooms`)."""

    train_seed: int
    test_seed: int
    n_steps: int
    test_steps: int
    n_observations: int
    n_transitions: int
    n_rooms_train: int
    informed_fraction: float
    levels: list[LevelScores]
    seconds: StageSeconds
    params: dict[str, Any]

    @property
    def top(self) -> LevelScores:
        return self.levels[-1]

    def to_json(self) -> dict[str, Any]:
        """The JSON form of the result, as written into ``report.json``."""
        levels = []
        for lv in self.levels:
            row: dict[str, Any] = {"n_units": lv.size.n_units, "n_nodes": lv.size.n_nodes,
                   "n_events": lv.size.n_events, "accuracy_informed": lv.accuracy_informed,
                   "accuracy_inroom": lv.accuracy, "purity_informed": lv.purity_informed,
                   "coverage_informed": lv.coverage_informed,
                   "accuracy_informed_strict": lv.accuracy_informed_strict}
            if lv.bits is not None:
                row["bits"] = lv.bits
            levels.append(row)
        return {
            "train_seed": self.train_seed, "test_seed": self.test_seed,
            "n_steps": self.n_steps, "test_steps": self.test_steps,
            "n_observations": self.n_observations, "n_transitions": self.n_transitions,
            "n_rooms_train": self.n_rooms_train, "informed_fraction": self.informed_fraction,
            "top_accuracy_informed": self.top.accuracy_informed,
            "top_accuracy_inroom": self.top.accuracy,
            "top_coverage_informed": self.top.coverage_informed,
            "top_accuracy_informed_strict": self.top.accuracy_informed_strict,
            "levels": levels, "seconds": self.seconds.to_json(), "params": self.params,
        }


def median_min_max(values: Sequence[float | None]) -> dict[str, float | None]:
    """Median, min and max of the values that are not None (all None when
    every value is None): the ``[min, max]`` summaries of the reports."""
    arr = np.asarray([v for v in values if v is not None], dtype=np.float64)
    if arr.size == 0:
        return {"median": None, "min": None, "max": None}
    return {"median": float(np.median(arr)), "min": float(arr.min()), "max": float(arr.max())}


@dataclass(frozen=True)
class RoomsConfig:
    """The runs of one model configuration over the training seeds."""

    runs: list[RoomsRun]
    bits: bool

    def summary(self) -> dict[str, Any]:
        """Median / min / max over the runs of the top-level scores, bits
        per step and fit time."""
        tops = [r.top for r in self.runs]
        out: dict[str, Any] = {
            "top_accuracy_informed": median_min_max([t.accuracy_informed for t in tops]),
            "top_accuracy_inroom": median_min_max([t.accuracy for t in tops]),
            "top_accuracy_informed_strict": median_min_max(
                [t.accuracy_informed_strict for t in tops]),
            "top_coverage_informed": median_min_max([t.coverage_informed for t in tops]),
            "fit_seconds": median_min_max([r.seconds.fit for r in self.runs]),
            "n_levels": len(self.runs[0].levels),
        }
        if self.bits:
            for key in ("flat", "conditioned"):
                out[f"top_bits_{key}"] = median_min_max([(t.bits or {}).get(key) for t in tops])
        return out

    def to_json(self) -> dict[str, Any]:
        """The JSON form of the result, as written into ``report.json``."""
        return {"summary": self.summary(), "runs": [r.to_json() for r in self.runs]}


@dataclass(frozen=True)
class RoomsResult:
    """:func:`~context_discovery.reproduction.experiments.rooms`' result: the world's object
    sets, the walks, and per configuration name its :class:`RoomsConfig`."""

    object_sets: dict[str, list[str]]
    n_steps: int
    test_steps: int
    seeds: list[int]
    test_seeds: list[int]
    n_specific_observations: dict[int, int]
    seconds_specific: float
    configs: dict[str, RoomsConfig]

    def stage_seconds(self) -> StageSeconds:
        runs = (r.seconds for cfg in self.configs.values() for r in cfg.runs)
        return _total(runs) + StageSeconds(specific=self.seconds_specific)

    def to_json(self) -> dict[str, Any]:
        """The JSON form of the result, as written into ``report.json``."""
        return {
            "experiment": "rooms", "object_sets": self.object_sets, "n_steps": self.n_steps,
            "test_steps": self.test_steps, "seeds": self.seeds, "test_seeds": self.test_seeds,
            "n_specific_observations": self.n_specific_observations,
            "seconds_specific": self.seconds_specific, "paper": PAPER_ROOMS,
            "configs": {name: cfg.to_json() for name, cfg in self.configs.items()},
        }
