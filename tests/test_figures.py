"""The figures: PNGs of the expected size, and the helpers that decide what a
figure shows (notes in empty panels, coordinate pairs, doors, captions)."""

import struct

import numpy as np
import pytest

import context_discovery as cd
from context_discovery.learning import counting, spectral
from context_discovery.reproduction import figures as plots
from context_discovery.reproduction.figures import heatmaps, levels


def _png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def test_rooms():
    world = cd.RoomsWorld()
    return [world.sample_room(t, seed=3) for t in range(2)]


# ------------------------------------------------------------ helpers
def test_panel_notes_says_no_event_in_the_room_where_the_unit_never_fires():
    occ = np.zeros((2, 4, 5), dtype=np.int64)
    occ[0, 1, 2] = 7  # active in room 0 only
    assert plots.panel_notes(occ, level_events=10) == [None, "no event in\nthis room"]


def test_panel_notes_no_note_when_the_unit_fires_in_every_room():
    occ = np.ones((3, 4, 5), dtype=np.int64)
    assert plots.panel_notes(occ, level_events=60) == [None, None, None]


def test_panel_notes_for_a_silent_level_and_a_silent_unit():
    occ = np.zeros((2, 4, 5), dtype=np.int64)
    assert plots.panel_notes(occ, 0) == ["no event of this\nlevel in the walks"] * 2
    assert plots.panel_notes(occ, 5) == ["unit never active\nin these walks"] * 2


@pytest.mark.parametrize(("share", "text"), [
    (0.0, "0%"), (0.001, "<1%"), (0.3, "30%"), (0.999, ">99%"), (1.0, "100%"),
])
def test_percent_reads_0_or_100_only_when_exact(share, text):
    assert heatmaps._percent(share) == text


def test_coordinate_pairs_cover_every_pair_of_the_first_four():
    assert plots.coordinate_pairs(4) == [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    assert plots.coordinate_pairs(6) == plots.coordinate_pairs(4)
    assert plots.coordinate_pairs(2) == [(0, 1)]
    assert plots.coordinate_pairs(1) == [(0, 0)]


def _separated(xy, labels):
    """Every two groups' centres further apart than 3x their largest spread."""
    groups = np.unique(labels)
    centres = np.array([xy[labels == g].mean(axis=0) for g in groups])
    spread = max(float(np.linalg.norm(xy[labels == g] - c, axis=1).max())
                 for g, c in zip(groups, centres, strict=True))
    gaps = [np.linalg.norm(centres[a] - centres[b])
            for a in range(len(groups)) for b in range(a + 1, len(groups))]
    return min(gaps) > 3 * spread


def test_some_coordinate_pair_separates_well_separated_clusters():
    # four tight clusters at the vertices of a tetrahedron in 3-D, padded to
    # 4-D: the first three coordinates (the old 3-D view) include a pair that
    # separates them, and the pairs panel shows it
    rng = np.random.default_rng(0)
    vertices = np.array([[1, 1, 1, 0], [1, -1, -1, 0], [-1, 1, -1, 0], [-1, -1, 1, 0]], float)
    labels = np.repeat(np.arange(4), 30)
    points = vertices[labels] + rng.normal(scale=0.05, size=(120, 4))
    pairs = plots.coordinate_pairs(4)
    assert any(_separated(points[:, [i, j]], labels) for i, j in pairs)
    assert not _separated(points[:, [0, 0]], labels)  # one coordinate is not enough


def test_the_fourroom_embedding_has_a_pair_showing_four_rooms():
    world = cd.FourRooms()
    traj = cd.simulate(world, 100_000, seed=0, observation="position")
    cells = world.free_cells
    rooms = np.asarray(world.contexts)[cells[:, 0], cells[:, 1]]
    counts = counting.symbol_counts(np.asarray(traj.observations, np.int64), world.n_free)
    emb = np.asarray(spectral.embed(counts.toarray(), 4))
    in_room = rooms >= 0
    assert any(_separated(emb[np.ix_(in_room, [i, j])], rooms[in_room])
               for i, j in plots.coordinate_pairs(4))


def test_test_room_door_is_where_rooms_world_puts_it(test_rooms):
    world = cd.RoomsWorld()
    door = plots.test_room_door(np.asarray(test_rooms[0].layout).shape)
    assert door == world.door
    full = world.furnished_layout(0, seed=3)
    assert not full[door] and np.asarray(test_rooms[0].layout)[door]  # walled up


def test_levels_caption_explains_lines_bands_and_seed_counts():
    configs = {"default": {"runs": [{}, {}, {}]}, "paper": {"runs": [{}]}}
    text = levels._levels_caption(configs)
    assert "median over the training seeds (3 for default, 1 for paper)" in text
    assert "min-max" in text


# ------------------------------------------------------------ written PNGs
@pytest.mark.parametrize("observation", ["position", "neighborhood"])
def test_fourrooms_figure_writes_a_png_of_the_expected_size(tmp_path, observation):
    traj = cd.simulate(cd.FourRooms(), 5_000, seed=1, observation=observation)
    out = plots.fourrooms_figure(traj, tmp_path / "f", title="t")
    assert out == tmp_path / "f.png"
    assert _png_size(out) == (1600, 530)


def test_test_rooms_figure_writes_a_png_of_the_expected_size(tmp_path, test_rooms):
    out = plots.test_rooms_figure(test_rooms, tmp_path / "rooms.png")
    assert _png_size(out) == (940, 420)


def _walks(rooms, n_steps=400):
    return [cd.simulate(room, n_steps, seed=k) for k, room in enumerate(rooms)]


def test_unit_heatmaps_size_grows_with_levels_and_units(tmp_path, test_rooms):
    walks = _walks(test_rooms)
    n = walks[0].positions.shape[0]
    # level 0: unit 0 in room 0 only, unit 1 in room 1 only; level 1 silent
    units = [np.stack([np.full(n, k), np.full(n, -1)]) for k in range(2)]
    layouts = [np.asarray(r.layout) for r in test_rooms]
    out = plots.unit_heatmaps(units, [w.positions for w in walks], layouts,
                              tmp_path / "h.png", names=["y", "s"], contexts=[0, 1],
                              n_units=[2, 2], doors=[(49, 25), (49, 25)])
    assert _png_size(out) == (970, 530)
    one = plots.unit_heatmaps(units, [w.positions for w in walks], layouts,
                              tmp_path / "one.png", levels=[0], title="t", n_units=[2, 2])
    assert _png_size(one) == (970, 350)


def test_test_room_heatmaps_writes_the_top_level(tmp_path, test_rooms):
    walks = _walks(test_rooms, 3_000)
    train = cd.simulate(cd.RoomsWorld(), 20_000, seed=2)
    model = cd.HierarchicalTransitionModel(n_clusters=(6, 2), random_state=0).fit(
        train.observations)
    out = plots.test_room_heatmaps(model, walks, test_rooms, tmp_path / "top.png",
                                   levels=[model.n_levels_ - 1], title="top")
    assert _png_size(out) == (970, 350)
