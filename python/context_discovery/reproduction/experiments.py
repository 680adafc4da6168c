"""The paper's experiments, as functions returning JSON-serialisable dicts.

* :func:`fourrooms_full`: four rooms, fully observable (paper Fig. 1):
  spectral clustering of the 104 states, adjusted Rand index against the rooms.
* :func:`fourrooms_partial`: four rooms, 3x3 neighbourhood observations (paper
  Fig. 2): flat spectral clustering of the observations, and what the
  hierarchy recovers.
* :func:`rooms`: the rooms world (paper Sec. III): the hierarchy with the
  defaults and with the paper's settings, trained on long walks and scored on
  held-out walks of other seeds.

Every function takes ``quick=True`` for a run of a few seconds (small walks),
used by ``context-discovery reproduce --quick`` and the tests. Timings of each
stage are in the result (seconds, wall clock).

Seeds. The reported rooms-world numbers use training seeds 11..15 and test
seeds 1011..1015; the defaults of :class:`HierarchicalTransitionModel` were
chosen on other walks (training seeds 0 and 101..104, test seeds 100 and
201..204), so the reported numbers are not tuned on their own test walks.

Measured (10M training steps, 1M-step test walks, top level, informed in-room
steps, median [min, max] over the 5 training seeds):

* defaults, y/s rooms: 0.973 [0.938, 0.986]; t/l rooms: 0.970 [0.960, 0.978];
* paper settings (``HierarchicalTransitionModel.paper()``), y/s rooms: 0.740
  [0.664, 0.820]; t/l rooms: 0.589 [0.556, 1.000], both over the seeds whose
  test walk reaches the top level at all (4 of 5): the paper's top level has
  only 13-424 events in 10M steps and covers 0-92% of the informed test steps
  (``top_coverage_informed``; ``top_accuracy_informed_strict`` counts the
  uncovered steps as wrong).

Regenerate: ``rooms()``, ``rooms(object_sets=ALTERNATIVE_OBJECT_SETS)``,
``fourrooms_full(seed)`` and ``fourrooms_partial(seed)``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..files import to_jsonable
from ..learning import counting, metrics, spectral
from ..learning.hierarchy import HierarchicalTransitionModel
from ..worlds.grids import FourRooms
from ..worlds.rooms import RoomsWorld
from ..worlds.simulation import Trajectory, simulate

__all__ = [
    "fourrooms_full",
    "fourrooms_partial",
    "rooms",
    "evaluate_rooms",
    "ALTERNATIVE_OBJECT_SETS",
    "TRAIN_SEEDS",
    "VALIDATION_SEEDS",
    "ABLATIONS",
    "ablation",
]

#: Training seeds of the reported rooms-world runs (test seed = seed + 1000).
TRAIN_SEEDS: tuple[int, ...] = (11, 12, 13, 14, 15)

#: Seeds used to choose the defaults (training seed, test seed).
VALIDATION_SEEDS: tuple[tuple[int, int], ...] = (
    (0, 100), (101, 201), (102, 202), (103, 203), (104, 204)
)

#: The one-at-a-time changes from the defaults that :func:`ablation` measures
#: (model parameters; each with a single restart unless it says otherwise).
ABLATIONS: dict[str, dict[str, Any]] = {
    "defaults, 1 restart": {"n_restarts": 1},
    "defaults (5 restarts)": {"n_restarts": 5},
    "weighting by count": {"weighting": "count"},
    "no weighting": {"weighting": "none"},
    "6 levels of 30, then 2": {"n_clusters": (30,) * 6 + (2,)},
    "10 levels of 30, then 2": {"n_clusters": (30,) * 10 + (2,)},
    "20 clusters per level": {"n_clusters": (20,) * 8 + (2,)},
    "40 clusters per level": {"n_clusters": (40,) * 8 + (2,)},
    "a shrinking end (30 x 7, 6, 2)": {"n_clusters": (30,) * 7 + (6, 2)},
    "no rare-node relabelling (min_count=0)": {"min_count": 0},
    "Ward instead of k-means": {"clustering": "agglomerative"},
    "the paper's embedding (eigenvectors of T)": {"embedding": "paper"},
    "the paper's schedule 20, 18, ..., 2": {"n_clusters": tuple(range(20, 0, -2))},
}

#: Another pair of object shapes, to check that the defaults are not tuned to
#: the y/s shapes: "T" shapes against "L" shapes.
ALTERNATIVE_OBJECT_SETS: dict[str, tuple[str, ...]] = {
    "t": ("###\n.#.",),
    "l": ("#.\n#.\n##",),
}


def _tick() -> float:
    return time.perf_counter()


# --------------------------------------------------------------- four rooms
def fourrooms_full(
    seed: int = 0, n_steps: int = 200_000, n_components: int = 4, n_clusters: int = 4,
    quick: bool = False,
) -> dict[str, Any]:
    """Four rooms, fully observable: cluster the states spectrally.

    The walk's ``"position"`` observations (one per free cell) give the state
    transition counts; each variant embeds the states in ``n_components``
    dimensions and clusters them into ``n_clusters``. Scored per state (each
    free cell once) with the adjusted Rand index against the rooms, hallway
    cells left out; the time-weighted ARI over the walk's steps is reported
    too.
    """
    if quick:
        n_steps = min(n_steps, 50_000)
    world = FourRooms()
    t0 = _tick()
    traj = simulate(world, n_steps, seed=seed, observation="position")
    t_sim = _tick() - t0
    n_states = world.n_free
    counts = counting.symbol_counts(traj.observations.astype(np.int64), n_states)
    cells = world.free_cells
    truth = world.contexts[cells[:, 0], cells[:, 1]].astype(np.int64)
    results: dict[str, Any] = {}
    for variant in ("njw", "paper"):
        for method in ("kmeans", "agglomerative"):
            t1 = _tick()
            emb = spectral.embed(counts, n_components, variant=variant)
            lab = spectral.cluster(emb, n_clusters, method=method, random_state=seed)
            el = _tick() - t1
            per_step = lab[traj.observations.astype(np.int64)]
            results[f"{variant}/{method}"] = {
                "ari_states": metrics.adjusted_rand(lab, truth),
                "ari_steps": metrics.adjusted_rand(per_step, traj.context.astype(np.int64)),
                "seconds": el,
            }
    return {
        "experiment": "fourrooms_full",
        "seed": seed,
        "n_steps": n_steps,
        "n_states": n_states,
        "n_components": n_components,
        "n_clusters": n_clusters,
        "default": results["njw/kmeans"]["ari_states"],
        "variants": results,
        "seconds": {"simulate": t_sim},
        "paper": "four dense clusters, one per room (Fig. 1; no number given)",
    }


def fourrooms_partial(
    seed: int = 0, n_steps: int = 1_000_000, test_seed: int | None = None,
    n_clusters: Sequence[int] = (30, 30, 30, 4), quick: bool = False,
    on_fit: Callable[[HierarchicalTransitionModel, Trajectory, Trajectory], None] | None = None,
) -> dict[str, Any]:
    """Four rooms, partially observable (3x3 neighbourhood observations).

    1. Flat: cluster the observations spectrally (4 dimensions, 4 clusters) by
       their transition graph and score each step's cluster against the room
       (ARI over in-room steps, hallways left out). The paper's point: this
       cannot recover the rooms.
    2. Hierarchy: a :class:`HierarchicalTransitionModel` with ``n_clusters``
       (last level 4 units), trained on the walk, scored per level on a
       held-out walk (``test_seed``, default ``seed + 1000``) by ARI and
       one-to-one accuracy against the room. The schedule (3 levels of 30,
       then 4) was chosen on walks of seeds 50 and 51 among 2-9 levels: the
       rooms are small (5x5), so fewer levels are needed than in the rooms
       world (top ARI 0.72 against 0.43 with 6 levels and 0.17 with 8).

    ``on_fit(model, train, test)``, if given, receives the fitted hierarchy and
    both walks (e.g. to draw figures without simulating and fitting again).
    """
    if quick:
        n_steps = min(n_steps, 100_000)
    test_seed = seed + 1000 if test_seed is None else test_seed
    world = FourRooms()
    t0 = _tick()
    train = simulate(world, n_steps, seed=seed)
    test = simulate(world, n_steps, seed=test_seed)
    t_sim = _tick() - t0
    obs = train.observations.astype(np.int64)
    counts = counting.symbol_counts(obs, 512)
    flat: dict[str, Any] = {}
    for variant in ("njw", "paper"):
        emb = spectral.embed(counts, 4, variant=variant)
        present = np.asarray(counts.sum(axis=1)).ravel() + np.asarray(counts.sum(axis=0)).ravel()
        lab = np.full(512, -1, dtype=np.int64)
        idx = np.flatnonzero(present > 0)
        lab[idx] = spectral.cluster(emb[idx], 4, method="kmeans", random_state=seed)
        per_step = lab[test.observations.astype(np.int64)]
        flat[variant] = {
            "ari": metrics.adjusted_rand(per_step, test.context.astype(np.int64)),
            "accuracy": metrics.context_accuracy(per_step, test.context.astype(np.int64)),
        }
    t1 = _tick()
    model = HierarchicalTransitionModel(n_clusters=tuple(n_clusters)).fit(obs)
    t_fit = _tick() - t1
    units = model.transform(test.observations)
    if on_fit is not None:
        on_fit(model, train, test)
    ctx = test.context.astype(np.int64)
    levels = []
    for li in range(model.n_levels_):
        levels.append({
            "n_units": int(model.levels_[li].n_units),
            "ari": metrics.adjusted_rand(units[li], ctx),
            "nmi": metrics.normalized_mutual_info(units[li], ctx),
            "purity": metrics.context_purity(units[li], ctx),
            "accuracy": metrics.context_accuracy(units[li], ctx),
        })
    return {
        "experiment": "fourrooms_partial",
        "seed": seed,
        "test_seed": test_seed,
        "n_steps": n_steps,
        "n_observations": int(np.unique(obs).shape[0]),
        "flat": flat,
        "hierarchy": {
            "n_clusters": list(map(int, n_clusters)),
            "params": {k: to_jsonable(v) for k, v in model.get_params().items()},
            "levels": levels,
        },
        "seconds": {"simulate": t_sim, "fit": t_fit},
        "paper": "flat: rooms not recognisable (Fig. 2; no number given)",
    }


# --------------------------------------------------------------- rooms world
def evaluate_rooms(
    model: HierarchicalTransitionModel,
    world: RoomsWorld,
    train_seed: int,
    test_seed: int,
    n_steps: int,
    test_steps: int,
    specific: Mapping[int, np.ndarray] | None = None,
    bits: bool = True,
) -> dict[str, Any]:
    """Train ``model`` on a walk of ``train_seed`` and score it on a walk of
    ``test_seed``: per level, one-to-one context accuracy on informed in-room
    steps and on all in-room steps, purity, bits per step (flat vs
    conditioned), events, and the stage timings."""
    timing: dict[str, float] = {}
    t = _tick()
    train = simulate(world, n_steps, seed=train_seed)
    test = simulate(world, test_steps, seed=test_seed)
    timing["simulate"] = _tick() - t
    if specific is None:
        specific = metrics.type_specific_observations(world)
    t = _tick()
    model.fit(train.observations)
    timing["fit"] = _tick() - t
    t = _tick()
    units = model.transform(test.observations)
    timing["transform"] = _tick() - t
    train_units = model.transform(train.observations) if bits else None
    ctx = test.context.astype(np.int64)
    inroom = ctx >= 0
    informed = metrics.informed_mask(test, specific)
    levels = []
    t = _tick()
    level_bits = (
        metrics.bits_per_level(train.observations, train_units, test.observations, units)
        if train_units is not None else None
    )
    score = metrics.score_or_none
    for li in range(model.n_levels_):
        row: dict[str, Any] = {
            "n_units": int(model.levels_[li].n_units),
            "n_nodes": int(model.levels_[li].pairs.shape[0]),
            "n_events": int(model.n_events_[li]),
            "accuracy_informed": score(metrics.context_accuracy, units[li], ctx, informed),
            "accuracy_inroom": score(metrics.context_accuracy, units[li], ctx, inroom),
            "purity_informed": score(metrics.context_purity, units[li], ctx, informed),
            # share of informed steps that have a unit at this level at all
            # (the rest is left out of the accuracies)
            "coverage_informed": float((units[li][informed] >= 0).mean())
            if informed.any() else 0.0,
        }
        # the same accuracy with steps that have no unit yet counted as wrong
        row["accuracy_informed_strict"] = (row["accuracy_informed"] or 0.0) * row[
            "coverage_informed"
        ]
        if level_bits is not None:
            row["bits"] = level_bits[li]
        levels.append(row)
    timing["score"] = _tick() - t
    tr_obs = train.observations.astype(np.int64)
    nodes0 = model.levels_[0].pairs
    return {
        "train_seed": int(train_seed),
        "test_seed": int(test_seed),
        "n_steps": int(n_steps),
        "test_steps": int(test_steps),
        "n_observations": int(np.unique(tr_obs).shape[0]),
        "n_transitions": int(nodes0.shape[0]),
        "n_rooms_train": int(train.room_ids.max()) + 1,
        "informed_fraction": float(informed.sum() / max(int(inroom.sum()), 1)),
        "top_accuracy_informed": levels[-1]["accuracy_informed"],
        "top_accuracy_inroom": levels[-1]["accuracy_inroom"],
        "top_coverage_informed": levels[-1]["coverage_informed"],
        "top_accuracy_informed_strict": levels[-1]["accuracy_informed_strict"],
        "levels": levels,
        "seconds": timing,
    }


def _summary(values: Sequence[float | None]) -> dict[str, float | None]:
    arr = np.asarray([v for v in values if v is not None], dtype=np.float64)
    if arr.size == 0:
        return {"median": None, "min": None, "max": None}
    return {"median": float(np.median(arr)), "min": float(arr.min()), "max": float(arr.max())}


def rooms(
    n_steps: int = 10_000_000,
    seeds: Sequence[int] = TRAIN_SEEDS,
    test_steps: int = 1_000_000,
    test_seed_offset: int = 1000,
    object_sets: Mapping[str, Sequence[str]] | None = None,
    configs: Mapping[str, Callable[[], HierarchicalTransitionModel]] | None = None,
    bits: bool = True,
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
    on_fit: Callable[[str, int, HierarchicalTransitionModel], None] | None = None,
) -> dict[str, Any]:
    """The rooms-world experiment: each configuration trained on a walk of
    every seed and scored on a held-out walk of ``seed + test_seed_offset``.

    Parameters
    ----------
    n_steps, test_steps : int
        Training and test walk lengths (paper: 10M training steps).
    seeds : sequence of int
        Training seeds (default :data:`TRAIN_SEEDS`).
    object_sets : mapping, optional
        The world's object sets (default: the y/s shapes); e.g.
        :data:`ALTERNATIVE_OBJECT_SETS`.
    configs : mapping of name to a model factory, optional
        Default: ``{"default": HierarchicalTransitionModel,
        "paper": HierarchicalTransitionModel.paper}``.
    bits : bool, default True
        Also compute bits per step per level (needs a transform of the
        training walk).
    quick : bool
        Small walks (500k training, 200k test steps, two seeds), a few seconds.
    progress : callable(str), optional
        Called with a short message after each run.
    on_fit : callable(name, seed, model), optional
        Called with each fitted model (configuration name, training seed), e.g.
        to keep one for figures without fitting it again.

    Returns
    -------
    dict
        Per configuration: the per-seed results (:func:`evaluate_rooms`) and
        the median / min / max over seeds of the top-level accuracies, the
        top-level bits per step and the fit time.
    """
    if quick:
        n_steps, test_steps, seeds = min(n_steps, 500_000), min(test_steps, 200_000), seeds[:2]
    world = RoomsWorld(object_sets=object_sets)
    if configs is None:
        configs = {
            "default": HierarchicalTransitionModel,
            "paper": HierarchicalTransitionModel.paper,
        }
    t = _tick()
    specific = metrics.type_specific_observations(world)
    t_specific = _tick() - t
    out: dict[str, Any] = {
        "experiment": "rooms",
        "object_sets": {k: list(v) for k, v in world.object_sets.items()},
        "n_steps": int(n_steps),
        "test_steps": int(test_steps),
        "seeds": [int(s) for s in seeds],
        "test_seeds": [int(s) + test_seed_offset for s in seeds],
        "n_specific_observations": {int(k): int(len(v)) for k, v in specific.items()},
        "seconds_specific": t_specific,
        "paper": {"n_observations": 46, "n_transitions": 376,
                  "top_level": "two units: y-room and s-room (Fig. 5; no number given)"},
        "configs": {},
    }
    for name, factory in configs.items():
        runs = []
        for s in seeds:
            model = factory()
            res = evaluate_rooms(
                model, world, int(s), int(s) + test_seed_offset, n_steps, test_steps,
                specific=specific, bits=bits,
            )
            res["params"] = {k: to_jsonable(v) for k, v in model.get_params().items()}
            runs.append(res)
            if on_fit is not None:
                on_fit(name, int(s), model)
            if progress is not None:
                acc = res["top_accuracy_informed"]
                progress(
                    f"{name} seed {s}: top accuracy "
                    f"{'n/a' if acc is None else f'{acc:.3f}'} (fit {res['seconds']['fit']:.1f} s)"
                )
        summary: dict[str, Any] = {
            "top_accuracy_informed": _summary([r["top_accuracy_informed"] for r in runs]),
            "top_accuracy_inroom": _summary([r["top_accuracy_inroom"] for r in runs]),
            "top_accuracy_informed_strict": _summary(
                [r["top_accuracy_informed_strict"] for r in runs]
            ),
            "top_coverage_informed": _summary([r["top_coverage_informed"] for r in runs]),
            "fit_seconds": _summary([r["seconds"]["fit"] for r in runs]),
            "n_levels": int(len(runs[0]["levels"])),
        }
        if bits:
            summary["top_bits_flat"] = _summary([r["levels"][-1]["bits"]["flat"] for r in runs])
            summary["top_bits_conditioned"] = _summary(
                [r["levels"][-1]["bits"]["conditioned"] for r in runs]
            )
        out["configs"][name] = {"summary": summary, "runs": runs}
    return out


def ablation(
    n_steps: int = 10_000_000,
    test_steps: int = 1_000_000,
    changes: Mapping[str, Mapping[str, Any]] | None = None,
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """How the defaults were chosen: each change of :data:`ABLATIONS` from the
    defaults (one restart unless the change sets ``n_restarts``), trained and
    scored on the validation walks (:data:`VALIDATION_SEEDS`), never on the
    reported ones (:data:`TRAIN_SEEDS`).

    Returns
    -------
    dict
        ``{"seeds", "test_seeds", "changes": {name: {"params", "summary"}}}``
        with the median / min / max top-level accuracy on informed steps.
    """
    changes = ABLATIONS if changes is None else changes
    seeds = [train for train, _ in VALIDATION_SEEDS]
    offsets = {test - train for train, test in VALIDATION_SEEDS}
    if len(offsets) != 1:
        raise ValueError("VALIDATION_SEEDS must share one train -> test seed offset")

    def factory(params: Mapping[str, Any]) -> Callable[[], HierarchicalTransitionModel]:
        return lambda: HierarchicalTransitionModel(**{"n_restarts": 1, **params})

    result = rooms(
        n_steps=n_steps, seeds=seeds, test_steps=test_steps, test_seed_offset=offsets.pop(),
        configs={name: factory(params) for name, params in changes.items()},
        bits=False, quick=quick, progress=progress,
    )
    return {
        "seeds": result["seeds"],
        "test_seeds": result["test_seeds"],
        "changes": {
            name: {"params": {k: to_jsonable(v) for k, v in changes[name].items()},
                   "summary": result["configs"][name]["summary"]}
            for name in changes
        },
    }
