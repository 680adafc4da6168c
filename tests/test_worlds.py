"""The worlds (layouts, contexts, observation codes) and the bad input every
simulator must reject with a ValueError or TypeError naming the problem."""

import numpy as np
import pytest
import reference

import context_discovery as cd
from context_discovery.worlds import FourRooms, GridWorld, RoomsWorld, parse_shape

SIMULATORS = pytest.mark.parametrize(
    "simulate", [cd.simulate, reference.simulate], ids=["rust", "reference"]
)


# ------------------------------------------------------------------ four rooms


def test_fourrooms_layout():
    world = FourRooms()
    assert world.shape == (13, 13)
    assert world.n_free == 104
    assert len(world.free_cells) == 104
    for r, c in FourRooms.HALLWAYS:
        assert not world.layout[r, c]
        assert world.contexts[r, c] == -1
    free = ~world.layout
    rooms = world.contexts[free]
    assert sorted(set(rooms.tolist())) == [-1, 0, 1, 2, 3]
    assert [(rooms == k).sum() for k in range(4)] == [25, 30, 25, 20]
    assert np.all(world.contexts[world.layout] == -1)
    # Room numbering: top-left, top-right, bottom-left, bottom-right.
    assert [world.contexts[r, c] for r, c in [(1, 1), (1, 11), (11, 1), (11, 11)]] == [0, 1, 2, 3]


def test_layout_is_read_only():
    world = FourRooms()
    with pytest.raises(ValueError):
        world.layout[1, 1] = True


# Hand-checked codes: bit 3*(dr+1)+(dc+1) set where (r+dr, c+dc) is occupied.
FOURROOMS_CODES = {
    (1, 1): 1 + 2 + 4 + 8 + 64,  # NW, N, NE, W, SW
    (2, 2): 0,  # open floor
    (3, 6): 2 + 128,  # the top hallway: walls north and south
    (6, 2): 8 + 32,  # the left hallway: walls west and east
    (5, 5): 4 + 32 + 64 + 128 + 256,  # NE (4,6), E (5,6), SW (6,4), S (6,5), SE (6,6)
    (6, 7): 1 + 8 + 64 + 128 + 256,  # NW (5,6), W (6,6), SW, S, SE (row 7, columns 6-8)
    (11, 11): 4 + 32 + 64 + 128 + 256,  # NE, E, SW, S, SE
}


@SIMULATORS
@pytest.mark.parametrize("cell", sorted(FOURROOMS_CODES))
def test_fourrooms_neighborhood_codes(simulate, cell):
    traj = simulate(FourRooms(), 1, start=cell)
    assert traj.observations.tolist() == [FOURROOMS_CODES[cell]]
    assert tuple(traj.positions[0]) == cell


def test_reference_neighborhood_code_function():
    occupied = FourRooms().layout.tolist()
    for (r, c), code in FOURROOMS_CODES.items():
        assert reference.neighborhood_code(occupied, r, c) == code
    # Outside the map counts as occupied.
    assert reference.neighborhood_code([[False]], 0, 0) == 511 - 16


@SIMULATORS
@pytest.mark.parametrize(
    ("cell", "rank"), [((1, 1), 0), ((1, 7), 5), ((3, 6), 25), ((11, 11), 103)]
)
def test_fourrooms_position_ids(simulate, cell, rank):
    traj = simulate(FourRooms(), 1, start=cell, observation="position")
    assert traj.observations.tolist() == [rank]


@SIMULATORS
def test_walk_moves_to_free_neighbours(simulate):
    world = FourRooms()
    traj = simulate(world, 5_000, seed=3)
    steps = np.abs(np.diff(traj.positions.astype(int), axis=0)).sum(axis=1)
    assert np.all(steps == 1)
    assert not world.layout[traj.positions[:, 0], traj.positions[:, 1]].any()
    np.testing.assert_array_equal(
        traj.context, world.contexts[traj.positions[:, 0], traj.positions[:, 1]]
    )
    assert np.all(traj.room_ids == 0)
    assert traj.observations.dtype == np.uint16 and traj.positions.dtype == np.int16
    assert traj.context.dtype == np.int8 and traj.room_ids.dtype == np.int32
    assert traj.positions.shape == (5_000, 2)


# ------------------------------------------------------------------ rooms world


@SIMULATORS
def test_rooms_world_corridor_codes(simulate):
    world = RoomsWorld()
    # Corridor entry (50, 25): only north (the door) and south are free.
    traj = simulate(world, 1)
    assert tuple(traj.positions[0]) == world.default_start == (50, 25)
    assert traj.observations.tolist() == [511 - 2 - 16 - 128]  # bit 4 is the robot's cell
    assert traj.context.tolist() == [-1] and traj.room_ids.tolist() == [0]
    # The dead end (52, 25): only north is free.
    assert simulate(world, 1, start=(52, 25)).observations.tolist() == [511 - 2 - 16]
    # Position ids are cell indices r * W + c.
    assert simulate(world, 1, observation="position").observations.tolist() == [50 * 50 + 25]


def test_rooms_world_geometry():
    world = RoomsWorld()
    assert world.shape == (54, 50)
    assert world.door == (49, 25)
    base = world.base_layout()
    assert not base[49, 25] and not base[50:53, 25].any() and base[53, 25]
    assert base[50:].sum() == 4 * 50 - 3
    assert world.room_types == ("y", "s")


@SIMULATORS
def test_rooms_world_room_changes_on_leaving(simulate):
    world = RoomsWorld(size=14, n_objects=3)
    traj = simulate(world, 20_000, seed=8)
    door, entry = world.door, world.default_start
    pos = [tuple(p) for p in traj.positions.tolist()]
    changes = np.flatnonzero(np.diff(traj.room_ids))
    assert len(changes) >= 3
    for t in changes:  # a new room exactly when stepping from the door into the corridor
        assert pos[t] == door and pos[t + 1] == entry
        assert traj.room_ids[t + 1] == traj.room_ids[t] + 1
    leaving = [t for t in range(len(pos) - 1) if pos[t] == door and pos[t + 1] == entry]
    np.testing.assert_array_equal(leaving, changes)
    inside = (traj.positions[:, 0] >= 1) & (traj.positions[:, 0] <= world.size - 2)
    assert np.all(traj.context[inside] >= 0) and np.all(traj.context[~inside] == -1)


def test_generated_room_objects():
    world = RoomsWorld()
    for seed in range(5):
        room = reference.generate_room(world, seed % 2, seed)
        objects = room & ~world.base_layout()
        rows, cols = np.nonzero(objects)
        assert rows.min() >= 2 and rows.max() <= world.size - 3
        assert cols.min() >= 2 and cols.max() <= world.size - 3
        from scipy import ndimage

        # 20 objects that do not touch, even diagonally: 20 8-connected components.
        _, n = ndimage.label(objects, structure=np.ones((3, 3)))
        assert n == 20


def test_sample_room_names_its_room_type():
    room = RoomsWorld().sample_room("s", seed=1)
    assert room.context_names == ("y", "s")
    assert room.name == "s-room"


def test_sample_room_is_a_closed_gridworld():
    world = RoomsWorld()
    room = world.sample_room("s", seed=3)
    assert isinstance(room, GridWorld)
    assert room.shape == (50, 50)
    assert room.layout[world.door]
    assert set(np.unique(room.contexts[~room.layout])) == {1}


# ------------------------------------------------------------------ bad maps


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("#####\n#.?.#\n#####", "unknown character"),
        ("#####\n#..#\n#####", "equal length"),
        ("###\n###\n###", "no free cell"),
        ("#####\n#...#\n#....\n#####", "walls all around"),
        ("#.###\n#...#\n#####", "walls all around"),
        ("", "empty"),
    ],
)
def test_bad_maps(text, match):
    with pytest.raises(ValueError, match=match):
        GridWorld.from_ascii(text)


def test_gridworld_copies_the_callers_layout():
    layout = np.ones((5, 5), dtype=bool)
    layout[1:4, 1:4] = False
    world = GridWorld(layout)
    assert layout.flags.writeable  # the caller's array is not frozen
    layout[2, 2] = True
    assert not world.layout[2, 2]  # and the world does not change with it
    assert not world.layout.flags.writeable


def test_bad_layout_arrays():
    with pytest.raises(TypeError, match="bool"):
        GridWorld(np.ones((3, 3), dtype=int))
    with pytest.raises(ValueError, match="2-D"):
        GridWorld(np.ones(9, dtype=bool))
    with pytest.raises(ValueError, match="shape"):
        GridWorld(FourRooms().layout, contexts=np.zeros((3, 3), dtype=int))


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (dict(size=6), ValueError, "size"),
        (dict(size=50.0), TypeError, "size"),
        (dict(n_objects=-1), ValueError, "n_objects"),
        (dict(n_objects=1.5), TypeError, "n_objects"),
        (dict(corridor_length=0), ValueError, "corridor_length"),
        (dict(max_attempts=0), ValueError, "max_attempts"),
        (dict(object_sets=["#"]), TypeError, "mapping"),
        (dict(object_sets={}), ValueError, "room types"),
        (dict(object_sets={"a": []}), ValueError, "no object shape"),
        (dict(object_sets={"a": ["..\n.."]}), ValueError, "no occupied"),
        (dict(object_sets={"a": ["#\n#\n#\n#"]}, size=7), ValueError, "does not fit"),
        (dict(object_sets={"a": ["#?"]}), ValueError, "unknown character"),
    ],
)
def test_bad_rooms_world_params(kwargs, error, match):
    with pytest.raises(error, match=match):
        RoomsWorld(**kwargs)


def test_parse_shape():
    assert parse_shape("#.#\n.#.").tolist() == [[True, False, True], [False, True, False]]


# ------------------------------------------------------------------ bad simulate arguments


@SIMULATORS
@pytest.mark.parametrize(
    ("world", "start", "match"),
    [
        (FourRooms(), (0, 0), "start.*not a free cell"),
        (FourRooms(), (6, 1), "start.*not a free cell"),
        (FourRooms(), (13, 3), "start.*outside"),
        (FourRooms(), (-1, 3), "start.*outside"),
        (FourRooms(), (3, 100), "start.*outside"),
        (RoomsWorld(), (0, 0), "start.*not a free cell"),
        (RoomsWorld(), (49, 24), "start.*not a free cell"),  # beside the door
        (RoomsWorld(), (53, 25), "start.*not a free cell"),  # the corridor's end wall
        (RoomsWorld(), (54, 25), "start.*outside"),
        (RoomsWorld(), (3, -2), "start.*outside"),
        (FourRooms(), (2**64, 1), "start.*outside"),  # beyond any native integer
        (RoomsWorld(), (1, 2**70), "start.*outside"),
    ],
)
def test_bad_start(simulate, world, start, match):
    with pytest.raises(ValueError, match=match):
        simulate(world, 10, start=start)


@SIMULATORS
def test_start_on_an_object(simulate):
    # The walk's first room: one room-type draw, then the placement draws.
    world = RoomsWorld()
    rng = reference.Xoshiro256StarStar(0)
    room_type = rng.bounded(len(world.room_types))
    walk = reference.walk
    objects = walk._place_objects(world, room_type, rng, walk._parsed_shapes(world))
    r, c = np.argwhere(np.array(objects))[0]
    with pytest.raises(ValueError, match="start.*not a free cell"):
        simulate(world, 10, seed=0, start=(int(r), int(c)))
    # Any other seed's first room is unlikely to have an object there.
    assert len(simulate(world, 10, seed=0, start=(48, 25))) == 10


@SIMULATORS
@pytest.mark.parametrize("start", [(1.0, 1), "ab", (1, 2, 3), 5])
def test_start_of_wrong_type(simulate, start):
    with pytest.raises((TypeError, ValueError), match="start"):
        simulate(FourRooms(), 10, start=start)


@SIMULATORS
@pytest.mark.parametrize(
    ("n_steps", "error"), [(0, ValueError), (-5, ValueError), (1.5, TypeError),
                           (10.0, TypeError), ("10", TypeError), (True, TypeError)]
)
def test_bad_n_steps(simulate, n_steps, error):
    with pytest.raises(error, match="n_steps"):
        simulate(FourRooms(), n_steps)


@SIMULATORS
@pytest.mark.parametrize(
    ("seed", "error"), [(-1, ValueError), (2**64, ValueError), (1.5, TypeError),
                        ("0", TypeError)]
)
def test_bad_seed(simulate, seed, error):
    with pytest.raises(error, match="seed"):
        simulate(FourRooms(), 10, seed=seed)


@SIMULATORS
def test_seed_range_ends_accepted(simulate):
    for seed in (0, 2**64 - 1, np.uint64(2**64 - 1)):
        assert len(simulate(FourRooms(), 3, seed=seed).observations) == 3


@SIMULATORS
@pytest.mark.parametrize("observation", ["pixels", "Position", ""])
def test_unknown_observation(simulate, observation):
    with pytest.raises(ValueError, match="observation"):
        simulate(FourRooms(), 10, observation=observation)


@SIMULATORS
def test_not_a_world(simulate):
    with pytest.raises(TypeError, match="world"):
        simulate("fourrooms", 10)


@SIMULATORS
def test_object_set_that_cannot_be_placed(simulate):
    # Two y objects pass the area bound but have only 2x2 corners to go in.
    world = RoomsWorld(size=8, n_objects=2)
    with pytest.raises(ValueError, match="could not place object"):
        simulate(world, 100)


def test_sample_room_that_cannot_be_placed():
    world = RoomsWorld(size=8, n_objects=2, max_attempts=100)
    with pytest.raises(ValueError, match="could not place object"):
        world.sample_room(0)
    with pytest.raises(ValueError, match="could not place object"):
        reference.generate_room(world, 0, 0)


@pytest.mark.parametrize(("room_type", "error"), [(2, ValueError), ("q", ValueError),
                                                  (-1, ValueError), (0.5, TypeError)])
def test_bad_room_type(room_type, error):
    world = RoomsWorld()
    with pytest.raises(error, match="room"):
        world.sample_room(room_type)
    with pytest.raises(error, match="room"):
        reference.generate_room(world, room_type, 0)


# ------------------------------------------------------------------ labelled ASCII maps

LABELLED_MAP = """
    #########
    #bb.#aaa#
    #bb.#aaa#
    #...A...#
    #########
"""


def test_room_letters_set_the_contexts_alphabetically():
    world = GridWorld.from_ascii(LABELLED_MAP, name="labelled")
    assert world.context_names == ("A", "a", "b")  # code-point order: capitals first
    ctx = world.contexts
    assert ctx[1, 1] == 2 and ctx[1, 5] == 1 and ctx[3, 4] == 0
    assert ctx[1, 3] == -1 and ctx[3, 1] == -1  # '.' is in no room
    assert np.all(ctx[world.layout] == -1)
    assert sorted(np.unique(ctx[~world.layout]).tolist()) == [-1, 0, 1, 2]


def test_labelled_map_round_trips_through_to_ascii():
    world = GridWorld.from_ascii(LABELLED_MAP)
    again = GridWorld.from_ascii(world.to_ascii())
    assert np.array_equal(again.layout, world.layout)
    assert np.array_equal(again.contexts, world.contexts)
    assert again.context_names == world.context_names


def test_plain_map_keeps_one_context():
    world = GridWorld.from_ascii("#####\n#...#\n#####")
    assert world.context_names == ("0",)
    assert world.contexts[1].tolist() == [-1, 0, 0, 0, -1]
    assert world.to_ascii() == "#####\n#...#\n#####"
    explicit = GridWorld.from_ascii("#####\n#...#\n#####",
                                    contexts=np.array([[0] * 5, [0, 1, 2, 2, 0], [0] * 5]))
    assert explicit.contexts[1].tolist() == [-1, 1, 2, 2, -1]
    assert explicit.context_names == ("0", "1", "2")


def test_fourrooms_names_its_rooms():
    world = FourRooms()
    assert world.context_names == ("top-left", "top-right", "bottom-left", "bottom-right")
    assert world.to_ascii().count(".") == world.n_free  # names are not letters: plain map


def test_labelled_map_walk_reports_the_rooms():
    world = GridWorld.from_ascii(LABELLED_MAP)
    traj = cd.simulate(world, 2_000, seed=3)
    expected = world.contexts[traj.positions[:, 0], traj.positions[:, 1]]
    assert np.array_equal(traj.context, expected)
    assert set(np.unique(traj.context).tolist()) == {-1, 0, 1, 2}


def test_blank_lines_around_a_map_and_indentation_are_ignored():
    world = GridWorld.from_ascii("\n\n   #####\n   #...#  \n   #####\n\n")
    assert world.shape == (3, 5)


def test_map_errors_count_lines_from_one():
    text = "\n#####\n#...#\n#.?.#\n#####\n"
    with pytest.raises(cd.errors.WorldError,
                       match=r"^map: line 4 has unknown character '\?' at cell "
                             r"\(row 2, column 2\)"):
        GridWorld.from_ascii(text)


def test_shapes_accept_slash_as_row_separator():
    assert np.array_equal(parse_shape("#.#/.#./.#."), parse_shape("#.#\n.#.\n.#."))
    slash = RoomsWorld(object_sets={"y": ["#.#/.#./.#."], "s": [".##/##."]})
    newline = RoomsWorld()
    assert np.array_equal(slash.furnished_layout(0, 5), newline.furnished_layout(0, 5))
    assert np.array_equal(slash.furnished_layout(1, 5), newline.furnished_layout(1, 5))


# ------------------------------------------------------------------ round trips and starts


def test_reprs_round_trip():
    assert repr(eval(repr(FourRooms()))) == "FourRooms()"
    world = RoomsWorld(object_sets={"a": ["#"], "b": ["##"]}, n_objects=3, size=12,
                       corridor_length=2, max_attempts=77)
    again = eval(repr(world), {"RoomsWorld": RoomsWorld})
    assert repr(again) == repr(world)
    assert again.max_attempts == 77


@SIMULATORS
def test_start_may_be_a_numpy_array(simulate):
    a = simulate(FourRooms(), 50, seed=1, start=np.array([1, 1]))
    b = simulate(FourRooms(), 50, seed=1, start=(1, 1))
    assert np.array_equal(a.positions, b.positions)


def test_room_area_bound_accepts_the_tightest_fit():
    # 12 one-cell objects grow to 48 of the 49 cells: allowed by the bound
    # (whether they can then be placed is the walk's to find out).
    world = RoomsWorld(object_sets={"dot": ["#"]}, size=10, n_objects=12)
    assert world.n_objects == 12
    # The paper's rooms pass it with room to spare.
    assert RoomsWorld(size=20, n_objects=20).size == 20


def test_simulate_many_equals_simulate_per_seed():
    world = cd.RoomsWorld(size=16, n_objects=4)
    walks = cd.simulate_many(world, 30_000, seeds=[3, 4, 5], n_threads=2)
    for seed, walk in zip([3, 4, 5], walks, strict=True):
        alone = cd.simulate(world, 30_000, seed=seed)
        assert walk.seed == seed
        for name in ("observations", "positions", "context", "room_ids"):
            np.testing.assert_array_equal(getattr(walk, name), getattr(alone, name))
    # the walks are episodes for fit
    model = cd.HierarchicalTransitionModel(n_clusters=(8, 2), n_restarts=1)
    model.fit([w.observations for w in walks])
    assert model.n_levels_ == 2


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"seeds": []}, ValueError, "at least one walk"),
    ({"seeds": [1, -1]}, ValueError, r"seeds\[1\] must be an integer in \[0, "),
    ({"seeds": [1], "n_threads": 0}, ValueError, "n_threads must be a positive integer"),
    ({"seeds": [1], "n_steps": 0}, ValueError, "n_steps must be a positive integer"),
])
def test_simulate_many_bad_inputs(kwargs, error, match):
    args = {"n_steps": 10, **kwargs}
    with pytest.raises(error, match=match):
        cd.simulate_many(cd.FourRooms(), **args)
