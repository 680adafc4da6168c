"""Fit the hierarchy to your own sequences.

Two hidden Markov sources over the same eight symbols take turns, switching
rarely (every few thousand steps); the data comes as several episodes, as a
list of 1-D integer arrays. The model never sees which source produced a
step; its contexts (``predict``) should tell the sources apart.
"""

import numpy as np

import context_discovery as cd

N_SYMBOLS = 8
rng = np.random.default_rng(0)


def source(shift: int) -> np.ndarray:
    """A transition matrix: from symbol ``a`` mostly to ``a + shift``."""
    p = np.full((N_SYMBOLS, N_SYMBOLS), 0.02)
    for a in range(N_SYMBOLS):
        p[a, (a + shift) % N_SYMBOLS] += 0.8
    return p / p.sum(axis=1, keepdims=True)


SOURCES = [source(1), source(3)]


def episode(n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """One episode: observations and the source (the hidden context) per step."""
    obs = np.empty(n_steps, dtype=np.int64)
    ctx = np.empty(n_steps, dtype=np.int64)
    s, x = int(rng.integers(2)), int(rng.integers(N_SYMBOLS))
    for t in range(n_steps):
        if rng.random() < 1 / 3000:  # a rare switch of the hidden source
            s = 1 - s
        x = int(rng.choice(N_SYMBOLS, p=SOURCES[s][x]))
        obs[t], ctx[t] = x, s
    return obs, ctx


train = [episode(20_000)[0] for _ in range(4)]  # episodes: no transition across them
test_obs, test_ctx = episode(30_000)

# A short schedule: 12 units, then 6, then the two we hope are the sources.
model = cd.HierarchicalTransitionModel(n_clusters=(12, 6, 2), n_restarts=1, min_count=5)
model.fit(train)
units = model.transform(test_obs)  # (n_levels, n_steps), the smallest int dtype; -1: no event yet

print(f"levels: {model.n_levels_}, units per level: {[lv.n_units for lv in model.levels_]}")
for level, row in enumerate(units):
    accuracy = cd.metrics.context_accuracy(row, test_ctx)
    print(f"level {level}: accuracy {accuracy:.3f}, coverage {cd.metrics.coverage(row):.3f}")
contexts = model.predict(test_obs)  # (n_steps,): the context layer's; -1: no event yet
accuracy = cd.metrics.context_accuracy(contexts, test_ctx)
print(f"context accuracy on the held-out episode: {accuracy:.3f} with {model.n_contexts_} "
      f"context(s) found (chance: about 0.5)")
