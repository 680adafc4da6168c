"""Every bad input of the worlds a user could give, with the class it raises
(from context_discovery.errors) and the words its message must have."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
import reference

import context_discovery as cd
from context_discovery.errors import (
    CapacityError,
    InvalidParameterError,
    InvalidTypeError,
    SequenceError,
    WorldError,
)
from context_discovery.worlds import FourRooms, GridWorld, RoomsWorld, parse_shape
from context_discovery.worlds.markov import SwitchingMarkovSource
from context_discovery.worlds.suite import SUITE, GridSource, flip_bits, suite_worlds

BOX = "#####\n#...#\n#####"
LABELLED = "#######\n#aa.bb#\n#######"
FREE_5X5 = np.pad(np.zeros((3, 3), dtype=bool), 1, constant_values=True)


def envs() -> ModuleType:
    """The Gymnasium module, imported only by the rows that need it."""
    return importlib.import_module("context_discovery.worlds.envs")


def box_env() -> object:
    return envs().GridWorldEnv(GridWorld.from_ascii(BOX))


BAD_INPUTS: list[tuple[str, Callable[[], object], type[BaseException], str]] = [
    # ---------------------------------------------------------------- ASCII maps
    ("map-not-str", lambda: GridWorld.from_ascii(b"###"), InvalidTypeError, "map must be a str"),
    ("map-path", lambda: GridWorld.from_ascii(Path("map.txt")), InvalidTypeError,
     r"got the path 'map.txt'; read it first"),
    ("map-file-name", lambda: GridWorld.from_ascii("map.txt"), WorldError,
     r"map has a single line, 'map.txt'.*to read a file"),
    ("map-empty", lambda: GridWorld.from_ascii(""), WorldError, "map is empty"),
    ("map-only-blank", lambda: GridWorld.from_ascii("\n  \n"), WorldError, "map is empty"),
    ("map-unknown-char", lambda: GridWorld.from_ascii("#####\n#.?.#\n#####"), WorldError,
     r"line 2 has unknown character '\?' at cell \(row 1, column 2\)"),
    ("map-digit", lambda: GridWorld.from_ascii("#####\n#.1.#\n#####"), WorldError,
     "unknown character '1'"),
    ("map-unknown-char-after-leading-blank-lines",
     lambda: GridWorld.from_ascii("\n\n#####\n#..!#\n#####"), WorldError,
     r"line 4 has unknown character '!' at cell \(row 1, column 3\)"),
    ("map-ragged-row", lambda: GridWorld.from_ascii("#####\n#..#\n#####"), WorldError,
     "line 2 has 4 characters, line 1 has 5"),
    ("map-blank-line-inside", lambda: GridWorld.from_ascii("#####\n#...#\n\n#####"), WorldError,
     "line 3 is blank"),
    ("map-whitespace-line-inside", lambda: GridWorld.from_ascii("#####\n#...#\n   \n#####"),
     WorldError, "line 3 is blank"),
    ("map-open-border", lambda: GridWorld.from_ascii("#####\n#....\n#####"), WorldError,
     "walls all around"),
    ("map-no-free-cell", lambda: GridWorld.from_ascii("###\n###\n###"), WorldError,
     "no free cell"),
    ("map-letters-and-contexts",
     lambda: GridWorld.from_ascii(LABELLED, contexts=np.zeros((3, 7), dtype=int)),
     InvalidParameterError, "room letters or a contexts array, not both"),
    ("map-name-not-str", lambda: GridWorld.from_ascii(BOX, name=3), InvalidTypeError,
     "name must be a str"),
    # ---------------------------------------------------------------- layout arrays
    ("layout-int", lambda: GridWorld(np.ones((3, 3), dtype=int)), InvalidTypeError,
     "layout must be a bool array"),
    ("layout-1d", lambda: GridWorld(np.ones(9, dtype=bool)), InvalidParameterError,
     "layout must be 2-D"),
    ("layout-ragged", lambda: GridWorld([[True, True], [True]]), InvalidParameterError,
     "layout must be a 2-D bool array"),
    ("layout-too-small", lambda: GridWorld(np.ones((2, 5), dtype=bool)), WorldError,
     "at least 3x3"),
    ("contexts-shape", lambda: GridWorld(FREE_5X5, contexts=np.zeros((3, 3), dtype=int)),
     InvalidParameterError, r"contexts must have the layout's shape \(5, 5\)"),
    ("contexts-float", lambda: GridWorld(FREE_5X5, contexts=np.zeros((5, 5))),
     InvalidTypeError, "contexts must hold integers"),
    ("contexts-too-large", lambda: GridWorld(FREE_5X5, contexts=np.full((5, 5), 128)),
     InvalidParameterError, r"contexts must hold integers in \[-1, 127\], got 128 at index "
     r"\(0, 0\)"),
    ("contexts-below-minus-one",
     lambda: GridWorld(FREE_5X5, contexts=np.where(FREE_5X5, 0, -2)),
     InvalidParameterError, r"got -2 at index \(1, 1\)"),
    ("context-names-str", lambda: GridWorld(FREE_5X5, context_names="room"), InvalidTypeError,
     "context_names must be a sequence of str"),
    ("context-names-not-str", lambda: GridWorld(FREE_5X5, context_names=[0]), InvalidTypeError,
     "context_names must be a sequence of str"),
    ("context-names-too-few",
     lambda: GridWorld(FREE_5X5, contexts=np.ones((5, 5), dtype=int), context_names=["a"]),
     InvalidParameterError, "context_names has 1 names, the contexts go up to 1"),
    # ---------------------------------------------------------------- object shapes
    ("shape-not-str", lambda: parse_shape(5), InvalidTypeError, "object shape 5 must be a str"),
    ("shape-no-occupied", lambda: parse_shape("../.."), WorldError, "no occupied"),
    ("shape-letter", lambda: parse_shape("#a"), WorldError,
     r"line 1 has unknown character 'a' at cell \(row 0, column 1\)"),
    ("shape-ragged-slash", lambda: parse_shape("##/#"), WorldError,
     "line 2 has 1 characters, line 1 has 2"),
    ("shape-empty-part", lambda: parse_shape("##//##"), WorldError, "line 2 is blank"),
    # ---------------------------------------------------------------- rooms world
    ("rooms-size-small", lambda: RoomsWorld(size=6), InvalidParameterError, "size"),
    ("rooms-size-float", lambda: RoomsWorld(size=50.0), InvalidTypeError, "size"),
    ("rooms-size-bool", lambda: RoomsWorld(size=True), InvalidTypeError, "size"),
    ("rooms-n-objects-negative", lambda: RoomsWorld(n_objects=-1), InvalidParameterError,
     "n_objects"),
    ("rooms-n-objects-float", lambda: RoomsWorld(n_objects=1.5), InvalidTypeError, "n_objects"),
    ("rooms-corridor-zero", lambda: RoomsWorld(corridor_length=0), InvalidParameterError,
     "corridor_length"),
    ("rooms-attempts-zero", lambda: RoomsWorld(max_attempts=0), InvalidParameterError,
     "max_attempts"),
    ("rooms-sets-list", lambda: RoomsWorld(object_sets=["#"]), InvalidTypeError, "mapping"),
    ("rooms-sets-empty", lambda: RoomsWorld(object_sets={}), InvalidParameterError,
     "1 to 127 room types"),
    ("rooms-type-name-int", lambda: RoomsWorld(object_sets={1: ["#"]}), InvalidTypeError,
     "room type names must be str, got int 1"),
    ("rooms-shapes-int", lambda: RoomsWorld(object_sets={"a": 5}), InvalidTypeError,
     r"object_sets\['a'\] must be a list of ASCII shapes"),
    ("rooms-shape-not-str", lambda: RoomsWorld(object_sets={"a": ["#", 5]}), InvalidTypeError,
     r"object_sets\['a'\] must be a list of ASCII shapes"),
    ("rooms-no-shape", lambda: RoomsWorld(object_sets={"a": []}), WorldError,
     "no object shape"),
    ("rooms-shape-empty-cells", lambda: RoomsWorld(object_sets={"a": ["..\n.."]}), WorldError,
     "no occupied"),
    ("rooms-shape-too-tall", lambda: RoomsWorld(object_sets={"a": ["#/#/#/#"]}, size=7),
     WorldError, "does not fit"),
    ("rooms-shape-bad-char", lambda: RoomsWorld(object_sets={"a": ["#?"]}), WorldError,
     "unknown character"),
    ("rooms-too-many-objects", lambda: RoomsWorld(size=8, n_objects=50), WorldError,
     r"n_objects=50 objects of room type 'y' cannot fit in a room of size 8"),
    ("rooms-too-many-small-objects",
     lambda: RoomsWorld(object_sets={"dot": ["#"]}, size=10, n_objects=13), WorldError,
     "cannot fit"),
    ("sample-room-unknown-name", lambda: RoomsWorld().sample_room("q"), InvalidParameterError,
     "unknown room type 'q'"),
    ("sample-room-index", lambda: RoomsWorld().sample_room(2), InvalidParameterError,
     "room_type"),
    ("sample-room-negative", lambda: RoomsWorld().sample_room(-1), InvalidParameterError,
     "room_type"),
    ("sample-room-float", lambda: RoomsWorld().sample_room(0.5), InvalidTypeError, "room_type"),
    ("sample-room-none", lambda: RoomsWorld().sample_room(None), InvalidTypeError, "room_type"),
    ("sample-room-seed-str", lambda: RoomsWorld().sample_room(0, seed="1"), InvalidTypeError,
     "seed"),
    ("sample-room-seed-negative", lambda: RoomsWorld().sample_room(0, seed=-1),
     InvalidParameterError, "seed"),
    ("type-specific-n-rooms", lambda: RoomsWorld().type_specific_observations(n_rooms=0),
     InvalidParameterError, "n_rooms"),
    ("type-specific-seed-str", lambda: RoomsWorld().type_specific_observations(seed="0"),
     InvalidTypeError, "seed"),
    ("type-specific-seed-overflow",
     lambda: RoomsWorld().type_specific_observations(n_rooms=2, seed=2**64 - 1),
     InvalidParameterError, r"seed \+ n_rooms - 1 \(the last room's seed\)"),
    ("neighborhood-codes-int-layout", lambda: cd.worlds.neighborhood_codes(np.ones((3, 3))),
     InvalidTypeError, "layout must be a bool array"),
    ("neighborhood-codes-1d", lambda: cd.worlds.neighborhood_codes(np.ones(3, dtype=bool)),
     InvalidParameterError, "layout must be 2-D"),
    ("reference-room-not-rooms-world", lambda: reference.generate_room(FourRooms(), 0, 0),
     InvalidTypeError, "world must be a RoomsWorld"),
    # ---------------------------------------------------------------- simulate
    ("simulate-not-a-world", lambda: cd.simulate("fourrooms", 10), InvalidTypeError,
     "world must be a GridWorld, FourRooms or RoomsWorld, got str"),
    ("simulate-not-a-world-before-n-steps", lambda: cd.simulate(None, 2**63),
     InvalidTypeError, "world must be"),
    ("reference-not-a-world", lambda: reference.simulate(None, 10), InvalidTypeError,
     "world must be"),
    ("simulate-n-steps-zero", lambda: cd.simulate(FourRooms(), 0), InvalidParameterError,
     "n_steps must be a positive integer, got 0"),
    ("simulate-n-steps-float", lambda: cd.simulate(FourRooms(), 1e3), InvalidTypeError,
     "n_steps"),
    ("simulate-n-steps-str", lambda: cd.simulate(FourRooms(), "10"), InvalidTypeError,
     "n_steps"),
    ("simulate-5e12-steps", lambda: cd.simulate(FourRooms(), 5 * 10**12), CapacityError,
     r"n_steps=5000000000000 needs 55\.0 TB \(11 bytes per step\)"),
    ("simulate-2-63-steps", lambda: cd.simulate(FourRooms(), 2**63), CapacityError,
     "n_steps=9223372036854775808 needs"),
    ("reference-2-63-steps", lambda: reference.simulate(FourRooms(), 2**63), CapacityError,
     "n_steps=9223372036854775808 needs"),
    ("simulate-progress-str", lambda: cd.simulate(FourRooms(), 10, progress="no"),
     InvalidTypeError, "progress must be True or False"),
    ("simulate-seed-negative", lambda: cd.simulate(FourRooms(), 10, seed=-1),
     InvalidParameterError, "seed"),
    ("simulate-seed-too-large", lambda: cd.simulate(FourRooms(), 10, seed=2**64),
     InvalidParameterError, "seed"),
    ("simulate-seed-float", lambda: cd.simulate(FourRooms(), 10, seed=1.0), InvalidTypeError,
     "seed"),
    ("simulate-observation-capitalised",
     lambda: cd.simulate(FourRooms(), 10, observation="Position"), InvalidParameterError,
     "observation must be one of 'neighborhood', 'position', got 'Position'"),
    ("simulate-observation-none", lambda: cd.simulate(FourRooms(), 10, observation=None),
     InvalidParameterError, "observation"),
    ("simulate-start-str", lambda: cd.simulate(FourRooms(), 10, start="ab"), InvalidTypeError,
     "start must be a"),
    ("simulate-start-triple", lambda: cd.simulate(FourRooms(), 10, start=(1, 2, 3)),
     InvalidTypeError, "start must be a"),
    ("simulate-start-float", lambda: cd.simulate(FourRooms(), 10, start=(1.0, 1)),
     InvalidTypeError, "start must be a"),
    ("simulate-start-0d-array", lambda: cd.simulate(FourRooms(), 10, start=np.array(5)),
     InvalidTypeError, "start must be a"),
    ("simulate-start-float-array",
     lambda: cd.simulate(FourRooms(), 10, start=np.array([1.0, 1.0])), InvalidTypeError,
     "start must be a"),
    ("simulate-start-2d-array",
     lambda: cd.simulate(FourRooms(), 10, start=np.array([[1], [1]])), InvalidTypeError,
     "start must be a"),
    ("simulate-start-negative", lambda: cd.simulate(FourRooms(), 10, start=(-1, 3)),
     InvalidParameterError, r"start \(row -1, column 3\) is outside"),
    ("simulate-start-huge", lambda: cd.simulate(FourRooms(), 10, start=(2**64, 1)),
     InvalidParameterError, "outside"),
    ("simulate-start-on-wall", lambda: cd.simulate(FourRooms(), 10, start=(0, 0)), ValueError,
     "not a free cell"),
    ("simulate-start-array-on-wall",
     lambda: cd.simulate(FourRooms(), 10, start=np.array([0, 0])), ValueError,
     "not a free cell"),
    ("simulate-start-below-map", lambda: cd.simulate(FourRooms(), 10, start=(13, 3)),
     ValueError, "outside"),
    ("reference-start-on-wall", lambda: reference.simulate(FourRooms(), 10, start=(0, 0)),
     WorldError, "not a free cell"),
    ("simulate-objects-never-placed", lambda: cd.simulate(RoomsWorld(size=8, n_objects=2), 10),
     ValueError, "could not place object"),
    ("reference-objects-never-placed",
     lambda: reference.simulate(RoomsWorld(size=8, n_objects=2), 10), WorldError,
     r"could not place object 2 of 2 in a room of type \d \('[ys]'\)"),
    ("simulate-position-ids-overflow",
     lambda: cd.simulate(GridWorld(np.pad(np.zeros((300, 300), bool), 1,
                                          constant_values=True)), 10, observation="position"),
     ValueError, "position"),
    ("reference-bounded-zero", lambda: reference.Xoshiro256StarStar(0).bounded(0),
     InvalidParameterError, r"bounded\(n\) needs 1 <= n <= 2\*\*32, got 0"),
    ("reference-seed-float", lambda: reference.SplitMix64(0.5), InvalidTypeError, "seed"),
    ("reference-counting-negative", lambda: reference.transitions(np.array([1, -2])),
     SequenceError, r"\[0, 2\*\*32 - 1\]; element 1 is -2"),
    ("reference-counting-float", lambda: reference.run_length(np.array([1.0])),
     InvalidTypeError, "seq must hold integers"),
    ("reference-counting-2d", lambda: reference.run_length(np.zeros((2, 2), dtype=int)),
     InvalidParameterError, "seq must be 1-D"),
    ("reference-node-out-of-range", lambda: reference.transition_counts(np.array([0, 5]), 3),
     SequenceError, r"node ids must be in \[-1, 2\]"),
    ("reference-n-nodes-negative", lambda: reference.transition_counts(np.array([0]), -1),
     InvalidParameterError, "n_nodes"),
    # ---------------------------------------------------------------- Gymnasium envs
    ("env-world-not-grid", lambda: envs().GridWorldEnv("fourrooms"), InvalidTypeError,
     "world must be a GridWorld, got str"),
    ("env-rooms-world-not-rooms", lambda: envs().RoomsEnv(FourRooms()), InvalidTypeError,
     "world must be a RoomsWorld, got FourRooms"),
    ("env-observation", lambda: envs().FourRoomsEnv(observation="pixels"),
     InvalidParameterError, "observation must be one of"),
    ("env-render-mode", lambda: envs().FourRoomsEnv(render_mode="human"),
     InvalidParameterError, "render_mode must be one of 'ansi', 'rgb_array', got 'human'"),
    ("env-start-on-wall", lambda: envs().FourRoomsEnv(start=(0, 0)), WorldError,
     r"start \(row 0, column 0\) is not a free cell"),
    ("env-start-outside", lambda: envs().FourRoomsEnv(start=(20, 20)), WorldError,
     "not a free cell"),
    ("env-start-str", lambda: envs().FourRoomsEnv(start="ab"), InvalidTypeError,
     "start must be a"),
    ("env-start-float", lambda: envs().FourRoomsEnv(start=(1.5, 1)), InvalidTypeError,
     "start must be a"),
    ("env-reset-start", lambda: envs().FourRoomsEnv().reset(options={"start": (0, 0)}),
     WorldError, "not a free cell"),
    ("env-action", lambda: box_env().step(4), InvalidParameterError,
     r"action must be 0 \(up\), 1 \(down\), 2 \(left\) or 3 \(right\), got 4"),
    ("env-action-str", lambda: box_env().step("up"), InvalidParameterError, "action"),
    ("collect-n-steps-zero", lambda: envs().collect_observations(box_env(), 0),
     InvalidParameterError, "n_steps"),
    ("collect-n-steps-float", lambda: envs().collect_observations(box_env(), 10.0),
     InvalidTypeError, "n_steps"),
    ("collect-seed", lambda: envs().collect_observations(box_env(), 10, seed=-1),
     InvalidParameterError, "seed"),
    ("collect-policy", lambda: envs().collect_observations(box_env(), 10, policy=3),
     InvalidTypeError, "policy must be a callable"),
    ("collect-return-infos", lambda: envs().collect_observations(box_env(), 10,
                                                                  return_infos="yes"),
     InvalidTypeError, "return_infos must be True or False"),
    ("suite unknown split", lambda: suite_worlds("test"), InvalidParameterError, r"split"),
    ("suite unknown world", lambda: suite_worlds(names=["paper", "moon"]),
     InvalidParameterError, r"unknown suite world\(s\) \['moon'\]"),
    ("suite walk of one step", lambda: SUITE["paper"].walk(1, 0), InvalidParameterError,
     r"n_steps"),
    ("chains zero contexts", lambda: SwitchingMarkovSource(n_contexts=0),
     InvalidParameterError, r"n_contexts"),
    ("chains switch rate above one", lambda: SwitchingMarkovSource(switch_rate=1.5),
     InvalidParameterError, r"switch_rate must be a finite number >= 0.0 and <= 1.0"),
    ("chains more successors than symbols", lambda: SwitchingMarkovSource(successors=99),
     InvalidParameterError, r"successors"),
    ("chains no own symbols", lambda: SwitchingMarkovSource(n_specific=0),
     InvalidParameterError, r"n_specific"),
    ("chains episodes too short", lambda: SwitchingMarkovSource().walk(10, n_episodes=10),
     InvalidParameterError, r"fewer than 2 steps per episode"),
    ("noise probability above one", lambda: flip_bits(np.zeros(3, dtype=np.uint16), 2.0, 0),
     InvalidParameterError, r"p must be"),
    ("noise a string", lambda: GridSource(FourRooms(), noise="high"), InvalidTypeError,
     r"noise must be a real number"),
]


@pytest.mark.parametrize(("case_id", "call", "error", "match"), BAD_INPUTS,
                         ids=[row[0] for row in BAD_INPUTS])
def test_bad_input(case_id: str, call: Callable[[], object], error: type[BaseException],
                   match: str) -> None:
    with pytest.raises(error, match=match):
        call()


def test_case_ids_are_unique() -> None:
    ids = [row[0] for row in BAD_INPUTS]
    assert len(ids) == len(set(ids))


def test_a_save_onto_a_directory_is_refused(tmp_path: Path) -> None:
    """``save`` of a path that names a directory (an existing one, or one
    ending with a separator, existing or not) raises InvalidParameterError
    naming the path instead of writing ``<dir>.npz`` beside it; the check
    is files.npz_target's, shared by trajectories, models and ``--out``."""
    traj = cd.simulate(FourRooms(), 500, seed=0)
    model = cd.HierarchicalTransitionModel(n_clusters=(4,), n_restarts=1,
                                           n_contexts=None).fit(traj.observations)
    (tmp_path / "existing").mkdir()
    for save in (traj.save, model.save):
        for given in (tmp_path / "existing", f"{tmp_path / 'existing'}/",
                      f"{tmp_path / 'missing'}/", str(tmp_path) + "/.."):
            with pytest.raises(InvalidParameterError, match=r"^path: .* (names|is) a directory"):
                save(given)
        with pytest.raises(InvalidParameterError, match=r"^path is empty"):
            save("")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["existing"]
    assert not list((tmp_path / "existing").iterdir())


def test_the_vectorised_map_parser_agrees_with_the_row_by_row_one() -> None:
    """Maps of '#', '.', letters and whitespace are parsed with numpy; on
    random ones (well formed or not), the cells and every message are those
    of the row-by-row parser (which handles any other character)."""
    import random

    from context_discovery.worlds import grids

    def parse(function: Callable[[str], np.ndarray], text: str) -> object:
        try:
            return function(text).tolist()
        except WorldError as err:
            return str(err)

    rng = random.Random(0)
    pieces = ["#", ".", "a", "B", " ", "\t", "\n", "\r", "\r\n", "\n\n", "  \n"]
    for _ in range(3000):
        if rng.random() < 0.5:
            text = "".join(rng.choice(pieces) for _ in range(rng.randint(0, 30)))
        else:  # a map, some rows spoilt
            width = rng.randint(1, 4)
            rows = ["".join(rng.choice("#.a") for _ in range(width))
                    + (rng.choice([" ", "#", "\n", " #"]) if rng.random() < 0.15 else "")
                    for _ in range(rng.randint(1, 4))]
            separator = rng.choice(["\n", "\r\n", "\r"])
            text = (rng.choice(["", "\n", " \n", "\t"]) + separator.join(rows)
                    + rng.choice(["", "\n", "\n\n ", " "]))
        assert parse(grids._map_chars, text) == parse(grids._map_chars_by_row, text), repr(text)


def test_a_map_is_checked_against_memory_before_it_is_parsed(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """from_ascii refuses a map larger than the memory it would take
    (CapacityError naming its length) before allocating anything: a 4000 x
    4000 map ran 6 s and a 20000 x 20000 one ended in a bare MemoryError."""
    monkeypatch.setenv("CONTEXT_DISCOVERY_MEMORY_LIMIT", str(10**6))
    wall, room = "#" * 1000 + "\n", "#" + "." * 998 + "#\n"
    big = wall + room * 998 + wall
    with pytest.raises(CapacityError, match=r"^len\(map\)=1001000 needs 16\.0 MB \(16 bytes "
                                            r"per character to parse it\)"):
        GridWorld.from_ascii(big)
    with pytest.raises(CapacityError, match=r"^len\(map\)=1001000 needs"):
        GridWorld.from_ascii(big.replace("#", "?"))
    monkeypatch.setenv("CONTEXT_DISCOVERY_MEMORY_LIMIT", str(17 * 10**6))
    assert GridWorld.from_ascii(big).shape == (1000, 1000)


def test_a_map_with_a_byte_order_mark() -> None:
    """A leading BOM is dropped (it made line 1 one character longer)."""
    assert GridWorld.from_ascii("\ufeff" + LABELLED).context_names == ("a", "b")
