"""Saving and loading models: round trips, corrupt files, atomic saves."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

import context_discovery as cd
from context_discovery.errors import FileFormatError
from context_discovery.learning import model_file
from context_discovery.learning.hierarchy import HierarchicalTransitionModel
from context_discovery.learning.model_file import MODEL_FORMAT, MODEL_FORMAT_VERSION

SCHEDULE = (12, 8, 2)


@pytest.fixture(scope="module")
def walks() -> tuple[np.ndarray, np.ndarray]:
    world = cd.RoomsWorld()
    train = cd.simulate(world, 60_000, seed=5).observations
    test = cd.simulate(world, 20_000, seed=6).observations
    return train, test


@pytest.fixture(scope="module")
def model(walks: tuple[np.ndarray, np.ndarray]) -> HierarchicalTransitionModel:
    return HierarchicalTransitionModel(n_clusters=SCHEDULE, min_count=5).fit(walks[0])


@pytest.fixture()
def saved(model: HierarchicalTransitionModel, tmp_path: Path) -> Path:
    return model.save(tmp_path / "model.npz")


def test_round_trip_transform_identical(model, walks, saved):
    loaded = HierarchicalTransitionModel.load(saved)
    assert loaded.get_params() == model.get_params()
    for obs in walks:
        np.testing.assert_array_equal(loaded.transform(obs), model.transform(obs))
    # unseen observations too
    odd = np.array([0, 511, 3, 511, 7, 7, 7], dtype=np.int64)
    np.testing.assert_array_equal(loaded.transform(odd), model.transform(odd))
    np.testing.assert_array_equal(loaded.n_events_, model.n_events_)
    assert loaded.n_observations_ == model.n_observations_
    for a, b in zip(loaded.levels_, model.levels_, strict=True):
        np.testing.assert_array_equal(a.pairs, b.pairs)
        np.testing.assert_array_equal(a.units, b.units)
        np.testing.assert_array_equal(a.embedding, b.embedding)
        assert (a.counts != b.counts).nnz == 0


def test_method_save_and_paper_params(walks, tmp_path):
    paper = HierarchicalTransitionModel.paper()
    paper.set_params(n_clusters=(6, 4, 2))
    paper.fit(walks[0])
    path = paper.save(tmp_path / "paper")  # .npz appended
    assert path == tmp_path / "paper.npz" and path.is_file()
    loaded = HierarchicalTransitionModel.load(tmp_path / "paper")  # found without suffix too
    assert loaded.get_params() == paper.get_params()
    np.testing.assert_array_equal(loaded.transform(walks[1]), paper.transform(walks[1]))


def test_metadata(saved):
    meta = model_file.read_metadata(saved)
    assert meta["format"] == MODEL_FORMAT
    assert meta["format_version"] == MODEL_FORMAT_VERSION
    assert meta["package_version"] == cd.__version__
    assert meta["params"]["n_clusters"] == list(SCHEDULE)
    with np.load(saved, allow_pickle=False) as data:  # no pickle needed anywhere
        assert all(data[name].dtype != object for name in data.files)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        HierarchicalTransitionModel.load(tmp_path / "nope.npz")


@pytest.mark.parametrize("keep", [0, 10, 0.5, -30])
def test_truncated_file(saved, tmp_path, keep):
    data = saved.read_bytes()
    if isinstance(keep, float):
        n = int(len(data) * keep)
    else:
        n = keep if keep >= 0 else len(data) + keep
    bad = tmp_path / "truncated.npz"
    bad.write_bytes(data[:n])
    with pytest.raises(ValueError, match="model"):
        HierarchicalTransitionModel.load(bad)


def test_corrupt_bytes(saved, tmp_path):
    data = bytearray(saved.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = bytes(64)
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(bytes(data))
    with pytest.raises(ValueError):
        HierarchicalTransitionModel.load(bad)


def _rewrite_metadata(src: Path, dst: Path, change) -> None:
    with np.load(src, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    meta = json.loads(str(arrays["__metadata__"]))
    change(meta)
    arrays["__metadata__"] = np.array(json.dumps(meta))
    np.savez(dst, **arrays)


def test_other_format_version(saved, tmp_path):
    bad = tmp_path / "future.npz"
    _rewrite_metadata(saved, bad, lambda m: m.update(format_version=MODEL_FORMAT_VERSION + 1))
    with pytest.raises(ValueError, match="format version"):
        HierarchicalTransitionModel.load(bad)


def test_unknown_class_is_refused(saved, tmp_path):
    bad = tmp_path / "evil.npz"
    _rewrite_metadata(saved, bad, lambda m: m.update({"class": "os:system"}))
    with pytest.raises(FileFormatError, match="holds a 'os:system', not a Hier"):
        HierarchicalTransitionModel.load(bad)


def test_missing_array(saved, tmp_path):
    with np.load(saved, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files if not name.endswith("level1/units")}
    bad = tmp_path / "incomplete.npz"
    np.savez(bad, **arrays)
    with pytest.raises(ValueError, match="incomplete"):
        HierarchicalTransitionModel.load(bad)


@pytest.mark.parametrize("kind", ["trajectory", "other_npz", "text", "empty", "zip"])
def test_not_a_model(tmp_path, kind):
    path = tmp_path / f"{kind}.npz"
    if kind == "trajectory":
        cd.simulate(cd.FourRooms(), 100, seed=0).save(path)
    elif kind == "other_npz":
        np.savez(path, a=np.arange(3))
    elif kind == "text":
        path.write_text("hello, I am not a model\n")
    elif kind == "empty":
        path.write_bytes(b"")
    else:
        with zipfile.ZipFile(path, "w") as zf:
            zf.writestr("readme.txt", "a zip, not an npz")
    with pytest.raises(ValueError, match="model"):
        HierarchicalTransitionModel.load(path)


def test_unfitted_model_cannot_be_saved(tmp_path):
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        HierarchicalTransitionModel().save(tmp_path / "m.npz")
    assert not list(tmp_path.iterdir())


def test_interrupted_save_keeps_old_file(model, saved, tmp_path, monkeypatch):
    before = saved.read_bytes()

    def boom(fh, **arrays):
        fh.write(b"PK\x03\x04 partial garbage")
        raise KeyboardInterrupt  # the user pressed Ctrl-C in the middle of the write

    monkeypatch.setattr(model_file.np, "savez_compressed", boom)
    with pytest.raises(KeyboardInterrupt):
        model.save(saved)
    assert saved.read_bytes() == before  # the old model is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.npz"]  # no temp file left
    HierarchicalTransitionModel.load(saved)

    with pytest.raises(KeyboardInterrupt):
        model.save(tmp_path / "new.npz")
    assert not (tmp_path / "new.npz").exists()  # no half-written new file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.npz"]


#: A model file written by the code before the model file had one module
#: (commit 559f6b4), by ``HierarchicalTransitionModel(**OLD_PARAMS).fit(
#: cd.simulate(cd.RoomsWorld(), 30_000, seed=5).observations).save(path)``.
#: Write it again so when the format version changes.
OLD_MODEL = Path(__file__).parent / "data" / "model-format-4.npz"
OLD_PARAMS = {"n_clusters": (8, 6, 2), "min_count": 5, "n_restarts": 2, "n_init": 2,
              "min_events": None, "n_contexts": 2, "min_dwell": 50.0}


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def test_a_file_written_before_loads_and_is_written_back_the_same(tmp_path):
    loaded = HierarchicalTransitionModel.load(OLD_MODEL)
    assert loaded.get_params() == HierarchicalTransitionModel(**OLD_PARAMS).get_params()
    assert loaded.n_levels_ == 3 and loaded.n_contexts_ == 2
    # the same levels as the current code fits on the same walk (the context
    # layer's EM starts changed after the file was written, issue 23: its
    # tables, and the counts per context, are the file's own)
    train = cd.simulate(cd.RoomsWorld(), 30_000, seed=5).observations
    fresh = HierarchicalTransitionModel(**OLD_PARAMS).fit(train)
    old, new = model_file.fitted_arrays(loaded), model_file.fitted_arrays(fresh)
    assert old.keys() == new.keys()
    context_part = ("contexts/", f"prediction/level{loaded.n_levels_}/")
    for name in old:
        if not name.startswith(context_part):
            np.testing.assert_array_equal(old[name], new[name], err_msg=name)
    test = cd.simulate(cd.RoomsWorld(), 2_000, seed=6).observations
    np.testing.assert_array_equal(loaded.transform(test), fresh.transform(test))
    # and written back member for member, metadata included (but the writer's version)
    before, after = _arrays(OLD_MODEL), _arrays(loaded.save(tmp_path / "again.npz"))
    assert before.keys() == after.keys()
    meta_before, meta_after = (json.loads(str(a.pop("__metadata__"))) for a in (before, after))
    meta_before.pop("package_version")
    meta_after.pop("package_version")
    assert meta_before == meta_after
    for name in before:
        np.testing.assert_array_equal(before[name], after[name], err_msg=name)
