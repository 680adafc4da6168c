"""``fit`` and ``transform`` of :class:`~context_discovery.Chunks` (one
sequence in pieces) equal the one-shot call on the concatenated array: the
same fitted levels, restart scores and prediction counts, bit-identical
units; for a list, a callable source, and a walk simulated chunk by chunk."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

import context_discovery as cd
from context_discovery.learning import chunks as chunks_module
from context_discovery.learning.counting import as_episodes
from context_discovery.learning.levels import level0
from context_discovery.learning.prediction import NextObservationModel

N_STEPS = 200_000
QUICK = {"n_clusters": (30, 30, 2), "n_restarts": 2}


@pytest.fixture(scope="module")
def walk() -> np.ndarray:
    return cd.simulate(cd.RoomsWorld(), N_STEPS, seed=3).observations


def run_cut(walk: np.ndarray) -> int:
    """A step inside a run where level 1 collapses: the walk repeats one
    observation for three steps, so level 0's nodes (and units) repeat."""
    same = (walk[1:-1] == walk[:-2]) & (walk[1:-1] == walk[2:])
    return int(np.flatnonzero(same)[len(np.flatnonzero(same)) // 2]) + 1


def pieces(walk: np.ndarray) -> list[np.ndarray]:
    """The walk in 60 chunks of uneven sizes: lengths 1 (also twice in a
    row, and first), an empty chunk, a cut inside a collapsed run."""
    rng = np.random.default_rng(0)
    cuts = [1, 2, 3, 3, 500, 501, run_cut(walk), run_cut(walk) + 1]  # 3 twice: an empty chunk
    cuts += rng.choice(np.arange(600, N_STEPS), 50, replace=False).tolist()
    return np.split(walk, sorted(cuts))


def assert_same_fit(got: cd.HierarchicalTransitionModel,
                    want: cd.HierarchicalTransitionModel) -> None:
    np.testing.assert_array_equal(got.restart_scores_, want.restart_scores_)
    np.testing.assert_array_equal(got.n_events_, want.n_events_)
    assert got.best_restart_ == want.best_restart_
    for g, w in zip(got.levels_, want.levels_, strict=True):
        got_arrays = g.to_arrays()
        for key, value in w.to_arrays().items():
            assert got_arrays[key].dtype == value.dtype, key
            np.testing.assert_array_equal(got_arrays[key], value, err_msg=key)
    want_counts = want.next_observation_model_.to_arrays()
    for key, value in got.next_observation_model_.to_arrays().items():
        assert value.dtype == want_counts[key].dtype, key
        np.testing.assert_array_equal(value, want_counts[key], err_msg=key)


@pytest.fixture(scope="module", params=[True, False], ids=["collapse", "no-collapse"])
def fitted(request: pytest.FixtureRequest, walk: np.ndarray
           ) -> tuple[cd.HierarchicalTransitionModel, cd.HierarchicalTransitionModel]:
    one_shot = cd.HierarchicalTransitionModel(collapse_repeats=request.param, **QUICK)
    chunked = cd.HierarchicalTransitionModel(collapse_repeats=request.param, **QUICK)
    return one_shot.fit(walk), chunked.fit(cd.Chunks(pieces(walk)))


def test_the_cut_lies_inside_a_collapsed_run(walk: np.ndarray) -> None:
    """The level-0 unit stays the same across the cut, so level 1 has one
    element spanning it (the case the boundary merge exists for)."""
    model = cd.HierarchicalTransitionModel(**QUICK).fit(walk)
    t = run_cut(walk)
    assert len(set(model.transform(walk[t - 2:t + 2], levels=[0])[0, 1:].tolist())) == 1


def test_fit_of_chunks_equals_the_one_shot_fit(fitted: tuple[
        cd.HierarchicalTransitionModel, cd.HierarchicalTransitionModel]) -> None:
    one_shot, chunked = fitted
    assert_same_fit(chunked, one_shot)


def test_level_one_of_chunks_is_the_walks_in_a_byte_a_symbol(walk: np.ndarray, fitted: tuple[
        cd.HierarchicalTransitionModel, cd.HierarchicalTransitionModel]) -> None:
    """What each restart builds from the chunks: level 1's sequence of the
    joined walk, its symbols (level 0's 30 units) a byte each."""
    one_shot, _ = fitted
    collapse = bool(one_shot.collapse_repeats)
    data, lift = level0(as_episodes(walk), collapse)
    chunk_data, chunk_lift = level0(cd.Chunks(pieces(walk)).same_every_pass(), collapse)
    np.testing.assert_array_equal(chunk_data.pairs, data.pairs)
    units = one_shot.levels_[0].units
    want, got = lift(units), chunk_lift(units)
    assert got.symbols.dtype == np.uint8
    np.testing.assert_array_equal(got.symbols, want.symbols)
    np.testing.assert_array_equal(got.starts, want.starts)
    assert got.durations.tobytes() == want.durations.tobytes()


def test_transform_of_chunks_is_bit_identical(walk: np.ndarray, fitted: tuple[
        cd.HierarchicalTransitionModel, cd.HierarchicalTransitionModel]) -> None:
    model = fitted[0]
    parts = pieces(walk)
    got = model.transform(cd.Chunks(parts))
    assert [u.shape for u in got] == [(model.n_levels_, len(p)) for p in parts]
    want = model.transform(walk)
    joined = np.concatenate(got, axis=1)
    assert joined.dtype == want.dtype == np.int8
    np.testing.assert_array_equal(joined, want)
    chosen = np.concatenate(model.transform(cd.Chunks(parts), levels=[-1, 0]), axis=1)
    np.testing.assert_array_equal(chosen, model.transform(walk, levels=[-1, 0]))


def test_score_of_chunks_is_that_of_the_walk(walk: np.ndarray, fitted: tuple[
        cd.HierarchicalTransitionModel, cd.HierarchicalTransitionModel]) -> None:
    model = fitted[0]
    assert model.score(cd.Chunks(pieces(walk[:5000]))) == model.score(walk[:5000])


def test_a_pass_of_fit_over_chunks_holds_one_chunks_rows(walk: np.ndarray, fitted: tuple[
        cd.HierarchicalTransitionModel, cd.HierarchicalTransitionModel]) -> None:
    """The units of the pass that takes the prediction counts are made as
    each chunk is read, not for the whole walk first (at 1e9 steps that was
    10 GB): a source failing at its second chunk is not read that far for
    the first chunk's rows."""
    model = fitted[0]

    def failing() -> Iterator[np.ndarray]:
        yield walk[:1000]
        raise RuntimeError("the second chunk was read")

    rows = model._chunk_rows(cd.Chunks(failing), list(range(model.n_levels_)))
    np.testing.assert_array_equal(next(rows), model.transform(walk[:1000]))
    with pytest.raises(RuntimeError, match="second chunk"):
        next(rows)


def test_a_callable_simulating_chunks_fits_like_the_joined_walk() -> None:
    """Chunks made on the fly: a walk per seed, of uneven lengths."""
    def simulated() -> Iterator[np.ndarray]:
        for seed in range(6):
            yield cd.simulate(cd.RoomsWorld(), 7_000 + 1_000 * seed, seed=seed).observations

    walk = np.concatenate(list(simulated()))
    model = cd.HierarchicalTransitionModel(**QUICK)
    assert_same_fit(model.fit(cd.Chunks(simulated)),
                    cd.HierarchicalTransitionModel(**QUICK).fit(walk))
    got = np.concatenate(model.transform(cd.Chunks(simulated)), axis=1)
    np.testing.assert_array_equal(got, model.transform(walk))


def test_counts_added_up_in_small_batches_are_the_same(
        walk: np.ndarray, monkeypatch: pytest.MonkeyPatch) -> None:
    """The row counters add up their buffers many times over, and the chunks
    come in different dtypes (uint64 next to signed types): same result."""
    part = walk[:20_000]
    want = cd.HierarchicalTransitionModel(**QUICK).fit(part)
    monkeypatch.setattr(chunks_module, "_BUFFER_ROWS", 16)
    dtypes = [np.uint16, np.int64, np.uint64, np.int32]
    parts = [c.astype(dtypes[i % 4]) for i, c in enumerate(np.array_split(part, 37))]
    model = cd.HierarchicalTransitionModel(**QUICK).fit(cd.Chunks(parts))
    assert_same_fit(model, want)
    np.testing.assert_array_equal(np.concatenate(model.transform(cd.Chunks(parts)), axis=1),
                                  want.transform(part))


def test_prediction_counts_fed_piece_by_piece(walk: np.ndarray) -> None:
    """``fit_chunks`` equals ``fit`` of the joined walk and units, also
    with symbols of different dtypes and the flat model alone."""
    x = walk[:30_000].astype(np.int64)
    units = np.where(np.arange(x.size) % 7 == 0, -1, x % 5)[None].repeat(2, axis=0)
    units[1] = x % 3
    cuts = [0, 1, 2, 999, 1000, 17_000, x.size]
    parts = [(x[a:b].astype(np.uint32 if i % 2 else np.int16), units[:, a:b])
             for i, (a, b) in enumerate(zip(cuts[:-1], cuts[1:], strict=True))]
    for rows in (units, units[:0]):
        want = NextObservationModel().fit(x, rows).to_arrays()
        got = NextObservationModel().fit_chunks(
            (p, u[: rows.shape[0]]) for p, u in parts).to_arrays()
        assert got.keys() == want.keys()
        for key in want:
            np.testing.assert_array_equal(got[key], want[key], err_msg=key)


def test_rows_filled_from_pieces_are_the_joined_rows() -> None:
    rng = np.random.default_rng(0)
    parts = [rng.integers(-1, 30, (3, n)).astype(np.int8) for n in (5, 0, 1, 40)]
    got = chunks_module.filled_rows(iter(parts), (3, 46), np.int8)
    np.testing.assert_array_equal(got, np.concatenate(parts, axis=1))
    with pytest.raises(cd.errors.SequenceError, match="46 steps, not 47"):
        chunks_module.filled_rows(iter(parts), (3, 47), np.int8)
