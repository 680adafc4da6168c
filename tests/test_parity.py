"""The Rust simulator and the pure-Python reference give identical trajectories
(docs/simulation.md), for every world and observation model."""

import re

import numpy as np
import pytest
import reference
from hypothesis import given, reject, settings
from hypothesis import strategies as st

import context_discovery as cd
from context_discovery.errors import WorldError
from context_discovery.worlds import FourRooms, GridWorld, RoomsWorld

ASCII_MAP = """
##########
#....#...#
#.##.#.#.#
#.#..#.#.#
#.#.##...#
#...#..#.#
###.#.##.#
#.....#..#
##########
"""

FIELDS = ("observations", "positions", "context", "room_ids")


def assert_same(native, ref):
    for name in FIELDS:
        a, b = getattr(native, name), getattr(ref, name)
        assert a.dtype == b.dtype, name
        assert a.shape == b.shape, name
        if not np.array_equal(a, b):
            diff = np.flatnonzero((a != b).reshape(len(a), -1).any(axis=1))[0]
            pytest.fail(
                f"{name} differ first at step {diff}: native {a[diff]} reference {b[diff]} "
                f"(position native {native.positions[diff]} reference {ref.positions[diff]})"
            )
    assert native.observation == ref.observation
    assert native.seed == ref.seed


def both(world, n_steps, **kwargs):
    return cd.simulate(world, n_steps, **kwargs), reference.simulate(world, n_steps, **kwargs)


@pytest.fixture(scope="module")
def small_rooms():
    # Small rooms: the robot leaves often, so one walk sees many regenerations.
    return RoomsWorld(size=14, n_objects=3)


@pytest.mark.parametrize("observation", ["neighborhood", "position"])
@pytest.mark.parametrize("seed", [0, 7, 2**64 - 1])
def test_fourrooms(observation, seed):
    native, ref = both(FourRooms(), 20_000, seed=seed, observation=observation)
    assert_same(native, ref)
    assert set(np.unique(native.context)) == {-1, 0, 1, 2, 3}


@pytest.mark.parametrize("observation", ["neighborhood", "position"])
def test_ascii_gridworld(observation):
    world = GridWorld.from_ascii(ASCII_MAP)
    native, ref = both(world, 20_000, seed=3, observation=observation)
    assert_same(native, ref)
    assert np.all(native.context == 0)


def test_gridworld_with_contexts():
    layout = GridWorld.from_ascii(ASCII_MAP).layout
    contexts = np.where(np.arange(layout.shape[1]) < 5, 0, 1)[None, :].repeat(layout.shape[0], 0)
    world = GridWorld(layout, contexts=contexts)
    native, ref = both(world, 20_000, seed=11, observation="neighborhood")
    assert_same(native, ref)
    assert set(np.unique(native.context)) == {0, 1}


# ASCII_MAP with its regions named: rooms a, b, c and d, hallways '.'.
LABELLED_MAP = """
##########
#aaaa#bbb#
#a##a#b#b#
#a#aa#b#b#
#a#a##...#
#aaa#cc#d#
###.#c##d#
#.....#dd#
##########
"""


@pytest.mark.parametrize("observation", ["neighborhood", "position"])
def test_gridworld_with_room_letters(observation):
    world = GridWorld.from_ascii(LABELLED_MAP)
    assert np.array_equal(world.layout, GridWorld.from_ascii(ASCII_MAP).layout)
    native, ref = both(world, 20_000, seed=5, observation=observation)
    assert_same(native, ref)
    assert set(np.unique(native.context)) == {-1, 0, 1, 2, 3}


@pytest.mark.parametrize("observation", ["neighborhood", "position"])
def test_rooms_world_default(observation):
    # seed 2: 7 room regenerations and both room types within 20,000 steps
    native, ref = both(RoomsWorld(), 20_000, seed=2, observation=observation)
    assert_same(native, ref)
    assert native.room_ids.max() >= 3
    assert set(np.unique(native.context)) == {-1, 0, 1}


@pytest.mark.parametrize("observation", ["neighborhood", "position"])
def test_rooms_world_many_regenerations(small_rooms, observation):
    native, ref = both(small_rooms, 30_000, seed=1, observation=observation)
    assert_same(native, ref)
    assert native.room_ids.max() >= 3
    assert set(np.unique(native.context)) == {-1, 0, 1}
    # Each room id is one room instance: a single room type per id.
    for room in np.unique(native.room_ids):
        types = np.unique(native.context[(native.room_ids == room) & (native.context >= 0)])
        assert len(types) <= 1


def test_rooms_world_other_object_sets():
    world = RoomsWorld(
        object_sets={"a": ["#", "##"], "b": ["#\n#", "#.#\n###"], "c": [".#.\n###"]},
        n_objects=4,
        size=16,
        corridor_length=2,
    )
    native, ref = both(world, 20_000, seed=9)
    assert_same(native, ref)
    assert set(np.unique(native.context)) == {-1, 0, 1, 2}


@pytest.mark.parametrize(
    ("world", "start"),
    [
        (FourRooms(), (1, 1)),
        (FourRooms(), (10, 6)),
        (GridWorld.from_ascii(ASCII_MAP), (7, 8)),
        (RoomsWorld(), (48, 25)),  # just inside the door: objects never reach row S-2
        (RoomsWorld(), (52, 25)),  # the corridor's dead end
        (RoomsWorld(size=14, n_objects=3), (1, 1)),
    ],
)
def test_given_start(world, start):
    native, ref = both(world, 20_000, seed=2, start=start)
    assert_same(native, ref)
    assert tuple(native.positions[0]) == start


def test_isolated_start_cell_stays():
    world = GridWorld.from_ascii("#####\n#.#.#\n#####")
    native, ref = both(world, 100, seed=0, start=(1, 3))
    assert_same(native, ref)
    assert np.all(native.positions == [1, 3])


@pytest.mark.parametrize("room_type", [0, 1, "y", "s"])
@pytest.mark.parametrize("seed", [0, 1, 99, 2**64 - 1])
def test_sample_room_matches_reference(room_type, seed):
    world = RoomsWorld()
    ref = reference.generate_room(world, room_type, seed)
    assert ref.dtype == bool and ref.shape == world.shape
    expected = ref[: world.size].copy()
    expected[world.door] = True  # sample_room walls up the door
    room = world.sample_room(room_type, seed=seed)
    np.testing.assert_array_equal(room.layout, expected)
    # 20 objects of 4 cells each (both default shapes have 4 cells).
    assert int((ref & ~world.base_layout()).sum()) == 80


def test_sample_room_small_world(small_rooms):
    for seed in range(20):
        ref = reference.generate_room(small_rooms, seed % 2, seed)
        expected = ref[: small_rooms.size].copy()
        expected[small_rooms.door] = True
        np.testing.assert_array_equal(small_rooms.sample_room(seed % 2, seed=seed).layout, expected)



# ------------------------------------------------------------------ random worlds


@st.composite
def grid_worlds(draw):
    h, w = draw(st.integers(3, 9)), draw(st.integers(3, 9))
    interior = draw(st.lists(st.booleans(), min_size=(h - 2) * (w - 2),
                             max_size=(h - 2) * (w - 2)))
    layout = np.ones((h, w), dtype=bool)
    layout[1:-1, 1:-1] = np.array(interior, dtype=bool).reshape(h - 2, w - 2)
    if layout.all():
        layout[1, 1] = False
    contexts = np.array(draw(st.lists(st.integers(-1, 3), min_size=h * w, max_size=h * w)))
    return GridWorld(layout, contexts=contexts.reshape(h, w))


@settings(max_examples=60, deadline=None)
@given(grid_worlds(), st.integers(0, 2**64 - 1), st.sampled_from(["neighborhood", "position"]),
       st.integers(1, 400), st.data())
def test_random_grid_worlds(world, seed, observation, n_steps, data):
    start = None
    if data.draw(st.booleans()):
        free = [tuple(int(v) for v in cell) for cell in world.free_cells]
        start = data.draw(st.sampled_from(free))
    native, ref = both(world, n_steps, seed=seed, observation=observation, start=start)
    assert_same(native, ref)


SHAPES = st.sampled_from(["#", "##", "#\n#", "#.\n.#", ".#.\n###", "#.#\n.#.\n.#.",
                          ".##\n##.", "###\n#.#"])


@st.composite
def rooms_worlds(draw):
    n_types = draw(st.integers(1, 3))
    sets = {f"t{i}": draw(st.lists(SHAPES, min_size=1, max_size=3)) for i in range(n_types)}
    try:
        return RoomsWorld(object_sets=sets, n_objects=draw(st.integers(0, 4)),
                          size=draw(st.integers(8, 16)), corridor_length=draw(st.integers(1, 4)),
                          max_attempts=draw(st.integers(1, 50)))
    except WorldError as err:  # more objects than any room could hold: refused when built
        assert "cannot fit in a room" in str(err)
        reject()


def _failure(call):
    """The object and room type named by a placement failure, or the trajectory."""
    try:
        return call()
    except ValueError as err:
        match = re.search(r"could not place object (\d+) of \d+ in a room of type (\d+)",
                          str(err))
        assert match, str(err)
        return match.groups()


@settings(max_examples=40, deadline=None)
@given(rooms_worlds(), st.integers(0, 2**64 - 1),
       st.sampled_from(["neighborhood", "position"]))
def test_random_rooms_worlds(world, seed, observation):
    native = _failure(lambda: cd.simulate(world, 2_000, seed=seed, observation=observation))
    ref = _failure(lambda: reference.simulate(world, 2_000, seed=seed, observation=observation))
    if isinstance(native, tuple) or isinstance(ref, tuple):
        assert native == ref  # both fail, at the same object of the same room type
    else:
        assert_same(native, ref)
