"""Flat spectral clustering of the observation transition graph as a peer:
each observation symbol is a node, the symmetrised counts of ``x_t -> x_{t+1}``
its edges (the paper's Fig. 2 baseline), and a step's label is the cluster
of its observation, so the label forgets everything but the present."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...learning import counting, spectral
from ...learning.spectral import Variant
from ...validation import check_choice, check_int, check_seed
from .filtering import check_episodes, check_fitted, check_transitions, encode

__all__ = ["FlatSpectralPeer", "observation_clusters"]


def observation_clusters(counts: sp.csr_array, n_clusters: int, variant: Variant = "njw",
                         random_state: int = 0) -> np.ndarray:
    """Cluster the symbols of a transition graph: ``n_clusters`` spectral
    dimensions (:func:`~context_discovery.learning.spectral.embed`), k-means
    (:func:`~context_discovery.learning.spectral.cluster`) of the symbols that
    occur.

    Parameters
    ----------
    counts : sparse matrix, shape (n_symbols, n_symbols)
        Symbol -> next symbol counts.
    n_clusters : int
    variant : {"njw", "paper"}, default "njw"
    random_state : int, default 0
        Seeds k-means.

    Returns
    -------
    ndarray of int64, shape (n_symbols,)
        The cluster of each symbol, -1 for a symbol without any count.
    """
    present = np.asarray(counts.sum(axis=1)).ravel() + np.asarray(counts.sum(axis=0)).ravel()
    idx = np.flatnonzero(present > 0)
    embedding = spectral.embed(counts, n_clusters, variant=variant)
    labels = np.full(counts.shape[0], -1, dtype=np.int64)
    labels[idx] = spectral.cluster(embedding[idx], n_clusters, method="kmeans",
                                   random_state=random_state)
    return labels


class FlatSpectralPeer:
    """Spectral clusters of the observations, one per context.

    The number of contexts is given: the method has no way to find it.

    Parameters
    ----------
    n_contexts : int, default 2
        Clusters (and spectral dimensions).
    variant : {"njw", "paper"}, default "njw"
        :func:`~context_discovery.learning.spectral.embed`'s variant.
    random_state : int, default 0
        Seeds k-means.

    Attributes
    ----------
    vocabulary_ : ndarray of int64, shape (V,)
        The training symbols, sorted.
    symbol_contexts_ : ndarray of int64, shape (V + 1,)
        The cluster of each training symbol; the last entry, for any symbol
        never seen in training, is cluster 0 (the largest).
    n_contexts_ : int
    """

    def __init__(self, n_contexts: int = 2, variant: str = "njw",
                 random_state: int = 0) -> None:
        self.n_contexts = check_int("n_contexts", n_contexts, 1)
        self.variant = check_choice("variant", variant, ("njw", "paper"))
        self.random_state = check_seed(random_state, "random_state")

    def fit(self, episodes: object, context: object = None) -> FlatSpectralPeer:
        """Cluster the training observations.

        Parameters
        ----------
        episodes : list of ndarray of int, shape (n_i,), or ndarray
        context : ignored
            Accepted so that every peer is fitted alike.
        """
        seq, starts = check_episodes(episodes)
        check_transitions(starts)
        self.vocabulary_ = np.unique(seq)
        codes = encode(seq, self.vocabulary_)
        nodes, pairs = counting.transitions(codes, starts)
        weight = counting.node_occurrences(nodes, pairs.shape[0]).astype(np.float64)
        size = self.vocabulary_.size
        counts = sp.csr_array((weight, (pairs[:, 0], pairs[:, 1])), shape=(size, size))
        labels = observation_clusters(counts, self.n_contexts, self.variant,  # type: ignore[arg-type]
                                      self.random_state)
        # a symbol seen only in one-step episodes has no count: the largest cluster
        self.symbol_contexts_ = np.r_[np.maximum(labels, 0), 0]
        self.n_contexts_ = self.n_contexts
        return self

    def transform(self, episodes: object) -> np.ndarray:
        """The cluster of each step's observation: int64 of shape (n,), in
        ``[0, n_contexts)``."""
        check_fitted(self, "symbol_contexts_")
        seq, _ = check_episodes(episodes)
        return self.symbol_contexts_[encode(seq, self.vocabulary_)]
