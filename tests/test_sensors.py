"""The range-sensor rooms world: the range table, the episodes and their
seeded stream."""

from __future__ import annotations

import numpy as np
import pytest

import context_discovery as cd
from context_discovery.worlds.sensors import (
    RAY_DIRECTIONS,
    RangeSensorWorld,
    SensorEpisodes,
    range_table,
)

BOX = cd.GridWorld.from_ascii("#####\n#...#\n#.#.#\n#...#\n#####")


def ray_reference(layout: np.ndarray, r: int, c: int, dr: int, dc: int) -> int:
    """Free cells from (r, c) along (dr, dc) before an occupied or outside cell, by walking."""
    h, w = layout.shape
    n = 0
    while 0 <= r + (n + 1) * dr < h and 0 <= c + (n + 1) * dc < w \
            and not layout[r + (n + 1) * dr, c + (n + 1) * dc]:
        n += 1
    return n


def test_range_table_of_a_small_map() -> None:
    table = range_table(BOX.layout)
    assert table.dtype == np.float32 and table.shape == (5, 5, 8)
    # (1, 1): N 0, NE 0, E 2, SE 0 (the pillar), S 2, SW 0, W 0, NW 0
    np.testing.assert_array_equal(table[1, 1], [0, 0, 2, 0, 2, 0, 0, 0])
    np.testing.assert_array_equal(table[1, 2], [0, 0, 1, 1, 0, 1, 1, 0])
    assert not table[BOX.layout].any()


def test_range_table_matches_walking_each_ray_in_a_furnished_room() -> None:
    layout = cd.RoomsWorld().sample_room("y", seed=4).layout
    table = range_table(layout)
    rng = np.random.default_rng(0)
    free = np.argwhere(~layout)
    for r, c in free[rng.choice(len(free), 200, replace=False)]:
        expected = [ray_reference(layout, r, c, dr, dc) for dr, dc in RAY_DIRECTIONS]
        np.testing.assert_array_equal(table[r, c], expected)


@pytest.mark.parametrize("max_range", [1, 2, 3, 7, 1000])
def test_a_capped_range_table_is_the_uncapped_one_capped(max_range: int) -> None:
    layout = cd.RoomsWorld().sample_room("s", seed=2).layout
    capped = range_table(layout, max_range)
    assert capped.dtype == np.float32
    np.testing.assert_array_equal(capped, np.minimum(range_table(layout), max_range))


@pytest.mark.parametrize("max_range", [0, -1, 2.5])
def test_a_range_table_needs_a_positive_integer_reach(max_range: object) -> None:
    with pytest.raises((ValueError, TypeError), match="max_range"):
        range_table(BOX.layout, max_range)  # type: ignore[arg-type]


def noise_free_readings(world: RangeSensorWorld, eps: SensorEpisodes, i: int) -> np.ndarray:
    room = world.rooms.sample_room(int(eps.contexts[i]), seed=int(eps.room_seeds[i]))
    rows, cols = eps.positions[i][:, 0], eps.positions[i][:, 1]
    assert not room.layout[rows, cols].any()
    return np.minimum(range_table(room.layout)[rows, cols], world.max_range)


def test_episodes_shapes_and_the_room_seeds_give_back_the_rooms() -> None:
    world = RangeSensorWorld(noise_std=0.0, mean_visit=500)
    eps = world.episodes(5000, seed=3)
    assert int(eps.lengths.sum()) == 5000 and len(eps.observations) == len(eps.contexts)
    assert eps.contexts.dtype == np.int8 and eps.room_seeds.dtype == np.uint64
    assert set(eps.contexts.tolist()) <= {0, 1}
    for i, obs in enumerate(eps.observations):
        assert obs.dtype == np.float32 and obs.shape == (eps.lengths[i], 8)
        np.testing.assert_array_equal(obs, noise_free_readings(world, eps, i))
    assert eps.step_contexts().shape == (5000,)
    starts = eps.first_steps()
    assert starts.sum() == len(eps.observations) and starts[0]


def test_noise_has_the_documented_standard_deviation() -> None:
    world = RangeSensorWorld(noise_std=0.3, mean_visit=2000)
    eps = world.episodes(20_000, seed=1)
    residual = np.concatenate([eps.observations[i] - noise_free_readings(world, eps, i)
                               for i in range(len(eps.observations))])
    assert abs(residual.std() - 0.3) < 0.01 and abs(residual.mean()) < 0.01


def test_seeded_and_deterministic() -> None:
    world = RangeSensorWorld(mean_visit=300)
    a, b, c = world.episodes(3000, seed=7), world.episodes(3000, seed=7), world.episodes(3000, 8)
    for x, y in zip(a.observations, b.observations, strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a.room_seeds, b.room_seeds)
    assert not np.array_equal(a.room_seeds[:1], c.room_seeds[:1])


@pytest.mark.slow
def test_episode_lengths_are_geometric_with_the_mean_visit() -> None:
    eps = RangeSensorWorld(mean_visit=50).episodes(100_000, seed=0)
    lengths = eps.lengths[:-1]  # the last one is cut short
    assert abs(lengths.mean() - 50) < 5
    assert lengths.min() >= 1


@pytest.mark.parametrize("max_range", [1, 3])
def test_max_range_caps_the_readings(max_range: int) -> None:
    eps = RangeSensorWorld(noise_std=0.0, max_range=max_range).episodes(2000, seed=2)
    readings = np.concatenate(eps.observations)
    assert readings.max() == max_range and readings.min() == 0


def test_repr() -> None:
    assert "noise_std=0.1, max_range=2" in repr(RangeSensorWorld())
