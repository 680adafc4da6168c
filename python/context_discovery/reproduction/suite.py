"""The world suite experiment: every method on every world of
:data:`~context_discovery.worlds.suite.SUITE`, development and held-out worlds
reported apart, and the sample efficiency on the paper's world.

Protocol. A method is trained on a walk of each of the world's training
seeds and scored on a walk of the matching test seed: one-to-one accuracy
of its top-level labels (the contexts) on the informed steps
(:attr:`~context_discovery.worlds.markov.SourceWalk.informed`), the number
of contexts it reports, bits per step of next-symbol prediction where the
method predicts, and its fit time. One set of defaults for every world;
nothing is chosen per world. The methods other than the defaults are given
the true number of contexts.

Beside the methods, every world and seed has its *ceiling*: the supervised
bigram filter (``"ceiling"``, :data:`REFERENCE_METHODS`), which is given the
training walk's true contexts and so is a reference, never a method and
never a default (``reference: true`` in its runs and summaries). The
held-out set is the world family's held-out draws
(:mod:`context_discovery.worlds.family`); ``--worlds development`` runs the
20 named worlds and the family's development draws.

Regenerate: ``context-discovery reproduce suite`` (``--quick``: short walks,
one seed) and ``context-discovery reproduce peers``. Defaults are chosen by
the same runs scored on the validation seeds of the development worlds
(``run_suite(..., scored_on="validation")``; ``benches/validate_defaults.py``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Literal, get_args

import numpy as np

from ..errors import InvalidParameterError
from ..learning import metrics
from ..validation import check_choice, split_list
from ..worlds.suite import SPLITS, SUITE, SuiteWorld, suite_worlds
from .baselines import PEERS, Peer
from .results import median_min_max
from .sweep import sweep

__all__ = ["SuiteRun", "SuiteSelection", "SUITE_METHODS", "PEER_METHODS", "REFERENCE_METHODS",
           "NAMED", "TRAINING_LENGTHS", "run_suite", "summarize", "sample_efficiency"]

#: Methods of ``reproduce suite`` (all trained on the full walks), the
#: reference (:data:`REFERENCE_METHODS`) last.
SUITE_METHODS: tuple[str, ...] = ("defaults", "paper", "flat-spectral", "ceiling")
#: Methods of ``reproduce peers`` (the HMMs are slow: shorter walks, one seed).
PEER_METHODS: tuple[str, ...] = ("defaults", "hmm", "hmm-4x", "hmm-bic", "chmm",
                                 "flat-spectral", "ceiling")
#: References, not methods: ``"ceiling"``, the supervised bigram filter
#: (:class:`~context_discovery.reproduction.baselines.CeilingPeer`, labels used),
#: each world's ceiling for bigram evidence. Reported beside the methods,
#: marked ``reference`` in every run and summary, never a default.
REFERENCE_METHODS: tuple[str, ...] = ("ceiling",)
#: The ``--worlds`` word for the 20 named worlds (no family draw).
NAMED = "named"
#: The seeds a run is scored on: the test seeds (what is reported) or the
#: validation seeds (what defaults are chosen on; development worlds only).
ScoredOn = Literal["test", "validation"]
#: Training lengths of the sample-efficiency curve (paper's world).
TRAINING_LENGTHS: tuple[int, ...] = (100_000, 300_000, 1_000_000, 3_000_000, 10_000_000)


@dataclass(frozen=True)
class SuiteSelection:
    """The part of the suite a ``reproduce suite`` or ``reproduce peers``
    run covers: ``methods`` (names of
    :data:`~context_discovery.reproduction.baselines.PEERS`) and ``worlds``
    (names of :data:`~context_discovery.worlds.suite.SUITE`, in the
    suite's order); None: the experiment's own methods, every world."""

    methods: tuple[str, ...] | None = None
    worlds: tuple[str, ...] | None = None

    @classmethod
    def parse(cls, methods: str | None, worlds: str | None) -> SuiteSelection:
        """The selection of the command line's ``--methods`` and ``--worlds``
        (comma-separated names; a split name, ``development`` or
        ``held-out``, stands for its worlds, and ``named`` for the 20 named
        worlds).

        Raises
        ------
        InvalidParameterError
            For an empty list or a name the suite does not have.
        """
        named = _names("--worlds", worlds, (*SPLITS, NAMED, *SUITE))
        # by name and split, without building a family draw
        chosen = None if named is None else tuple(
            n for n in SUITE if n in named or SUITE.split_of(n) in named
            or (NAMED in named and n in SUITE.named))
        return cls(_names("--methods", methods, tuple(PEERS)), chosen)

    def arguments(self) -> tuple[str, ...]:
        """The command line's arguments for this selection."""
        return ((() if self.methods is None else ("--methods", ",".join(self.methods)))
                + (() if self.worlds is None else ("--worlds", ",".join(self.worlds))))

    def methods_or(self, default: Sequence[str]) -> tuple[str, ...]:
        """The methods selected, or ``default``."""
        return tuple(default) if self.methods is None else self.methods

    def world_list(self) -> list[SuiteWorld]:
        """The worlds selected (all of them by default)."""
        return suite_worlds(names=self.worlds)


def _names(option: str, text: str | None, known: tuple[str, ...]) -> tuple[str, ...] | None:
    """Comma-separated names of ``known`` (None stays None), duplicates dropped."""
    if text is None:
        return None
    names = split_list(option, text, "names")
    for name in names:
        if name not in known:
            raise InvalidParameterError(
                f"{option}: unknown name {name!r}; known: {', '.join(known)}")
    return tuple(dict.fromkeys(names))


@dataclass(frozen=True)
class SuiteRun:
    """One method trained on one walk of one world and scored on another."""

    world: str
    split: str
    method: str
    train_seed: int
    test_seed: int
    n_steps: int
    test_steps: int
    accuracy: float | None
    n_contexts_true: int
    n_contexts_found: int
    bits_per_step: float | None
    seconds_fit: float
    #: Levels of the hierarchy (the hierarchical methods; None for the others).
    n_levels: int | None = None
    #: A reference (:data:`REFERENCE_METHODS`: labels used), not a method.
    reference: bool = False

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def _score(peer: Peer, test_episodes: list[np.ndarray], context: np.ndarray,
           informed: np.ndarray) -> tuple[float | None, float | None]:
    """Accuracy on the informed steps (None when there is none: a world
    without hidden context) and bits per predicted step (None when the
    method does not predict)."""
    # a filter gives the labels and the likelihood of a walk in one run
    both = getattr(peer, "labels_and_log_likelihood", None)
    if both is not None:
        labels, log_likelihood = both(test_episodes)
    else:
        labels = peer.transform(test_episodes)
        predicts = getattr(peer, "log_likelihood", None)
        log_likelihood = None if predicts is None else predicts(test_episodes)
    accuracy = (metrics.score_or_none(metrics.context_accuracy, labels, context, informed)
                if informed.any() else None)
    bits = None
    if log_likelihood is not None:
        predicted = sum(len(e) for e in test_episodes) - len(test_episodes)
        bits = -float(log_likelihood) / math.log(2) / max(predicted, 1)
    return accuracy, bits


def _world_seed_runs(world_name: str, index: int, methods: Sequence[str], n_steps: int,
                     test_steps: int, factories: Mapping[str, Callable[[int], Peer]] | None,
                     scored_on: ScoredOn = "test") -> list[SuiteRun]:
    """Every method on the ``index``-th training / test (or validation) seed
    pair of one world (one task of :func:`run_suite`)."""
    world = SUITE[world_name]
    factories = PEERS if factories is None else factories
    scored = world.validation_seeds if scored_on == "validation" else world.test_seeds
    train_seed, test_seed = world.train_seeds[index], scored[index]
    train, test = world.walk(n_steps, train_seed), world.walk(test_steps, test_seed)
    runs = []
    for name in methods:
        peer = factories[name](world.n_contexts)
        t0 = time.perf_counter()
        peer.fit(train.episodes, np.asarray(train.context))
        seconds = time.perf_counter() - t0
        accuracy, bits = _score(peer, test.episodes, test.context, test.informed)
        levels = getattr(peer, "n_levels_", None)
        runs.append(SuiteRun(world.name, world.split, name, train_seed, test_seed, n_steps,
                             test_steps, accuracy, world.n_contexts, int(peer.n_contexts_),
                             bits, seconds, None if levels is None else int(levels),
                             name in REFERENCE_METHODS))
    return runs


def run_suite(
    worlds: Sequence[SuiteWorld] | None = None,
    methods: Sequence[str] = SUITE_METHODS,
    n_steps: int = 10_000_000,
    test_steps: int = 1_000_000,
    seeds: int = 5,
    factories: Mapping[str, Callable[[int], Peer]] | None = None,
    progress: Callable[[str], None] | None = None,
    n_jobs: int = 1,
    scored_on: ScoredOn = "test",
) -> list[SuiteRun]:
    """Every method on every world for the first ``seeds`` training seeds.

    Parameters
    ----------
    worlds : sequence of SuiteWorld, optional
        Worlds of :data:`~context_discovery.worlds.suite.SUITE`; default all
        of them.
    methods : sequence of str
        Names in ``factories``.
    n_steps, test_steps : int
        Training and test walk lengths.
    seeds : int
        How many of each world's training seeds (each with its test seed).
    factories : mapping, optional
        Name -> peer factory from the true number of contexts; default
        :data:`~context_discovery.reproduction.baselines.PEERS` (it must pickle
        when ``n_jobs != 1``).
    progress : callable(str), optional
        Called with one line per run, in order.
    n_jobs : int, default 1
        Worker processes for the (world, seed) tasks
        (:func:`~context_discovery.reproduction.sweep.sweep`); the runs are
        the same whatever ``n_jobs``.
    scored_on : {"test", "validation"}, default "test"
        The seeds of the walks the methods are scored on (``test_seed`` of
        each run). ``"validation"``, for choosing defaults, takes
        development worlds only.

    Raises
    ------
    InvalidParameterError
        ``scored_on`` is neither ``"test"`` nor ``"validation"``, or
        ``"validation"`` with a held-out world.
    """
    check_choice("scored_on", scored_on, get_args(ScoredOn))
    chosen = suite_worlds() if worlds is None else worlds
    held_out = [w.name for w in chosen if w.split != "development"]
    if scored_on == "validation" and held_out:
        raise InvalidParameterError(
            f"scored_on='validation' takes development worlds only; held-out: "
            f"{', '.join(held_out)} (held-out worlds are scored on their test seeds)")
    tasks = [(w.name, i, tuple(methods), n_steps, test_steps, factories, scored_on)
             for w in chosen for i in range(min(seeds, len(w.train_seeds)))]
    runs: list[SuiteRun] = []
    for done in sweep(_world_seed_runs, tasks, n_jobs):
        runs += done
        if progress is None:
            continue
        for run in done:
            acc = "n/a" if run.accuracy is None else f"{run.accuracy:.3f}"
            bits = "" if run.bits_per_step is None else f", {run.bits_per_step:.5f} bits/step"
            method = f"{run.method} (reference)" if run.reference else run.method
            progress(f"{run.world} seed {run.train_seed} {method}: accuracy {acc}, "
                     f"{run.n_contexts_found} contexts (true {run.n_contexts_true}), "
                     f"fit {run.seconds_fit:.1f} s{bits}")
    return runs


def summarize(runs: Sequence[SuiteRun]) -> dict[str, dict[str, dict[str, Any]]]:
    """World -> method -> median / min / max accuracy over the seeds, the
    share of runs that found the true number of contexts, the median bits
    per step and fit time, the levels of each run (None: not a hierarchy)
    and whether the method is a reference (:data:`REFERENCE_METHODS`)."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for run in runs:
        out.setdefault(run.world, {}).setdefault(run.method, {"runs": []})["runs"].append(run)
    for methods in out.values():
        for name, entry in methods.items():
            group: list[SuiteRun] = entry.pop("runs")
            bits = [r.bits_per_step for r in group if r.bits_per_step is not None]
            methods[name] = {
                "split": group[0].split,
                "reference": group[0].reference,
                "accuracy": median_min_max([r.accuracy for r in group]),
                "contexts_found": [r.n_contexts_found for r in group],
                "contexts_true": group[0].n_contexts_true,
                "contexts_right": float(np.mean([r.n_contexts_found == r.n_contexts_true
                                                 for r in group])),
                "bits_per_step": float(np.median(bits)) if bits else None,
                "seconds_fit": float(np.median([r.seconds_fit for r in group])),
                "levels": [r.n_levels for r in group],
            }
    return out


def sample_efficiency(world: SuiteWorld, lengths: Sequence[int] = TRAINING_LENGTHS,
                      seeds: int = 5, test_steps: int = 1_000_000,
                      progress: Callable[[str], None] | None = None,
                      n_jobs: int = 1) -> list[SuiteRun]:
    """The defaults on ``world`` trained on walks of each length."""
    runs: list[SuiteRun] = []
    for n in lengths:
        runs += run_suite([world], ("defaults",), n_steps=n, test_steps=test_steps,
                          seeds=seeds, progress=progress, n_jobs=n_jobs)
    return runs
