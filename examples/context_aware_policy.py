"""A policy with the discovered context in its input.

Collect experience in ``context_discovery/FourRooms-v0``, fit a short-schedule
model, and wrap the environment in ``ContextObservation``: each observation
becomes ``{"observation": ..., "context": [context + 1]}``, the context the
model tracks online (``predict``; 0 before the first one of the episode). The policy here
keeps a heading and draws a new one whenever the context changes (a crude
"new room, new direction" rule); at the end it scores the context it was given
against the true room (``info["context"]``). Needs
``pip install "context-discovery[gym]"``.
"""

import time

import gymnasium as gym
import numpy as np

import context_discovery as cd
from context_discovery.agents import ContextObservation
from context_discovery.worlds.envs import collect_observations

env = gym.make("context_discovery/FourRooms-v0")  # 3x3 observations, 1,000-step episodes
model = cd.HierarchicalTransitionModel(n_clusters=(20, 12, 4), n_restarts=1, min_count=10)
model.fit(collect_observations(env, 40_000, seed=0))

env = ContextObservation(env, model)  # adds model.predict's value: the context
rng = np.random.default_rng(1)
heading, last_context = 0, None
contexts, rooms = [], []
obs, info = env.reset(seed=1)
start = time.perf_counter()
for _ in range(20_000):
    context = int(obs["context"][0])
    if context != last_context:  # a new context: a new heading
        heading, last_context = int(rng.integers(4)), context
    valid = np.flatnonzero(info["action_mask"])
    action = heading if heading in valid else int(rng.choice(valid))
    obs, _, terminated, truncated, info = env.step(action)
    contexts.append(int(obs["context"][0]) - 1)  # back to predict's values (-1: none yet)
    rooms.append(info["context"])
    if terminated or truncated:
        obs, info = env.reset()
seconds = time.perf_counter() - start
accuracy = cd.metrics.context_accuracy(np.array(contexts), np.array(rooms))
print(f"context in the policy's input: predict vs the true room, accuracy {accuracy:.3f}; "
      f"{len(contexts) / seconds:,.0f} wrapped steps/s")
env.close()
