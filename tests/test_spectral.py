"""Spectral embedding and clustering: shapes, documented edge cases,
determinism, both solvers, and the four-room example (paper Fig. 1)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from sklearn.metrics import adjusted_rand_score

import context_discovery as cd
from context_discovery import spectral
from context_discovery.reproduction.experiments import fourrooms_full


def two_cliques(n: int = 6, bridge: float = 0.05) -> np.ndarray:
    """Two dense groups of ``n`` nodes joined by weak edges."""
    c = np.zeros((2 * n, 2 * n))
    c[:n, :n] = 1.0
    c[n:, n:] = 1.0
    np.fill_diagonal(c, 0.0)
    c[0, n] = c[n, 0] = bridge
    return c


@pytest.mark.parametrize("variant", ["njw", "paper"])
def test_embed_separates_two_groups(variant: str) -> None:
    emb, lam = spectral.embed(two_cliques(), 2, variant=variant, return_eigenvalues=True)
    assert emb.shape == (12, 2)
    np.testing.assert_allclose(np.linalg.norm(emb, axis=1), 1.0)
    assert lam.shape == (2,)
    assert np.real(lam[0]) == pytest.approx(1.0)
    labels = spectral.cluster(emb, 2, random_state=0)
    assert adjusted_rand_score(np.repeat([0, 1], 6), labels) == 1.0


def test_embed_accepts_sparse_and_dense_equally() -> None:
    c = two_cliques()
    a = spectral.embed(c, 3)
    b = spectral.embed(sp.csr_array(c), 3)
    np.testing.assert_allclose(a, b, atol=1e-10)


def test_isolated_nodes_get_zero_rows() -> None:
    c = np.zeros((14, 14))
    c[:12, :12] = two_cliques()
    emb = spectral.embed(c, 2)
    assert np.all(emb[12:] == 0)
    assert np.all(np.linalg.norm(emb[:12], axis=1) > 0.99)


def test_more_components_than_nodes_pads_with_zeros() -> None:
    c = np.array([[0.0, 2.0, 1.0], [1.0, 0.0, 2.0], [2.0, 1.0, 0.0]])
    for variant in ("njw", "paper"):
        emb, lam = spectral.embed(c, 5, variant=variant, return_eigenvalues=True)
        assert emb.shape == (3, 5)
        assert np.all(emb[:, 3:] == 0)
        assert np.all(np.isnan(lam[3:]))


def test_disconnected_graph_eigenvalue_one_per_component() -> None:
    c = two_cliques(bridge=0.0)
    emb, lam = spectral.embed(c, 2, return_eigenvalues=True)
    np.testing.assert_allclose(lam, [1.0, 1.0])
    labels = spectral.cluster(emb, 2, random_state=0)
    assert adjusted_rand_score(np.repeat([0, 1], 6), labels) == 1.0


def test_paper_variant_complex_pair_and_minus_one() -> None:
    # a directed 3-cycle: eigenvalues 1, exp(+-2 pi i / 3)
    cyc = np.roll(np.eye(3), 1, axis=1)
    emb, lam = spectral.embed(cyc, 3, variant="paper", return_eigenvalues=True)
    assert lam[0] == pytest.approx(1.0)
    w = np.exp(2j * np.pi / 3)
    assert lam[1] == pytest.approx(w)
    assert lam[2] == pytest.approx(np.conj(w))
    # the columns (constant, Re, Im) have full rank
    assert np.linalg.matrix_rank(emb) == 3
    # an undirected 4-cycle is bipartite: eigenvalues 1, 0, 0, -1. Ordered by
    # real part, -1 is last and is not used with k = 3.
    ring = np.roll(np.eye(4), 1, axis=1) + np.roll(np.eye(4), -1, axis=1)
    _, lam = spectral.embed(ring, 3, variant="paper", return_eigenvalues=True)
    assert np.all(np.real(lam) > -0.5)


def test_arpack_path_matches_dense(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(0)
    n = 60
    c = two_cliques(n // 2, bridge=0.5) * rng.uniform(0.5, 1.5, size=(n, n))
    dense = spectral.embed(c, 3)
    monkeypatch.setattr(spectral, "DENSE_LIMIT", 10)
    sparse_ = spectral.embed(sp.csr_array(c), 3)
    # same subspace (signs are fixed, so the columns agree up to rounding)
    np.testing.assert_allclose(np.abs(dense.T @ sparse_), np.abs(dense.T @ dense), atol=1e-6)
    np.testing.assert_allclose(dense, sparse_, atol=1e-6)
    pap = spectral.embed(sp.csr_array(c), 3, variant="paper")
    assert pap.shape == (n, 3)


def test_embed_is_deterministic() -> None:
    rng = np.random.default_rng(1)
    c = rng.poisson(1.0, size=(30, 30)).astype(float)
    for variant in ("njw", "paper"):
        a = spectral.embed(c, 4, variant=variant, random_state=3)
        b = spectral.embed(c, 4, variant=variant, random_state=3)
        np.testing.assert_array_equal(a, b)


def test_embed_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="square"):
        spectral.embed(np.ones((2, 3)), 1)
    with pytest.raises(ValueError, match="non-negative"):
        spectral.embed(-np.ones((2, 2)), 1)
    with pytest.raises(ValueError, match="at least 1"):
        spectral.embed(np.ones((2, 2)), 0)
    with pytest.raises(ValueError, match="variant"):
        spectral.embed(np.ones((2, 2)), 1, variant="lol")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        spectral.embed(np.ones((2, 2)), 1.5)  # type: ignore[arg-type]
    emb = spectral.embed(np.zeros((3, 3)), 2)  # all isolated: all zero
    assert emb.shape == (3, 2) and not emb.any()


@pytest.mark.parametrize("method", ["kmeans", "agglomerative"])
def test_cluster_blobs(method: str) -> None:
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(0, 0.1, (20, 2)), rng.normal(3, 0.1, (10, 2))])
    truth = np.repeat([0, 1], [20, 10])
    for w in (None, np.linspace(1, 2, 30)):
        labels = spectral.cluster(x, 2, method=method, weights=w, random_state=0)
        assert labels.dtype == np.int64
        assert adjusted_rand_score(truth, labels) == 1.0
        assert labels[0] == 0  # canonical order: the heavier cluster is 0


def test_weighted_ward_with_unit_weights_matches_sklearn() -> None:
    rng = np.random.default_rng(2)
    x = rng.normal(size=(40, 3))
    a = spectral.cluster(x, 5, method="agglomerative")
    b = spectral.cluster(x, 5, method="agglomerative", weights=np.ones(40))
    assert adjusted_rand_score(a, b) == 1.0


def test_cluster_edge_cases() -> None:
    x = np.arange(6, dtype=float).reshape(3, 2)
    np.testing.assert_array_equal(np.sort(spectral.cluster(x, 5)), [0, 1, 2])
    assert spectral.cluster(x, 1).tolist() == [0, 0, 0]
    assert spectral.cluster(np.zeros((0, 2)), 3).shape == (0,)
    with pytest.raises(ValueError):
        spectral.cluster(x, 0)
    with pytest.raises(ValueError):
        spectral.cluster(x, 2, method="dbscan")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        spectral.cluster(x, 2, weights=np.ones(2))
    with pytest.raises(ValueError):
        spectral.cluster(x, 2, weights=-np.ones(3))
    with pytest.raises(ValueError):
        spectral.cluster(np.ones(3), 2)


def test_cluster_deterministic() -> None:
    rng = np.random.default_rng(5)
    x = rng.normal(size=(100, 4))
    a = spectral.cluster(x, 7, random_state=11)
    b = spectral.cluster(x, 7, random_state=11)
    np.testing.assert_array_equal(a, b)


def test_fourrooms_fully_observable_ari() -> None:
    """Paper Fig. 1: 4-dim spectral space, 4 clusters, one per room."""
    res = fourrooms_full(seed=0, quick=True)
    assert res.default >= 0.95
    assert res.n_states == cd.FourRooms().n_free == 104
