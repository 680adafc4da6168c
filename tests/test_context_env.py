"""The Gymnasium wrapper that adds the tracked context to each observation:
it passes ``check_env`` and its context is ``transform`` of the episodes."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import context_discovery as cd  # noqa: E402
from context_discovery.agents import ContextObservation  # noqa: E402
from context_discovery.worlds.envs import FourRoomsEnv, collect_observations  # noqa: E402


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


def test_context_is_transform_and_predict_of_the_episodes(
        model: cd.HierarchicalTransitionModel) -> None:
    # the top level, level 0, then predict (the top level: no context layer)
    env = ContextObservation(gym.make("context_discovery/FourRooms-v0", max_episode_steps=250),
                             model, levels=(-1, 0))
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
    arrays = [np.array(e) for e in episodes]
    want = np.vstack([model.transform(arrays, levels=[-1, 0]),
                      model.predict(arrays)[None]]).astype(np.int64)
    np.testing.assert_array_equal(want[2], want[0])
    np.testing.assert_array_equal(np.array(contexts).T - 1, want)
    assert (want >= 0).any() and (want == -1).any()


def test_context_layer_observations_lie_in_the_space() -> None:
    """With a context layer, ``predict`` is the layer's: the space is sized
    from its contexts, not from the top level's units, so every observation
    of a rollout is in ``observation_space``, and the values are ``predict``'s."""
    episodes = collect_observations(gym.make("context_discovery/FourRooms-v0"), 20_000, seed=0)
    model = cd.HierarchicalTransitionModel(n_clusters=(12, 4), n_restarts=1,
                                           n_contexts=6).fit(episodes)
    assert model.levels_[-1].n_units < model.n_contexts_ == 6
    env = ContextObservation(gym.make("context_discovery/FourRooms-v0", max_episode_steps=500),
                             model, levels=(-1, 0))
    assert env.observation_space["context"].nvec.tolist() == [5, 13, 7]
    rng = np.random.default_rng(0)
    obs, info = env.reset(seed=1)
    contexts, seen = [], [int(obs["observation"])]
    for _ in range(3000):
        assert env.observation_space.contains(obs), obs
        contexts.append(int(obs["context"][-1]))
        obs, _, terminated, truncated, info = env.step(
            int(rng.choice(np.flatnonzero(info["action_mask"]))))
        if terminated or truncated:
            break
        seen.append(int(obs["observation"]))
    # the layer's labels go beyond the top level's units (the case that broke)
    assert max(contexts) > model.levels_[-1].n_units
    np.testing.assert_array_equal(np.array(contexts) - 1, model.predict(np.array(seen)))
