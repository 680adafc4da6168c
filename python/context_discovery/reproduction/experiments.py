"""The paper's experiments, as functions returning typed results (each with
``to_json()``, the layout of ``report.json``'s ``metrics``).

* :func:`fourrooms_full`: four rooms, fully observable (paper Fig. 1):
  spectral clustering of the 104 states, adjusted Rand index against the rooms.
* :func:`fourrooms_partial`: four rooms, 3x3 neighbourhood observations (paper
  Fig. 2): flat spectral clustering of the observations, and what the
  hierarchy recovers.
* :func:`rooms`: the rooms world (paper Sec. III): the hierarchy with the
  defaults and with the paper's settings, trained on long walks and scored on
  held-out walks of other seeds.

Every function takes ``quick=True`` for a run of a few seconds (small walks),
used by ``context-discovery reproduce --quick`` and the tests. The results
are the typed classes of :mod:`.results` (re-exported here); the wall time
of each stage is in the result (:class:`StageSeconds`). Every level is scored
by :func:`context_discovery.learning.evaluation.evaluate_levels`.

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
from functools import partial
from typing import Any

import numpy as np

from ..files import to_jsonable
from ..learning import counting, metrics, spectral
from ..learning.evaluation import evaluate_levels
from ..learning.hierarchy import HierarchicalTransitionModel
from ..validation import check_n_jobs
from ..worlds.grids import FourRooms
from ..worlds.informed import informed_mask
from ..worlds.rooms import RoomsWorld
from ..worlds.simulation import Trajectory, simulate
from .baselines.flat import observation_clusters
from .results import (
    PAPER_FOURROOMS_FULL,
    PAPER_FOURROOMS_PARTIAL,
    PAPER_ROOMS,
    ClusteringScore,
    FlatScore,
    FourRoomsFullResult,
    FourRoomsPartialResult,
    RoomsConfig,
    RoomsResult,
    RoomsRun,
    StageSeconds,
)
from .sweep import sweep

__all__ = [
    "fourrooms_full",
    "fourrooms_partial",
    "rooms",
    "evaluate_rooms",
    "ablation",
    "StageSeconds",
    "ClusteringScore",
    "FourRoomsFullResult",
    "FlatScore",
    "FourRoomsPartialResult",
    "RoomsRun",
    "RoomsConfig",
    "RoomsResult",
    "PAPER_FOURROOMS_FULL",
    "PAPER_FOURROOMS_PARTIAL",
    "PAPER_ROOMS",
    "ALTERNATIVE_OBJECT_SETS",
    "TRAIN_SEEDS",
    "VALIDATION_SEEDS",
    "ABLATIONS",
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


def fourrooms_full(
    seed: int = 0, n_steps: int = 200_000, n_components: int = 4, n_clusters: int = 4,
    quick: bool = False,
) -> FourRoomsFullResult:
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
    t0 = time.perf_counter()
    traj = simulate(world, n_steps, seed=seed, observation="position")
    t_sim = time.perf_counter() - t0
    obs = traj.observations.astype(np.int64)
    counts = counting.symbol_counts(obs, world.n_free)
    cells = world.free_cells
    truth = world.contexts[cells[:, 0], cells[:, 1]].astype(np.int64)
    variants: dict[str, ClusteringScore] = {}
    for variant in ("njw", "paper"):
        t1 = time.perf_counter()
        emb = spectral.embed(counts, n_components, variant=variant)
        t_embed = time.perf_counter() - t1
        for method in ("kmeans", "agglomerative"):
            t1 = time.perf_counter()
            lab = spectral.cluster(emb, n_clusters, method=method, random_state=seed)
            # each variant/method is timed as if it ran alone: its embedding and clustering
            seconds = t_embed + time.perf_counter() - t1
            variants[f"{variant}/{method}"] = ClusteringScore(
                metrics.adjusted_rand(lab, truth),
                metrics.adjusted_rand(lab[obs], traj.context.astype(np.int64)), seconds,
            )
    return FourRoomsFullResult(
        seed=seed, n_steps=n_steps, n_states=world.n_free, n_components=n_components,
        n_clusters=n_clusters, variants=variants, seconds=StageSeconds(simulate=t_sim),
        n_observations=int(np.unique(obs).shape[0]),
        n_transitions=int(counting.transitions(obs)[1].shape[0]), trajectory=traj,
    )


def _flat_clustering(train: Trajectory, test: Trajectory, seed: int) -> dict[str, FlatScore]:
    """Cluster the 512 possible 3x3 observations by their transition graph
    (4 dimensions, 4 clusters) and score each test step's cluster."""
    counts = counting.symbol_counts(train.observations.astype(np.int64), 512)
    context = test.context.astype(np.int64)
    flat: dict[str, FlatScore] = {}
    variant: spectral.Variant
    for variant in ("njw", "paper"):
        lab = observation_clusters(counts, 4, variant, random_state=seed)
        per_step = lab[test.observations.astype(np.int64)]
        flat[variant] = FlatScore(metrics.adjusted_rand(per_step, context),
                                  metrics.context_accuracy(per_step, context))
    return flat


def fourrooms_partial(
    seed: int = 0, n_steps: int = 1_000_000, test_seed: int | None = None,
    n_clusters: Sequence[int] = (30, 30, 30, 4), quick: bool = False,
) -> FourRoomsPartialResult:
    """Four rooms, partially observable (3x3 neighbourhood observations).

    1. Flat: cluster the observations spectrally (4 dimensions, 4 clusters) by
       their transition graph and score each step's cluster against the room
       (ARI over in-room steps, hallways left out). The paper's point: this
       cannot recover the rooms.
    2. Hierarchy: a :class:`HierarchicalTransitionModel` with ``n_clusters`` (last level 4
       units), its levels only (``n_contexts=None``), trained on the walk, scored per level on a
       held-out walk (``test_seed``, default ``seed + 1000``) by ARI and one-to-one accuracy
       against the room. The schedule (3 levels of 30, then 4) was chosen on walks of seeds 50
       and 51 among 2-9 levels: the rooms are small (5x5), so fewer levels are needed than in
       the rooms world (top ARI 0.72 against 0.43 with 6 levels and 0.17 with 8).
    """
    if quick:
        n_steps = min(n_steps, 100_000)
    test_seed = seed + 1000 if test_seed is None else test_seed
    world = FourRooms()
    t0 = time.perf_counter()
    train = simulate(world, n_steps, seed=seed)
    test = simulate(world, n_steps, seed=test_seed)
    t_sim = time.perf_counter() - t0
    flat = _flat_clustering(train, test, seed)
    obs = train.observations.astype(np.int64)
    t1 = time.perf_counter()
    # the paper's experiment: the levels alone (rooms here last a few dozen
    # steps, shorter than the context layer can follow)
    model = HierarchicalTransitionModel(n_clusters=tuple(n_clusters), n_contexts=None).fit(obs)
    t_fit = time.perf_counter() - t1
    scored = evaluate_levels(model, test.observations, test.context)
    return FourRoomsPartialResult(
        seed=seed, test_seed=test_seed, n_steps=n_steps,
        n_observations=int(np.unique(obs).shape[0]), flat=flat,
        n_clusters=tuple(int(k) for k in n_clusters), params=_params(model),
        levels=scored.levels, model=model, train=train, test=test,
        seconds=StageSeconds(simulate=t_sim, fit=t_fit, transform=scored.seconds_transform,
                             score=scored.seconds_score),
    )


def _params(model: HierarchicalTransitionModel) -> dict[str, Any]:
    return {k: to_jsonable(v) for k, v in model.get_params().items()}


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
) -> RoomsRun:
    """Train ``model`` on a walk of ``train_seed`` and score it on a walk of
    ``test_seed``: per level, one-to-one context accuracy on informed in-room
    steps and on all in-room steps, purity, bits per step (flat vs
    conditioned), events, and the stage timings."""
    t0 = time.perf_counter()
    train = simulate(world, n_steps, seed=train_seed)
    test = simulate(world, test_steps, seed=test_seed)
    t_sim = time.perf_counter() - t0
    if specific is None:
        specific = world.type_specific_observations()
    t1 = time.perf_counter()
    model.fit(train.observations)
    t_fit = time.perf_counter() - t1
    informed = informed_mask(test, specific)
    # bits per step from the counts fit kept of this very training walk
    scored = evaluate_levels(model, test.observations, test.context, informed,
                             ari_nmi=False, bits=bits)
    in_room = int(np.count_nonzero(test.context >= 0))
    return RoomsRun(
        train_seed=int(train_seed), test_seed=int(test_seed), n_steps=int(n_steps),
        test_steps=int(test_steps),
        n_observations=int(np.unique(train.observations).shape[0]),
        n_transitions=scored.levels[0].size.n_nodes,
        n_rooms_train=int(train.room_ids.max()) + 1,
        informed_fraction=float(informed.sum() / max(in_room, 1)), levels=scored.levels,
        seconds=StageSeconds(simulate=t_sim, fit=t_fit, transform=scored.seconds_transform,
                             score=scored.seconds_score),
        params=_params(model),
    )


def _fit_and_evaluate(
    factory: Callable[[], HierarchicalTransitionModel], world: RoomsWorld, train_seed: int,
    test_seed: int, n_steps: int, test_steps: int, specific: Mapping[int, np.ndarray],
    bits: bool,
) -> tuple[RoomsRun, HierarchicalTransitionModel]:
    """One run of :func:`rooms`: a new model from ``factory``, trained and
    scored by :func:`evaluate_rooms`; the fitted model is returned too."""
    model = factory()
    run = evaluate_rooms(model, world, train_seed, test_seed, n_steps, test_steps,
                         specific=specific, bits=bits)
    return run, model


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
    n_jobs: int = 1,
) -> RoomsResult:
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
        Also compute bits per step per level (from the counts each fit keeps
        of its training walk).
    quick : bool
        Small walks (500k training, 200k test steps, two seeds), a few seconds.
    progress : callable(str), optional
        Called with a short message after each run.
    on_fit : callable(name, seed, model), optional
        Called with each fitted model (configuration name, training seed), e.g.
        to keep one for figures without fitting it again.
    n_jobs : int, default 1
        Runs at once (:func:`~context_discovery.reproduction.sweep.sweep`):
        1 one after the other in this process, -1 on every core, or on a
        Dask cluster under ``joblib.parallel_config(backend="dask")``. The
        results, and the order of the ``on_fit`` and ``progress`` calls (in
        this process, as each run comes back), do not depend on it; with
        ``n_jobs != 1`` the models ``on_fit`` gets are the workers' fitted
        models sent back (equal copies), and the factories are pickled to
        the workers (module-level functions and classes pickle everywhere).

    Returns
    -------
    RoomsResult
        Per configuration the per-seed runs (:func:`evaluate_rooms`) and their
        summary (median / min / max over seeds); ``to_json()`` for the report.
    """
    n_jobs = check_n_jobs(n_jobs)
    if quick:
        n_steps, test_steps, seeds = min(n_steps, 500_000), min(test_steps, 200_000), seeds[:2]
    world = RoomsWorld(object_sets=object_sets)
    if configs is None:
        configs = {"default": HierarchicalTransitionModel,
                   "paper": HierarchicalTransitionModel.paper}
    t0 = time.perf_counter()
    specific = world.type_specific_observations()
    t_specific = time.perf_counter() - t0
    tasks = [(configs[name], world, int(s), int(s) + test_seed_offset, n_steps, test_steps,
              specific, bits) for name in configs for s in seeds]
    runs: dict[str, list[RoomsRun]] = {name: [] for name in configs}
    names = [name for name in configs for _ in seeds]
    # each run is reported here, in task order, as it comes back
    for name, (run, model) in zip(names, sweep(_fit_and_evaluate, tasks, n_jobs), strict=True):
        runs[name].append(run)
        if on_fit is not None:
            on_fit(name, run.train_seed, model)
        if progress is not None:
            acc = run.top.accuracy_informed
            progress(f"{name} seed {run.train_seed}: top accuracy "
                     f"{'n/a' if acc is None else f'{acc:.3f}'} (fit {run.seconds.fit:.1f} s)")
    results = {name: RoomsConfig(runs[name], bits) for name in configs}
    return RoomsResult(
        object_sets={k: list(v) for k, v in world.object_sets.items()}, n_steps=int(n_steps),
        test_steps=int(test_steps), seeds=[int(s) for s in seeds],
        test_seeds=[int(s) + test_seed_offset for s in seeds],
        n_specific_observations={int(k): int(len(v)) for k, v in specific.items()},
        seconds_specific=t_specific, configs=results,
    )


def _one_restart_model(params: Mapping[str, Any]) -> HierarchicalTransitionModel:
    """The model of one :func:`ablation` change: the defaults with one
    restart and the levels only (the study of the levels' settings, made
    before the context layer; ``n_contexts=None``), then ``params`` (a
    module-level function, so it pickles)."""
    return HierarchicalTransitionModel(**{"n_restarts": 1, "n_contexts": None, **params})


def ablation(
    n_steps: int = 10_000_000,
    test_steps: int = 1_000_000,
    changes: Mapping[str, Mapping[str, Any]] | None = None,
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
    n_jobs: int = 1,
) -> dict[str, Any]:
    """How the defaults were chosen: each change of :data:`ABLATIONS` from the
    defaults (one restart unless the change sets ``n_restarts``), trained and
    scored on the validation walks (:data:`VALIDATION_SEEDS`), never on the
    reported ones (:data:`TRAIN_SEEDS`). ``n_jobs``: runs at once, as in
    :func:`rooms`.

    Returns
    -------
    dict
        JSON-ready ``{"seeds", "test_seeds", "changes": {name: {"params",
        "summary"}}}`` with the median / min / max top-level accuracy on
        informed steps.
    """
    changes = ABLATIONS if changes is None else changes
    seeds = [train for train, _ in VALIDATION_SEEDS]
    offsets = {test - train for train, test in VALIDATION_SEEDS}
    if len(offsets) != 1:
        raise ValueError("VALIDATION_SEEDS must share one train -> test seed offset")

    result = rooms(
        n_steps=n_steps, seeds=seeds, test_steps=test_steps, test_seed_offset=offsets.pop(),
        configs={name: partial(_one_restart_model, dict(params))
                 for name, params in changes.items()},
        bits=False, quick=quick, progress=progress, n_jobs=n_jobs,
    )
    return {
        "seeds": result.seeds,
        "test_seeds": result.test_seeds,
        "changes": {
            name: {"params": {k: to_jsonable(v) for k, v in changes[name].items()},
                   "summary": result.configs[name].summary()}
            for name in changes
        },
    }
