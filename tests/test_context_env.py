"""The Gymnasium wrapper that adds the tracked context to each observation:
it passes ``check_env`` and its context is ``transform`` of the episodes."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import context_discovery as cd  # noqa: E402
from context_discovery.worlds.envs import (  # noqa: E402
    ContextObservation,
    FourRoomsEnv,
    collect_observations,
)


@pytest.fixture(scope="module")
def model() -> cd.HierarchicalTransitionModel:
    episodes = collect_observations(gym.make("context_discovery/FourRooms-v0"), 20_000, seed=0)
    # the environment tracks the levels (not the context layer)
    return cd.HierarchicalTransitionModel(n_clusters=(12, 4), n_restarts=1,
                                          n_contexts=None).fit(episodes)


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")
def test_check_env(model: cd.HierarchicalTransitionModel) -> None:
    from gymnasium.utils.env_checker import check_env
    check_env(ContextObservation(FourRoomsEnv(), model, levels=(0, -1)), skip_render_check=True)
    check_env(ContextObservation(FourRoomsEnv(observation="position"), model),
              skip_render_check=True)


def test_context_is_transform_of_the_episodes(model: cd.HierarchicalTransitionModel) -> None:
    env = ContextObservation(gym.make("context_discovery/FourRooms-v0", max_episode_steps=250),
                             model, levels=(-1, 0, -1))
    assert env.observation_space["context"].nvec.tolist() == [5, 13, 5]
    rng = np.random.default_rng(0)
    episodes: list[list[int]] = []
    contexts: list[np.ndarray] = []
    obs, info = env.reset(seed=4)
    for _ in range(3):
        episodes.append([int(obs["observation"])])
        contexts.append(obs["context"])
        done = False
        while not done:
            action = int(rng.choice(np.flatnonzero(info["action_mask"])))
            obs, _, terminated, truncated, info = env.step(action)
            assert obs in env.observation_space
            done = terminated or truncated
            if not done:
                episodes[-1].append(int(obs["observation"]))
                contexts.append(obs["context"])
        obs, info = env.reset()
    want = model.transform([np.array(e) for e in episodes], levels=[-1, 0, -1]).astype(np.int64)
    np.testing.assert_array_equal(np.array(contexts).T - 1, want)
    assert (want >= 0).any() and (want == -1).any()
