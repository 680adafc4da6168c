"""The Gymnasium environments: API conformance, dynamics, determinism and
the collect-and-fit helper."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import context_discovery as cd  # noqa: E402
from context_discovery.worlds import envs, neighborhood_codes  # noqa: E402
from context_discovery.worlds.envs import (  # noqa: E402
    FourRoomsEnv,
    GridWorldEnv,
    RoomsEnv,
    collect_observations,
)

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
@pytest.mark.parametrize("observation", ["neighborhood", "position"])
@pytest.mark.parametrize("render_mode", [None, "ansi", "rgb_array"])
def test_check_env_registered(env_id, observation, render_mode):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, observation=observation, render_mode=render_mode)
    check_env(env.unwrapped, skip_render_check=render_mode is None)
    env.close()


def test_check_env_generic_grid():
    from gymnasium.utils.env_checker import check_env

    world = cd.GridWorld.from_ascii("#####\n#..##\n#...#\n#####")
    check_env(GridWorldEnv(world, observation="position"), skip_render_check=True)
    check_env(GridWorldEnv(world), skip_render_check=True)


def test_spaces():
    assert FourRoomsEnv().observation_space == gym.spaces.Discrete(512)
    assert FourRoomsEnv(observation="position").observation_space == gym.spaces.Discrete(104)
    h, w = cd.RoomsWorld().shape
    assert RoomsEnv(observation="position").observation_space == gym.spaces.Discrete(h * w)
    assert RoomsEnv().action_space == gym.spaces.Discrete(4)
    with pytest.raises(ValueError, match="observation"):
        FourRoomsEnv(observation="pixels")


def test_move_into_wall_stays_and_moves_are_as_documented():
    env = FourRoomsEnv(start=(1, 1))  # top-left corner of the top-left room
    obs, info = env.reset(seed=0)
    assert info["position"] == (1, 1)
    assert info["context"] == 0
    np.testing.assert_array_equal(info["action_mask"], [0, 1, 0, 1])
    for action in (UP, LEFT):
        obs2, reward, terminated, truncated, info2 = env.step(action)
        assert info2["position"] == (1, 1)
        assert obs2 == obs
        assert reward == 0.0 and not terminated and not truncated
    _, _, _, _, info = env.step(DOWN)
    assert info["position"] == (2, 1)
    _, _, _, _, info = env.step(RIGHT)
    assert info["position"] == (2, 2)
    _, _, _, _, info = env.step(UP)
    assert info["position"] == (1, 2)
    with pytest.raises(ValueError):
        env.step(4)


def test_observations_match_the_simulator_codes():
    world = cd.FourRooms()
    codes = neighborhood_codes(world.layout)
    env = FourRoomsEnv()
    penv = FourRoomsEnv(observation="position")
    obs, info = env.reset(seed=3)
    pobs, pinfo = penv.reset(seed=3)
    rank = {tuple(c): i for i, c in enumerate(world.free_cells)}
    rng = np.random.default_rng(0)
    for _ in range(300):
        r, c = info["position"]
        assert obs == codes[r, c]
        assert pinfo["position"] == (r, c) and pobs == rank[(r, c)]
        assert info["context"] == world.contexts[r, c]
        a = int(rng.integers(4))
        obs, _, _, _, info = env.step(a)
        pobs, _, _, _, pinfo = penv.step(a)


def test_determinism_with_seed():
    def run(seed: int) -> tuple[list, list]:
        env = gym.make("context_discovery/Rooms-v0")
        obs, info = env.reset(seed=seed)
        env.action_space.seed(seed)
        out, pos = [int(obs)], [info["position"]]
        for _ in range(3000):
            obs, _, _, _, info = env.step(env.action_space.sample())
            out.append(int(obs))
            pos.append(info["position"])
        return out, pos

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_rooms_env_generates_rooms_like_the_simulator():
    world = cd.RoomsWorld()
    env = RoomsEnv(world)
    _, info = env.reset(seed=1)
    assert info["position"] == world.default_start and info["context"] == -1
    assert info["room_id"] == 0
    layout = env.unwrapped._layout
    # the room is one the native generator makes: same frame, 20 non-touching objects
    assert layout.shape == world.shape
    np.testing.assert_array_equal(layout & world.base_layout(), world.base_layout())
    from scipy import ndimage

    objects = layout & ~world.base_layout()
    _, n = ndimage.label(objects, structure=np.ones((3, 3)))
    assert n == world.n_objects
    # leave through the door: a new room, the id increases
    env.step(UP)  # corridor -> door
    assert env._info()["position"] == world.door
    _, _, _, _, info = env.step(DOWN)  # door -> corridor: a new room
    assert info["room_id"] == 1
    assert info["position"] == world.default_start
    env.step(UP)
    _, _, _, _, info = env.step(UP)  # into the room
    assert info["context"] == env.room_type


def test_collect_observations_episodes_and_fit():
    env = gym.make("context_discovery/FourRooms-v0", max_episode_steps=500)
    episodes, infos = collect_observations(env, 2_400, seed=0, return_infos=True)
    assert [len(e) for e in episodes] == [501, 501, 501, 501, 396]
    assert sum(len(e) for e in episodes) == 2_400
    assert all(e.dtype == np.int64 for e in episodes)
    assert set(infos[0]) >= {"position", "context", "room_id"}
    assert infos[0]["position"].shape == (501, 2)
    # the default policy only picks valid moves: the robot moves every step
    pos = infos[0]["position"]
    assert (np.abs(np.diff(pos, axis=0)).sum(axis=1) == 1).all()
    again = collect_observations(gym.make("context_discovery/FourRooms-v0",
                                          max_episode_steps=500), 2_400, seed=0)
    assert all((a == b).all() for a, b in zip(episodes, again, strict=True))
    model = cd.HierarchicalTransitionModel(n_clusters=(6, 2), min_count=1).fit(episodes)
    units = model.transform(episodes)
    assert units.shape == (model.n_levels_, 2_400) == (2, 2_400)
    assert model.predict(episodes).shape == (2_400,)


def test_collect_observations_other_discrete_spaces():
    class Coin(gym.Env):
        observation_space = gym.spaces.MultiBinary(3)
        action_space = gym.spaces.Discrete(2)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return self.observation_space.sample(), {}

        def step(self, action):
            return np.array([action, 1, 0], dtype=np.int8), 0.0, False, False, {}

    episodes = collect_observations(Coin(), 50, seed=1)
    assert len(episodes) == 1 and episodes[0].shape == (50,)
    assert set(np.unique(episodes[0][1:]).tolist()) <= {2, 3}

    class Boxy(Coin):
        observation_space = gym.spaces.Box(0, 1, shape=(2,))

    with pytest.raises(TypeError, match="discrete"):
        collect_observations(Boxy(), 10)


def test_fit_on_env():
    env = gym.make("context_discovery/FourRooms-v0")
    from context_discovery.agents import fit_on_env

    model = fit_on_env(env, 3_000, model=cd.HierarchicalTransitionModel(n_clusters=(8, 4)))
    assert model.n_levels_ == 2
