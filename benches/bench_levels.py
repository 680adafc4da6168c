"""Timings of the native level chain, the fit-side level step and parallel
walkers against today's Python (medians of a few runs; 2-core machine):

    python benches/bench_levels.py [n_steps]
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

import context_discovery as cd
from context_discovery import _native
from context_discovery.learning import hierarchy as h


def median_time(f, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main(n: int) -> None:
    world = cd.RoomsWorld()
    train = cd.simulate(world, n, seed=0).observations
    t = time.perf_counter()
    model = cd.HierarchicalTransitionModel().fit(train)
    print(f"fit ({n} steps, 5 restarts): {time.perf_counter() - t:.2f} s")
    test = cd.simulate(world, n, seed=1).observations
    pairs = [lv.nodes for lv in model.levels_]
    units = [lv.labels for lv in model.levels_]
    levels = list(range(model.n_levels_))
    native = lambda: _native.transform_levels(test, None, pairs, units, True, levels, "int8")  # noqa: E731
    assert np.array_equal(native(), model.transform(test))
    tp = median_time(lambda: model.transform(test))
    tn = median_time(native)
    print(f"transform, {model.n_levels_} levels: python {tp:.3f} s, native {tn:.3f} s "
          f"(int8), {tp / tn:.1f}x")

    seq = train.astype(np.int64)
    starts = np.zeros(n, bool)
    starts[0] = True
    times = np.arange(n, dtype=np.int64)
    dur = np.ones(n)
    tot_p = tot_n = 0.0
    for li, level in enumerate(model.levels_[:-1]):
        nodes = _native.lookup_transitions(seq, level.nodes, starts)
        def py():
            s = h._node_stream(nodes, times, starts, True, dur)
            return h._relabel(s, level.labels, True)
        def nat():
            return _native.next_level(nodes, times, starts, dur, level.labels, True)
        a, b = median_time(py), median_time(nat)
        tot_p, tot_n = tot_p + a, tot_n + b
        print(f"  level {li}: {nodes.shape[0]:>9} nodes: python {a * 1e3:7.1f} ms, "
              f"native {b * 1e3:6.1f} ms")
        seq, times, starts, dur = nat()
    print(f"next_level, all levels: python {tot_p:.3f} s, native {tot_n:.3f} s, "
          f"{tot_p / tot_n:.1f}x")

    def walkers():
        w = world
        return [_native.Walker.rooms(w.size, w.corridor_length, [list(s) for s in w.shapes],
                                     list(w.room_types), w.n_objects, w.max_attempts,
                                     "neighborhood", None, seed) for seed in (0, 1)]
    bufs = [(np.empty(n, np.uint16), np.empty((n, 2), np.int16), np.empty(n, np.int8),
             np.empty(n, np.int32)) for _ in range(2)]
    lists = [list(x) for x in zip(*bufs)]
    def serial():
        for wk, b in zip(walkers(), bufs):
            _native.fill_many([wk], *([x] for x in b), 1)
    def parallel():
        _native.fill_many(walkers(), *lists, 2)
    ts = median_time(serial, 5)
    tq = median_time(parallel, 5)
    print(f"2 walkers x {n} steps: serial {ts:.3f} s, 2 threads {tq:.3f} s, {ts / tq:.2f}x")


if __name__ == "__main__":
    main(int(float(sys.argv[1])) if len(sys.argv) > 1 else 10_000_000)
