"""The fit of the defaults with the context layer's EM capped at 16
iterations (the defaults before EM ran to convergence) against the
defaults (16 to 64 iterations), alternated in one process on one walk of
the paper's world, so that both see the same machine load:

    python benches/bench_context_em.py [n_steps] [repeats]   # 10,000,000 and 3
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from functools import partial

import context_discovery as cd
from context_discovery.learning import contexts, hierarchy


def main(n_steps: int = 10_000_000, repeats: int = 3) -> None:
    walk = cd.simulate(cd.RoomsWorld(), n_steps, seed=0).observations
    variants: dict[str, Callable[..., object]] = {
        "EM capped at 16": partial(contexts.fit_context_layer, max_iter=16),
        "defaults (16-64)": contexts.fit_context_layer,
    }
    seconds: dict[str, list[float]] = {name: [] for name in variants}
    try:
        for _ in range(repeats):
            for name, fit_layer in variants.items():
                hierarchy.fit_context_layer = fit_layer  # type: ignore[assignment]
                t0 = time.perf_counter()
                cd.HierarchicalTransitionModel().fit(walk)
                seconds[name].append(time.perf_counter() - t0)
    finally:
        hierarchy.fit_context_layer = contexts.fit_context_layer
    for name, times in seconds.items():
        print(f"{name}: median {statistics.median(times):.2f} s over {repeats} fits "
              f"{[round(t, 2) for t in times]}")
    ratio = statistics.median(seconds["defaults (16-64)"]) / statistics.median(
        seconds["EM capped at 16"])
    print(f"defaults / capped: {ratio:.3f}x")


if __name__ == "__main__":
    main(*(int(float(a)) for a in sys.argv[1:3]))
