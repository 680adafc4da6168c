"""The native k-means against scikit-learn's KMeans, which it follows: the
same partitions from the same generator, the generator left in the same
state, and the core's checks of its inputs."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.cluster import KMeans

from context_discovery import _native
from context_discovery.errors import InvalidParameterError, InvalidTypeError
from context_discovery.learning.kmeans import _same_clustering, kmeans_labels


def _problem(seed: int) -> tuple[np.ndarray, int, np.ndarray | None]:
    """Gaussian blobs on the unit sphere (as a spectral embedding's rows),
    weighted like a level's nodes on odd seeds."""
    rs = np.random.RandomState(seed)
    n, d = rs.randint(20, 300), rs.randint(2, 20)
    k = rs.randint(2, min(n, 25))
    centres = rs.randn(k, d) * rs.uniform(0.5, 3)
    x = centres[rs.randint(k, size=n)] + rs.randn(n, d) * rs.uniform(0.1, 1.5)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    return x, k, (rs.gamma(0.5, size=n) if seed % 2 else None)


@pytest.mark.parametrize("seed", range(40))
def test_same_partition_and_generator_state_as_scikit_learn(seed):
    x, k, w = _problem(seed)
    ours, theirs = np.random.RandomState(seed), np.random.RandomState(seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        expected = KMeans(n_clusters=k, n_init=10, random_state=theirs).fit(
            x, sample_weight=w).labels_
    labels = kmeans_labels(x, k, w, ours, 10)
    assert labels.dtype == np.int64 and labels.shape == (x.shape[0],)
    assert _same_clustering(labels, expected) and _same_clustering(expected, labels)
    assert ours.random_sample() == theirs.random_sample()


def test_same_clustering_is_a_renaming():
    assert _same_clustering(np.array([0, 0, 1, 2]), np.array([2, 2, 0, 1]))
    assert not _same_clustering(np.array([0, 0, 1, 1]), np.array([0, 1, 1, 1]))


def test_a_seed_gives_one_result():
    x, k, w = _problem(1)
    assert np.array_equal(kmeans_labels(x, k, w, 7, 10), kmeans_labels(x, k, w, 7, 10))


def _run(x=None, w=None, k=2, first=0, uniforms=None, trials=1):
    x = np.zeros((3, 2)) if x is None else x
    w = np.ones(3) if w is None else w
    uniforms = np.full((k - 1) * trials, 0.5) if uniforms is None else uniforms
    return _native.kmeans_run(x, w, k, first, uniforms, trials, 300, 0.0)


@pytest.mark.parametrize("kwargs, error, message", [
    ({"k": 4}, InvalidParameterError, "k must be in 1..=3, got 4"),
    ({"k": 0, "uniforms": np.zeros(0)}, InvalidParameterError, "k must be in 1..=3, got 0"),
    ({"first": 3}, InvalidParameterError, "first must be below 3, got 3"),
    ({"uniforms": np.zeros(2)}, InvalidParameterError, "uniforms must hold"),
    ({"w": np.array([1.0, -1.0, 1.0])}, InvalidParameterError, "weights must be finite"),
    ({"w": np.ones(2)}, InvalidParameterError, "one element per row of x"),
    ({"x": np.full((3, 2), np.nan)}, InvalidParameterError, "x must be finite"),
    ({"x": np.zeros((3, 2), dtype=np.float32)}, InvalidTypeError, "x must be a 2-D float64"),
    ({"x": np.zeros(3)}, InvalidTypeError, "x must be a 2-D float64"),
])
def test_native_bad_inputs(kwargs, error, message):
    with pytest.raises(error, match=message):
        _run(**kwargs)
