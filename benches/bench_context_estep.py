"""One E-step of the context layer (``_native.context_expected_counts``) on
random events, the median of several calls per number of contexts after one
untimed call (the first calls of a process are the slowest). Run it with two
installed builds to compare them side by side:

    python benches/bench_context_estep.py [n_events] [repeats]   # 1,000,000 and 7
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from context_discovery import _native

N_UNITS = 30


def events(n_events: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``previous``, ``units`` and ``starts`` of one episode of random unit changes."""
    units = np.random.default_rng(seed).integers(0, N_UNITS, n_events).astype(np.int64)
    previous = np.r_[N_UNITS, units[:-1]].astype(np.int64)
    starts = np.zeros(n_events, dtype=bool)
    starts[0] = True
    return previous, units, starts


def chain(k: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random emissions, sticky transitions (0.99 on the diagonal), a uniform start."""
    emission = np.random.default_rng(seed).random((k, N_UNITS + 1, N_UNITS))
    emission /= emission.sum(axis=2, keepdims=True)
    transmat = np.full((k, k), 0.01 / max(k - 1, 1))
    np.fill_diagonal(transmat, 0.99)
    return emission, transmat, np.full(k, 1.0 / k)


def main(n_events: int = 1_000_000, repeats: int = 7) -> None:
    ev = events(n_events)
    for k in (2, 3, 6):
        params = chain(k)
        _native.context_expected_counts(*ev, *params)  # warm-up, not timed
        seconds = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            _native.context_expected_counts(*ev, *params)
            seconds.append(time.perf_counter() - t0)
        median = statistics.median(seconds)
        print(f"{k} contexts: {median * 1e3:.1f} ms a call ({median / n_events * 1e9:.0f} ns "
              f"an event), median of {repeats}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
