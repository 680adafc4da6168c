"""The walk of a fixed map (no rooms regenerated) in plain numba against the
Rust core's ``simulate``, draw for draw (``docs/simulation.md``)::

    pip install numba
    python benches/bench_numba.py                 # the four-room map, 10M steps

Both make the same trajectory (checked: observations, positions, contexts);
each is timed end to end from Python after a warm-up call (numba's compile
not counted), the output arrays allocated in the call, median of
``--repeats`` runs, alternating. numba is not a dependency of the package.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

import context_discovery as cd


@numba.njit(cache=False)
def _splitmix(state: np.uint64) -> tuple[np.uint64, np.uint64]:
    state = state + np.uint64(0x9E3779B97F4A7C15)
    z = state
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return state, z ^ (z >> np.uint64(31))


@numba.njit(cache=False)
def _rotl(x: np.uint64, k: int) -> np.uint64:
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@numba.njit(cache=False)
def _next(s: np.ndarray) -> np.uint64:
    result = _rotl(s[1] * np.uint64(5), 7) * np.uint64(9)
    t = s[1] << np.uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@numba.njit(cache=False)
def _bounded(s: np.ndarray, n: int) -> int:
    return int(((_next(s) >> np.uint64(32)) * np.uint64(n)) >> np.uint64(32))


@numba.njit(cache=False)
def walk(occupied: np.ndarray, contexts: np.ndarray, n: int, seed: int
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``cd.simulate(grid, n, seed)``'s observations, positions and contexts
    for a map without objects (the start drawn as the rank of a free cell)."""
    h, w = occupied.shape
    s = np.empty(4, dtype=np.uint64)
    state = np.uint64(seed)
    for i in range(4):
        state, s[i] = _splitmix(state)
    free_r = np.empty(h * w, dtype=np.int64)
    free_c = np.empty(h * w, dtype=np.int64)
    n_free = 0
    for r in range(h):
        for c in range(w):
            if not occupied[r, c]:
                free_r[n_free], free_c[n_free] = r, c
                n_free += 1
    k = _bounded(s, n_free)
    r, c = free_r[k], free_c[k]
    obs = np.empty(n, dtype=np.uint16)
    pos = np.empty((n, 2), dtype=np.int16)
    ctx = np.empty(n, dtype=np.int8)
    dr = (-1, 1, 0, 0)
    dc = (0, 0, -1, 1)
    cand_r = np.empty(4, dtype=np.int64)
    cand_c = np.empty(4, dtype=np.int64)
    for t in range(n):
        code = 0
        for a in range(-1, 2):
            for b in range(-1, 2):
                if a == 0 and b == 0:
                    continue
                rr, cc = r + a, c + b
                if rr < 0 or rr >= h or cc < 0 or cc >= w or occupied[rr, cc]:
                    code |= 1 << (3 * (a + 1) + (b + 1))
        obs[t] = code
        pos[t, 0], pos[t, 1] = r, c
        ctx[t] = contexts[r, c]
        m = 0
        for i in range(4):
            rr, cc = r + dr[i], c + dc[i]
            if 0 <= rr < h and 0 <= cc < w and not occupied[rr, cc]:
                cand_r[m], cand_c[m] = rr, cc
                m += 1
        if m == 0:
            _bounded(s, 1)
        else:
            k = _bounded(s, m)
            r, c = cand_r[k], cand_c[k]
    return obs, pos, ctx


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=10_000_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    grid = cd.FourRooms()
    occupied = np.ascontiguousarray(grid.layout, dtype=np.bool_)
    contexts = np.ascontiguousarray(grid.contexts, dtype=np.int8)
    ours = cd.simulate(grid, 100_000, seed=3)
    obs, pos, ctx = walk(occupied, contexts, 100_000, 3)
    assert np.array_equal(obs, ours.observations), "observations differ"
    assert np.array_equal(pos, ours.positions) and np.array_equal(ctx, ours.context)
    rust, jit = [], []
    for i in range(args.repeats):
        t = time.perf_counter()
        cd.simulate(grid, args.steps, seed=i)
        rust.append(time.perf_counter() - t)
        t = time.perf_counter()
        walk(occupied, contexts, args.steps, i)
        jit.append(time.perf_counter() - t)
    r, j = float(np.median(rust)), float(np.median(jit))
    print(f"the four-room map, {args.steps:,} steps, the same trajectory from both: "
          f"Rust {r / args.steps * 1e9:.2f} ns/step, numba {j / args.steps * 1e9:.2f} ns/step "
          f"(numba {numba.__version__}): the core is {j / r:.2f}x as fast")


if __name__ == "__main__":
    main()
