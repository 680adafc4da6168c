"""The number of levels from the data (``min_events``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import context_discovery as cd
from context_discovery.errors import FileFormatError
from context_discovery.learning.hierarchy import DEFAULT_MIN_EVENTS, HierarchicalTransitionModel

#: Seven scheduled levels: more than 20k steps of the four-room walk support.
DEEP = dict(n_clusters=(6,) * 6 + (2,), min_count=0, n_restarts=2)


@pytest.fixture(scope="module")
def walk() -> np.ndarray:
    return cd.simulate(cd.FourRooms(), 20_000, seed=3).observations


def test_depth_stops_at_the_first_short_sequence(walk: np.ndarray) -> None:
    m = HierarchicalTransitionModel(**DEEP, min_events=2_000).fit(walk)
    assert 2 <= m.n_levels_ < 7
    # every level below the top had enough events, the top's sequence had not
    assert all(n >= 2_000 for n in m.n_events_[1:-1])
    assert m.n_events_[-1] < 2_000
    assert m.levels_[-1].n_units == 2  # the schedule's last entry is the top
    assert f"{m.n_levels_} of 7 levels" in m.depth_reason_
    assert f"{m.n_events_[-1]:,} events (< min_events=2,000)" in m.depth_reason_
    rows = m.transform(walk)
    assert rows.shape == (m.n_levels_, walk.shape[0])


def test_without_min_events_the_whole_schedule(walk: np.ndarray) -> None:
    m = HierarchicalTransitionModel(**DEEP, min_events=None).fit(walk)
    assert m.n_levels_ == 7
    assert "min_events=None" in m.depth_reason_
    assert HierarchicalTransitionModel.paper().min_events is None
    assert HierarchicalTransitionModel().min_events == DEFAULT_MIN_EVENTS


def test_the_same_data_more_events_more_levels(walk: np.ndarray) -> None:
    shallow = HierarchicalTransitionModel(**DEEP, min_events=4_000).fit(walk)
    deep = HierarchicalTransitionModel(**DEEP, min_events=1_000).fit(walk)
    assert shallow.n_levels_ < deep.n_levels_


def test_a_truncated_model_saves_and_loads(walk: np.ndarray, tmp_path: Path) -> None:
    m = HierarchicalTransitionModel(**DEEP, min_events=2_000).fit(walk)
    back = HierarchicalTransitionModel.load(m.save(tmp_path / "m.npz"))
    assert back.n_levels_ == m.n_levels_ and back.depth_reason_ == m.depth_reason_
    np.testing.assert_array_equal(back.transform(walk), m.transform(walk))


@pytest.mark.parametrize("n_levels", [8, 1])  # more than scheduled; fewer than 2
def test_a_file_with_an_impossible_depth_is_refused(
        walk: np.ndarray, tmp_path: Path, n_levels: int) -> None:
    m = HierarchicalTransitionModel(**DEEP, min_events=2_000).fit(walk)
    path = m.save(tmp_path / "m.npz")
    with np.load(path, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    assert "arrays/n_levels" in arrays
    arrays["arrays/n_levels"] = np.array(n_levels, dtype=np.int64)
    np.savez(tmp_path / "bad.npz", **arrays)  # type: ignore[arg-type]
    with pytest.raises(FileFormatError, match=rf"n_levels is {n_levels}, expected \[2, 7\]"):
        HierarchicalTransitionModel.load(tmp_path / "bad.npz")
