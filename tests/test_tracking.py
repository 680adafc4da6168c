"""Online tracking: a :class:`ContextTracker` fed any split of a stream into
chunks and single steps, reset at each episode start, gives exactly
``transform`` (its units) and ``predict`` (its context) of the whole stream;
its state saved and restored continues exactly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.exceptions import NotFittedError

import context_discovery as cd
from context_discovery.learning.evaluation import unit_rows
from context_discovery.learning.tracking import ContextTracker

N_STEPS = 3_000
#: A symbol no fit below has seen.
UNSEEN = 9_999


@pytest.fixture(scope="module", params=[(True, 2), (False, 2), (True, None)],
                ids=["collapse", "no-collapse", "levels-only"])
def model(request: pytest.FixtureRequest) -> cd.HierarchicalTransitionModel:
    walk = cd.simulate(cd.RoomsWorld(), 30_000, seed=0).observations
    # with the context layer (two contexts): the tracker's last row; and
    # without one
    collapse, n_contexts = request.param
    return cd.HierarchicalTransitionModel(n_clusters=(12, 6, 3, 2), n_restarts=1,
                                          collapse_repeats=collapse,
                                          n_contexts=n_contexts).fit(walk)


@pytest.fixture(scope="module")
def stream() -> np.ndarray:
    walk = cd.simulate(cd.RoomsWorld(), N_STEPS, seed=1).observations.astype(np.int64)
    walk[::97] = UNSEEN
    return walk


def step(tracker: ContextTracker, x: int, layered: bool) -> np.ndarray:
    """One step's units and, with a context layer, its context last: a column."""
    units = tracker.update(x)
    if layered:
        units = np.append(units, np.array([tracker.context], dtype=units.dtype))
    return units[:, None]


def chunk(tracker: ContextTracker, observations: np.ndarray, layered: bool) -> np.ndarray:
    """A chunk's units and, with a context layer, its contexts as a last row
    (the rows of ``unit_rows``)."""
    if not layered:
        return tracker.update_many(observations)
    units, contexts = tracker.update_many(observations, contexts=True)
    return np.concatenate([units, contexts[None]])


def feed(tracker: ContextTracker, episodes: list[np.ndarray], cuts: list[int],
         singles: int, layered: bool) -> np.ndarray:
    """Each episode after a reset, in chunks ending at ``cuts`` (positions in
    the episode); the first ``singles`` steps of each chunk one at a time."""
    out = []
    for episode in episodes:
        tracker.reset()
        bounds = sorted({0, len(episode), *(c for c in cuts if c < len(episode))})
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            k = min(singles, b - a)
            out += [step(tracker, x, layered) for x in episode[a:a + k]]
            out.append(chunk(tracker, episode[a + k:b], layered))
    return (np.concatenate(out, axis=1) if out
            else np.zeros((tracker.n_levels + layered, 0), np.int8))


@settings(max_examples=60, deadline=None)
@given(lengths=st.lists(st.integers(0, 700), min_size=1, max_size=6),
       cuts=st.lists(st.integers(1, 700), max_size=8), singles=st.integers(0, 3))
def test_any_chunking_equals_transform(model: cd.HierarchicalTransitionModel, stream: np.ndarray,
                                       lengths: list[int], cuts: list[int], singles: int) -> None:
    ends = np.minimum(np.cumsum(lengths), N_STEPS)
    episodes = np.split(stream[:ends[-1]], ends[:-1])
    layered = model.context_layer_ is not None
    got = feed(model.tracker(), episodes, cuts, singles, layered)
    want = unit_rows(model, episodes)
    assert got.dtype == want.dtype
    np.testing.assert_array_equal(got, want)


def test_no_reset_is_one_episode(model: cd.HierarchicalTransitionModel,
                                 stream: np.ndarray) -> None:
    tracker = model.tracker()
    layered = model.context_layer_ is not None
    got = np.concatenate([chunk(tracker, part, layered) for part in np.array_split(stream, 7)],
                         axis=1)
    np.testing.assert_array_equal(got, unit_rows(model, stream))
    assert tracker.update(int(stream[0])).shape == (model.n_levels_,)
    # a uint16 walk (as simulate writes it) is read in its own dtype
    small = model.tracker()
    np.testing.assert_array_equal(chunk(small, stream.astype(np.uint16), layered), got)


def test_state_continues_exactly(model: cd.HierarchicalTransitionModel, stream: np.ndarray,
                                 tmp_path: Path) -> None:
    tracker = model.tracker()
    layered = model.context_layer_ is not None
    head = chunk(tracker, stream[:1_234], layered)
    saved = tracker.state()
    path = tracker.save_state(tmp_path / "tracker.state")
    rest = chunk(tracker, stream[1_234:], layered)
    restored = model.tracker()
    restored.set_state(saved)
    from_file = model.tracker()
    from_file.load_state(path)
    np.testing.assert_array_equal(chunk(restored, stream[1_234:], layered), rest)
    np.testing.assert_array_equal(chunk(from_file, stream[1_234:], layered), rest)
    np.testing.assert_array_equal(np.concatenate([head, rest], axis=1), unit_rows(model, stream))


def test_a_state_of_another_model_is_refused(model: cd.HierarchicalTransitionModel) -> None:
    other = cd.HierarchicalTransitionModel(n_clusters=(5, 2), n_restarts=1).fit(
        cd.simulate(cd.RoomsWorld(), 5_000, seed=3).observations)
    with pytest.raises(cd.errors.InvalidParameterError, match="saved from another model"):
        model.tracker().set_state(other.tracker().state())


def test_tracker_needs_a_fitted_model() -> None:
    with pytest.raises(NotFittedError):
        cd.HierarchicalTransitionModel().tracker()
