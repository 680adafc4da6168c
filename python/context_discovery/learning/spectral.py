"""Spectral embedding and clustering of a transition graph (paper, Eqs. 3-4).

The input of :func:`embed` is a square matrix of transition counts ``C``
(``C[i, j]`` = how often node ``i`` was followed by node ``j``), sparse or
dense. Two embeddings are offered:

``variant="njw"`` (default, Ng, Jordan & Weiss 2002)
    The symmetrised affinity ``W = C + C^T``, its degrees ``d = W 1`` and the
    normalised affinity ``M = D^{-1/2} W D^{-1/2}``. ``M`` is symmetric, so its
    eigenpairs are real; the embedding is made of the eigenvectors of the
    ``n_components`` largest (algebraic) eigenvalues, rows scaled to unit
    length. Eigenvalues near -1 (bipartite-like structure, e.g. a lattice
    walk) are the *smallest* ones and therefore never used.

``variant="paper"`` (Hemion 2016, Eqs. 3-4 taken literally)
    The row-stochastic transition matrix ``T = D_out^{-1} C`` (rows without
    any outgoing count stay zero). ``T`` is not symmetric, so its eigenpairs
    can be complex. Eigenvalues are ordered by their **real part**, largest
    first (so eigenvalues near -1, which a walk on a lattice produces, come
    last and are not used, unlike with an ordering by modulus). Walking down
    that order, a real eigenvalue contributes its (real) right eigenvector; a
    complex-conjugate pair contributes two real columns, the real and the
    imaginary part of the eigenvector of the member with positive imaginary
    part (together they span the pair's real invariant subspace); when only
    one column is left for a pair, only the real part is used. Rows are then
    scaled to unit length (Eq. 4). The returned eigenvalues are complex and
    aligned with the columns (a pair's two columns carry ``lam`` and
    ``conj(lam)``).

Both are deterministic: the dense solver (LAPACK) is used up to
:data:`DENSE_LIMIT` nodes, ARPACK above with a start vector drawn from
``random_state``; each column's sign (phase, for complex eigenvectors) is fixed
so that its entry of largest magnitude is real and positive.

Degenerate inputs, all documented rather than errors:

* **isolated nodes** (no count in their row nor their column) are left out of
  the eigenproblem and get an all-zero row in the embedding;
* **disconnected graphs**: the eigenvalue 1 is repeated once per connected
  component and its eigenvectors span the component indicators; they are
  returned like any other eigenvectors (a clustering then separates the
  components, which is what a user wants);
* **n_components larger than the number of non-isolated nodes**: the extra
  columns are zero and their eigenvalues ``nan``, so the output shape is
  always ``(n_nodes, n_components)``.

:func:`cluster` groups the embedded rows: ``"kmeans"`` (optionally weighted,
e.g. by node frequency) or ``"agglomerative"`` (Ward linkage, the paper's
choice; with weights, a weighted Ward in which a node of weight ``w`` counts as
``w`` coincident points). Labels are renumbered canonically, by decreasing
total weight of the cluster (ties by first node), so equal inputs give equal
labels.
"""

from __future__ import annotations

from typing import Literal, overload

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from sklearn.utils import check_random_state

from ..errors import InvalidParameterError, InvalidTypeError
from ..validation import check_choice, check_int
from .kmeans import kmeans_labels

__all__ = [
    "DENSE_LIMIT",
    "embed",
    "cluster",
    "normalized_affinity",
    "transition_matrix",
    "canonical_labels",
]

#: Largest number of (non-isolated) nodes for which the dense eigensolver is
#: used; above it, ARPACK (``scipy.sparse.linalg.eigsh`` / ``eigs``).
DENSE_LIMIT = 2000

Variant = Literal["njw", "paper"]
Method = Literal["kmeans", "agglomerative"]


def _as_square_csr(counts: object) -> sp.csr_array:
    """Validate a count matrix and return it as a float64 CSR array."""
    if sp.issparse(counts):
        mat = sp.csr_array(counts, dtype=np.float64)
    else:
        arr = np.asarray(counts)
        if arr.dtype == object or not np.issubdtype(arr.dtype, np.number):
            raise InvalidTypeError(f"counts must be a numeric matrix, got dtype {arr.dtype}")
        if arr.ndim != 2:
            raise InvalidParameterError(
                f"counts must be a 2-D square matrix, got shape {arr.shape}")
        mat = sp.csr_array(arr.astype(np.float64))
    if mat.shape[0] != mat.shape[1]:
        raise InvalidParameterError(f"counts must be square, got shape {mat.shape}")
    if mat.nnz:
        if not np.all(np.isfinite(mat.data)):
            raise InvalidParameterError("counts must be finite")
        if mat.data.min() < 0:
            raise InvalidParameterError("counts must be non-negative")
    return mat


def normalized_affinity(counts: object) -> tuple[sp.csr_array, np.ndarray]:
    """``M = D^{-1/2} (C + C^T) D^{-1/2}`` and the degrees ``d`` of ``C + C^T``.

    Rows and columns of isolated nodes (``d == 0``) are zero.
    """
    c = _as_square_csr(counts)
    w = (c + c.T).tocsr()
    d = np.asarray(w.sum(axis=1)).ravel()
    inv = np.zeros_like(d)
    inv[d > 0] = 1.0 / np.sqrt(d[d > 0])
    dm = sp.diags_array(inv)
    return sp.csr_array(dm @ w @ dm), d


def transition_matrix(counts: object) -> sp.csr_array:
    """The row-stochastic ``T = D_out^{-1} C``; rows without counts stay zero."""
    c = _as_square_csr(counts)
    out = np.asarray(c.sum(axis=1)).ravel()
    inv = np.zeros_like(out)
    inv[out > 0] = 1.0 / out[out > 0]
    return sp.csr_array(sp.diags_array(inv) @ c)


def _fix_signs(vectors: np.ndarray) -> np.ndarray:
    """Rotate each column (sign, or phase if complex) so that its entry of
    largest magnitude is real and positive: eigenvectors are otherwise only
    defined up to that factor."""
    if vectors.size == 0:
        return vectors
    idx = np.argmax(np.abs(vectors), axis=0)
    pivot = vectors[idx, np.arange(vectors.shape[1])]
    scale = np.where(np.abs(pivot) > 0, np.abs(pivot) / np.where(pivot == 0, 1, pivot), 1)
    out = vectors * scale[None, :]
    if not np.iscomplexobj(vectors):
        out = out.real
    return out


def _start_vector(n: int, random_state: object) -> np.ndarray:
    return check_random_state(random_state).uniform(-1.0, 1.0, size=n)


def _njw_eigs(m: sp.csr_array, k: int, random_state: object) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` largest eigenpairs of the symmetric ``m`` (descending)."""
    n = m.shape[0]
    if n <= DENSE_LIMIT or k >= n - 1:
        # only the top k eigenpairs: much faster than the full decomposition
        vals, vecs = scipy.linalg.eigh(m.toarray(), subset_by_index=[n - k, n - 1], driver="evr")
        order = np.argsort(-vals, kind="stable")
        return vals[order], vecs[:, order]
    # M has spectrum in [-1, 1]; M + I is positive semi-definite, so its largest
    # magnitudes are M's largest algebraic eigenvalues and ARPACK converges well.
    shifted = m + sp.eye_array(n, format="csr")
    vals, vecs = spla.eigsh(
        shifted, k=k, which="LM", v0=_start_vector(n, random_state), tol=1e-10, maxiter=n * 20
    )
    vals = vals - 1.0
    order = np.argsort(-vals, kind="stable")
    return vals[order], vecs[:, order]


def _paper_eigs(t: sp.csr_array, k: int, random_state: object) -> tuple[np.ndarray, np.ndarray]:
    """Eigenpairs of ``t`` ordered by decreasing real part; enough of them to
    fill ``k`` real columns (see the module docstring for pairs)."""
    n = t.shape[0]
    if n <= DENSE_LIMIT or k + 2 >= n - 1:
        vals, vecs = scipy.linalg.eig(t.toarray())
    else:
        # one extra eigenpair so that a conjugate pair at the boundary is complete
        vals, vecs = spla.eigs(
            t, k=min(k + 2, n - 2), which="LR", v0=_start_vector(n, random_state),
            tol=1e-10, maxiter=n * 20,
        )
    # order by real part, then positive imaginary part first (stable on ties)
    order = np.lexsort((-vals.imag, -vals.real.round(12)))
    return vals[order], vecs[:, order]


def _paper_columns(
    vals: np.ndarray, vecs: np.ndarray, k: int, tol: float = 1e-10
) -> tuple[np.ndarray, np.ndarray]:
    """Real embedding columns from eigenpairs sorted by decreasing real part."""
    cols: list[np.ndarray] = []
    lams: list[complex] = []
    i = 0
    while len(cols) < k and i < len(vals):
        lam = vals[i]
        v = vecs[:, i]
        if abs(lam.imag) <= tol * max(1.0, abs(lam)):
            cols.append(_fix_signs(v[:, None].real.copy())[:, 0])
            lams.append(complex(lam.real, 0.0))
            i += 1
            continue
        if lam.imag < 0:  # lone negative member (its partner already used): skip
            i += 1
            continue
        v = _fix_signs(v[:, None])[:, 0]
        cols.append(v.real.copy())
        lams.append(complex(lam))
        if len(cols) < k:
            cols.append(v.imag.copy())
            lams.append(complex(lam.conjugate()))
        i += 1
        # skip the conjugate partner, which follows in the order
        if i < len(vals) and abs(vals[i] - lam.conjugate()) <= 1e-8 * max(1.0, abs(lam)):
            i += 1
    if not cols:
        return np.zeros((vecs.shape[0], 0)), np.zeros(0, dtype=complex)
    return np.column_stack(cols), np.asarray(lams, dtype=complex)


@overload
def embed(
    counts: object,
    n_components: int,
    variant: Variant = ...,
    *,
    normalize_rows: bool = ...,
    return_eigenvalues: Literal[False] = ...,
    random_state: object = ...,
) -> np.ndarray: ...


@overload
def embed(
    counts: object,
    n_components: int,
    variant: Variant = ...,
    *,
    normalize_rows: bool = ...,
    return_eigenvalues: Literal[True],
    random_state: object = ...,
) -> tuple[np.ndarray, np.ndarray]: ...


def embed(
    counts: object,
    n_components: int,
    variant: Variant = "njw",
    *,
    normalize_rows: bool = True,
    return_eigenvalues: bool = False,
    random_state: object = 0,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Map the nodes of a transition graph into an ``n_components``-dimensional
    spectral space (the module docstring says exactly which
    eigenvectors each variant uses).

    Parameters
    ----------
    counts : sparse or dense matrix, shape (n_nodes, n_nodes)
        Non-negative transition counts (node ``i`` followed by node ``j``).
    n_components : int
        Embedding dimension ``k`` (number of eigenvectors), at least 1.
    variant : {"njw", "paper"}, default "njw"
        ``"njw"``: eigenvectors of ``D^{-1/2} (C + C^T) D^{-1/2}``;
        ``"paper"``: (real parts of) eigenvectors of the row-stochastic ``T``.
    normalize_rows : bool, default True
        Scale each row to unit length (NJW step; paper Eq. 4). Zero rows stay
        zero.
    return_eigenvalues : bool, default False
        Also return the eigenvalues belonging to the columns (``float64`` for
        ``"njw"``, ``complex128`` for ``"paper"``; ``nan`` for padded columns).
    random_state : int, RandomState or None, default 0
        Seeds the ARPACK start vector (used above :data:`DENSE_LIMIT` nodes).

    Returns
    -------
    embedding : ndarray of shape (n_nodes, n_components)
    eigenvalues : ndarray of shape (n_components,)
        Only when ``return_eigenvalues`` is true.
    """
    n_components = check_int("n_components", n_components)
    if n_components < 1:
        raise InvalidParameterError(f"n_components must be at least 1, got {n_components}")
    check_choice("variant", variant, ("njw", "paper"))
    c = _as_square_csr(counts)
    n = c.shape[0]
    k = int(n_components)
    out = np.zeros((n, k))
    eig_dtype = np.float64 if variant == "njw" else np.complex128
    lam_out = np.full(k, np.nan, dtype=eig_dtype)
    active = np.flatnonzero(
        (np.asarray(c.sum(axis=1)).ravel() > 0) | (np.asarray(c.sum(axis=0)).ravel() > 0)
    )
    na = active.size
    if na:
        sub = c[active][:, active]
        kk = min(k, na)
        if variant == "njw":
            m, _ = normalized_affinity(sub)
            vals, vecs = _njw_eigs(m, kk, random_state)
            vecs = _fix_signs(vecs)
            lams: np.ndarray = vals
        else:
            vals, vecs = _paper_eigs(transition_matrix(sub), kk, random_state)
            vecs, lams = _paper_columns(vals, vecs, kk)
        ncol = vecs.shape[1]
        out[active, :ncol] = vecs
        lam_out[:ncol] = lams
    if normalize_rows:
        norms = np.linalg.norm(out, axis=1)
        nz = norms > 0
        out[nz] /= norms[nz, None]
    if return_eigenvalues:
        return out, lam_out
    return out


def canonical_labels(labels: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Renumber cluster labels ``0..k-1`` by decreasing total weight (ties: the
    cluster whose first member comes first). Negative labels are kept."""
    labels = np.asarray(labels, dtype=np.int64)
    ok = labels >= 0
    if not ok.any():
        return labels.copy()
    uniq, inv = np.unique(labels[ok], return_inverse=True)
    w = np.ones(inv.size) if weights is None else np.asarray(weights, dtype=np.float64)[ok]
    tot = np.bincount(inv, weights=w, minlength=uniq.size)
    first = np.full(uniq.size, labels.size, dtype=np.int64)
    np.minimum.at(first, inv, np.flatnonzero(ok))
    order = np.lexsort((first, -tot))
    rank = np.empty(uniq.size, dtype=np.int64)
    rank[order] = np.arange(uniq.size)
    out = labels.copy()
    out[ok] = rank[inv]
    return out


def _weighted_ward(x: np.ndarray, n_clusters: int, w: np.ndarray) -> np.ndarray:
    """Ward agglomeration where point ``i`` has mass ``w[i]``: merge the pair
    with the smallest increase of within-cluster weighted variance,
    ``w_a w_b / (w_a + w_b) * |mu_a - mu_b|^2``, until ``n_clusters`` remain.

    O(n^2) memory and O(n^2) per merge in vectorised numpy; fine for the few
    thousand nodes of a level.
    """
    n = x.shape[0]
    mu = x.astype(np.float64).copy()
    mass = w.astype(np.float64).copy()
    alive = np.ones(n, dtype=bool)
    member = np.arange(n)
    sq = np.sum(mu**2, axis=1)
    dist = sq[:, None] + sq[None, :] - 2 * mu @ mu.T
    np.maximum(dist, 0, out=dist)
    cost = (mass[:, None] * mass[None, :]) / (mass[:, None] + mass[None, :]) * dist
    np.fill_diagonal(cost, np.inf)
    for _ in range(n - n_clusters):
        flat = int(np.argmin(cost))
        a, b = divmod(flat, n)
        if a > b:
            a, b = b, a
        # merge b into a
        mu[a] = (mass[a] * mu[a] + mass[b] * mu[b]) / (mass[a] + mass[b])
        mass[a] += mass[b]
        alive[b] = False
        member[member == b] = a
        cost[b, :] = np.inf
        cost[:, b] = np.inf
        d = np.sum((mu - mu[a]) ** 2, axis=1)
        row = mass * mass[a] / (mass + mass[a]) * d
        row[~alive] = np.inf
        row[a] = np.inf
        cost[a, :] = row
        cost[:, a] = row
    return member


def cluster(
    embedding: np.ndarray,
    n_clusters: int,
    method: Method = "kmeans",
    weights: np.ndarray | None = None,
    random_state: object = None,
    *,
    n_init: int = 10,
) -> np.ndarray:
    """Cluster the rows of an embedding.

    Parameters
    ----------
    embedding : ndarray of shape (n_points, n_dims)
    n_clusters : int
        Number of clusters, at least 1. When it is not smaller than the number
        of points, every point is its own cluster (labels ``0..n_points-1`` in
        the canonical order); no error.
    method : {"kmeans", "agglomerative"}, default "kmeans"
        ``"kmeans"``: k-means (k-means++, ``n_init`` restarts; the native
        :func:`~context_discovery.learning.kmeans.kmeans_labels`, which
        follows scikit-learn's KMeans), with ``weights`` as sample weights.
        ``"agglomerative"``: Ward linkage (scikit-learn's when ``weights``
        is None, the paper's choice; a weighted Ward otherwise).
    weights : ndarray of shape (n_points,), optional
        Non-negative point weights (e.g. node frequency or time spent).
    random_state : int, RandomState or None
        Seeds k-means (agglomerative clustering is deterministic).
    n_init : int, default 10
        k-means restarts.

    Returns
    -------
    labels : ndarray of int64, shape (n_points,)
        In ``0..n_clusters-1``, renumbered by decreasing cluster weight.
    """
    x = np.asarray(embedding, dtype=np.float64)
    if x.ndim != 2:
        raise InvalidParameterError(
            f"embedding must be 2-D (n_points, n_dims), got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InvalidParameterError("embedding must be finite")
    n_clusters = check_int("n_clusters", n_clusters)
    if n_clusters < 1:
        raise InvalidParameterError(f"n_clusters must be at least 1, got {n_clusters}")
    check_choice("method", method, ("kmeans", "agglomerative"))
    n = x.shape[0]
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (n,):
            raise InvalidParameterError(f"weights must have shape ({n},), got {w.shape}")
        if not np.all(np.isfinite(w)) or (w < 0).any():
            raise InvalidParameterError("weights must be finite and non-negative")
        if n and w.sum() <= 0:
            raise InvalidParameterError("weights must not all be zero")
    else:
        w = None
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    if n_clusters >= n:
        return canonical_labels(np.arange(n), w)
    if n_clusters == 1:
        return np.zeros(n, dtype=np.int64)
    if method == "kmeans":
        n_distinct = np.unique(x, axis=0).shape[0]
        k = min(int(n_clusters), n_distinct)
        labels = kmeans_labels(x, k, w, random_state, n_init) if k > 1 else np.zeros(n)
    elif w is None:
        from sklearn.cluster import AgglomerativeClustering

        labels = AgglomerativeClustering(n_clusters=int(n_clusters), linkage="ward").fit(x).labels_
    else:
        # zero-weight points would never merge sensibly: give them a tiny mass
        ww = np.where(w > 0, w, w[w > 0].min() * 1e-6)
        labels = _weighted_ward(x, int(n_clusters), ww)
    return canonical_labels(np.asarray(labels, dtype=np.int64), w)
