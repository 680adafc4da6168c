"""Timings of the hierarchy's native stages on a rooms-world walk: the fit
(defaults, the levels alone, and the restarts on two threads),
``transform`` (the core's one-pass chain over all levels), online tracking
(``ContextTracker.update`` per call, ``update_many`` in steps per second), the
fit-side level step between levels (``next_level``), and two walkers filled
on one thread against two threads (medians of a few runs; quote ratios from
one run, the machine is shared):

    python benches/bench_levels.py [n_steps]      # default 10,000,000
    python benches/bench_levels.py [n_steps] --tracker   # the tracker's timings only

The tracker is timed with the model's context layer (the default model's:
levels and contexts in one native call) and with the levels alone.
"""

from __future__ import annotations

import statistics
import sys
import time
import timeit
from collections.abc import Callable

import numpy as np

import context_discovery as cd
from context_discovery import _native
from context_discovery.learning.tracking import ContextTracker


def median_time(f: Callable[[], object], repeat: int = 3, warmup: bool = False) -> float:
    """Median wall time (s) of ``f()`` over ``repeat`` runs, after one
    unmeasured run if ``warmup``."""
    if warmup:
        f()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def level_steps(model: cd.HierarchicalTransitionModel, train: np.ndarray) -> float:
    """Seconds of ``next_level`` over every level of ``train``."""
    seq = train.astype(np.int64)
    starts = np.zeros(seq.shape[0], bool)
    starts[0] = True
    dur = np.ones(seq.shape[0])
    total = 0.0
    for level in model.levels_[:-1]:
        nodes = _native.lookup_transitions(seq, level.pairs, starts)
        t = time.perf_counter()
        seq, starts, dur = _native.next_level(nodes, starts, dur, level.units, True)
        total += time.perf_counter() - t
    return total


def tracker_speed(tracker: ContextTracker, test: np.ndarray) -> tuple[float, float]:
    """Microseconds per ``tracker.update`` call from Python (best of five
    runs of 200,000 calls) and ``update_many`` steps per second over
    ``test`` in one chunk."""
    update, x = tracker.update, int(test[0])
    calls = 200_000
    single = min(timeit.repeat(lambda: update(x), number=calls, repeat=5)) / calls
    many = median_time(lambda: tracker.update_many(test))
    return single * 1e6, test.shape[0] / many


def tracker_lines(model: cd.HierarchicalTransitionModel, test: np.ndarray) -> None:
    """Print the tracker's speeds with the context layer and without."""
    for what, layer in [("with the context layer", model.context_layer_),
                        ("levels alone", None)]:
        tracker = ContextTracker(model.levels_, bool(model.collapse_repeats), layer)
        single, steps = tracker_speed(tracker, test)
        print(f"tracker ({what}): update {single:.2f} us per call; update_many "
              f"{steps / 1e6:.0f}M steps/s")


def walker_ratio(world: cd.RoomsWorld, n: int) -> tuple[float, float]:
    """Seconds of ``simulate_many`` of two walks of ``n`` steps on one thread
    and on two (output arrays allocated in each run, as a user gets them)."""
    return (median_time(lambda: cd.simulate_many(world, n, (0, 1), n_threads=1), 5),
            median_time(lambda: cd.simulate_many(world, n, (0, 1), n_threads=2), 5))


def main(n: int, tracker_only: bool = False) -> None:
    world = cd.RoomsWorld()
    train = cd.simulate(world, n, seed=0).observations
    test = cd.simulate(world, n, seed=1).observations
    if tracker_only:
        model = cd.HierarchicalTransitionModel().fit(train)
        print(f"default model fitted on {n:,} steps ({model.n_levels_} levels, context layer on "
              f"level {model.context_layer_.level if model.context_layer_ else None}), "
              f"test walk of {n:,} steps")
        tracker_lines(model, test)
        return
    levels_only = median_time(lambda: cd.HierarchicalTransitionModel(n_contexts=None).fit(train))
    threaded = median_time(lambda: cd.HierarchicalTransitionModel(n_jobs=2).fit(train))
    model = cd.HierarchicalTransitionModel()
    fit = median_time(lambda: model.fit(train))
    print(f"fit, {n:,} steps, defaults (5 restarts, context layer): {fit:.2f} s; levels only "
          f"(n_contexts=None): {levels_only:.2f} s; restarts on 2 threads (n_jobs=2): "
          f"{threaded:.2f} s, {threaded / fit:.2f}x the serial fit")
    transform = median_time(lambda: model.transform(test))
    predict = median_time(lambda: model.predict(test))
    print(f"transform, {n:,} steps, {model.n_levels_} levels: {transform:.3f} s "
          f"({model.transform(test[:10]).dtype} output); predict (the contexts): {predict:.3f} s")
    tracker_lines(model, test)
    print(f"next_level over all levels of the training walk: {level_steps(model, train):.3f} s")
    serial, parallel = walker_ratio(world, n)
    print(f"2 walkers x {n:,} steps: one thread {serial:.3f} s, two threads {parallel:.3f} s, "
          f"{serial / parallel:.2f}x")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--tracker"]
    main(int(float(args[0])) if args else 10_000_000, tracker_only="--tracker" in sys.argv[1:])
