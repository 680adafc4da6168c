"""The Gymnasium loop: let any policy explore, then fit on what it saw.

``import context_discovery.worlds.envs`` registers ``context_discovery/
FourRooms-v0`` and ``context_discovery/Rooms-v0``. ``collect_observations``
runs a policy (by default uniform over the valid moves) and returns one
observation array per episode, ready for ``fit``; with ``return_infos=True``
also the ``info`` entries (here the true room, to score the result). Needs
``pip install "context-discovery[gym]"``.
"""

import gymnasium as gym
import numpy as np

import context_discovery as cd
from context_discovery.worlds.envs import collect_observations

rng = np.random.default_rng(0)  # the custom policy's generator


def mostly_right(observation: int, info: dict) -> int:
    """A policy of your own: a valid move, preferring 3 (right) when it is valid."""
    valid = np.flatnonzero(info["action_mask"])
    return 3 if 3 in valid and rng.random() < 0.4 else int(rng.choice(valid))


env = gym.make("context_discovery/FourRooms-v0")  # 3x3 observations, 1,000-step episodes
train = collect_observations(env, 40_000, seed=0)
test, infos = collect_observations(env, 20_000, policy=mostly_right, seed=1, return_infos=True)
print(f"{len(train)} training episodes, {sum(map(len, train))} observations; "
      f"{len(test)} test episodes")

model = cd.HierarchicalTransitionModel(n_clusters=(20, 12, 4), n_restarts=1, min_count=10)
model.fit(train)  # no transition is counted across an episode boundary

contexts = np.concatenate([model.predict(episode) for episode in test])
rooms = np.concatenate([info["context"] for info in infos])
print(f"contexts found: {model.n_contexts_}; "
      f"accuracy against the four rooms {cd.metrics.context_accuracy(contexts, rooms):.3f}, "
      f"coverage {cd.metrics.coverage(contexts):.3f}")
env.close()
