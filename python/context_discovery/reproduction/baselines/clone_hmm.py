"""The cloned hidden Markov model of George et al. 2021 ("Clone-structured
graph representations enable flexible learning and vicarious evaluation of
cognitive maps", Nature Communications), without actions, as a peer.

Every observation symbol ``x`` has ``n_clones`` hidden states of its own, its
*clones*, which emit ``x`` and nothing else; the model is the transition
matrix ``T`` between all clones (and a uniform initial distribution). Since
the emissions are fixed, the forward variable at step ``t`` lives on the
clones of ``x_t`` only, and the step ``t - 1 -> t`` is the block
``T[clones(x_{t-1}), clones(x_t)]`` of shape ``(n_clones, n_clones)``.
``T`` is learned by Baum-Welch restricted to these blocks (the paper's
Eqs. for the action-free case): the E-step sums the expected transitions
``xi_t(i, j) = alpha_t(i) T(i, j) beta_{t+1}(j) / P(x_{t+1} | x_0..x_t)``
per block, the M-step sets ``T`` to the expected counts plus ``pseudocount``
on every entry, rows normalised (so that no transition, not even one into a
symbol never seen after another, has probability zero).

Contexts. The learned clone graph (the expected transition counts of the
last E-step, symmetrised) is clustered spectrally into ``n_contexts``
groups (:func:`context_discovery.learning.spectral.embed` and
:func:`~context_discovery.learning.spectral.cluster`, weighted by the
expected time in each clone); the label at step ``t`` is the group of the
most probable clone of ``x_t`` under the forward filter (causal).

Speed. Each training episode is cut into pieces of ``chunk_length`` steps,
and forward-backward runs on all pieces at once, one numpy step per time
index; the transition across each cut (one per ``chunk_length`` steps) is
lost to training. Measured on the paper's world with 10 clones and 20
iterations, on this project's shared 2-core machine: 35-43 s for 1M steps,
291 s and 3.4 GB of memory (about ``34 * n_clones`` bytes per step) for 10M;
``fit`` refuses a walk whose training would not fit in the available memory.
"""

from __future__ import annotations

import numpy as np

from ...learning import spectral
from ...memory import check_memory
from ...validation import check_float, check_int, check_seed
from .filtering import (
    as_rows,
    check_episodes,
    check_fitted,
    check_transitions,
    encode,
    forward_filter,
    predictive_log_likelihood,
    with_identity,
)

__all__ = ["CloneHMMPeer"]

#: Training memory per step and clone (the forward and backward variables
#: and their copies sorted by block; 34 measured).
_BYTES_PER_STEP = 36


class CloneHMMPeer:
    """A cloned HMM (no actions) whose clone graph is clustered into contexts.

    The number of contexts is given: the model has no way to find it.

    Parameters
    ----------
    n_clones : int, default 10
        Hidden states per observation symbol.
    n_contexts : int, default 2
        Groups of clones (contexts).
    n_iter : int, default 20
        EM iterations (no early stop).
    pseudocount : float, default 0.01
        Added to every expected transition count in the M-step; > 0.
    chunk_length : int, default 10_000
        Training pieces' length (see the module's docstring).
    random_state : int, default 0
        Seeds the initial ``T`` (uniform random rows) and the clustering.

    Attributes
    ----------
    vocabulary_ : ndarray of int64, shape (V,)
        The training symbols, sorted; any other symbol is the reserved
        symbol ``V`` (its clones are reached by the pseudocount only).
    transitions_ : ndarray of float64, shape (V + 1, n_clones, V + 1, n_clones)
        ``T``, clone ``(x, i)`` to clone ``(y, j)``; rows sum to one.
    counts_ : ndarray of float64, shape (V + 1, n_clones, V + 1, n_clones)
        The expected transition counts of the last E-step.
    groups_ : ndarray of int64, shape ((V + 1) * n_clones,)
        The context of each clone (clone ``(x, i)`` is ``x * n_clones + i``).
    log_likelihoods_ : ndarray of float64, shape (n_iter,)
        The training log-likelihood (natural log, all pieces' steps) at the
        start of each EM iteration.
    n_contexts_ : int
    """

    def __init__(self, n_clones: int = 10, n_contexts: int = 2, n_iter: int = 20,
                 pseudocount: float = 0.01, chunk_length: int = 10_000,
                 random_state: int = 0) -> None:
        self.n_clones = check_int("n_clones", n_clones, 1)
        self.n_contexts = check_int("n_contexts", n_contexts, 1)
        self.n_iter = check_int("n_iter", n_iter, 1)
        self.pseudocount = check_float("pseudocount", pseudocount, 1e-12)
        self.chunk_length = check_int("chunk_length", chunk_length, 2)
        self.random_state = check_seed(random_state, "random_state")

    def fit(self, episodes: object, context: object = None) -> CloneHMMPeer:
        """Learn ``T`` by EM and group the clones.

        Parameters
        ----------
        episodes : list of ndarray of int, shape (n_i,), or ndarray
        context : ignored
            Accepted so that every peer is fitted alike.
        """
        seq, starts = check_episodes(episodes)
        check_transitions(starts)
        self.vocabulary_ = np.unique(seq)
        n_symbols = self.vocabulary_.size + 1
        c = self.n_clones
        n_states = n_symbols * c
        check_memory("n_clones", c, 24 * n_states**2 + _BYTES_PER_STEP * c * seq.size,
                     f"24 bytes per pair of the {n_states} clones and "
                     f"{_BYTES_PER_STEP * c} bytes per step")
        rows = as_rows(encode(seq, self.vocabulary_), starts, pad=0,
                       row_length=self.chunk_length)
        pairs, ids = _pair_ids(rows.codes, rows.valid, n_symbols)
        rng = np.random.default_rng(self.random_state)
        t = rng.random((n_states, n_states))
        t /= t.sum(axis=1, keepdims=True)
        first = np.full((rows.codes.shape[0], c), 1.0 / n_states)
        order = _by_block(ids)
        lls = []
        for _ in range(self.n_iter):
            t4 = t.reshape(n_symbols, c, n_symbols, c)
            blocks = with_identity(t4[pairs[:, 0], :, pairs[:, 1], :])
            block_counts, ll = _expected_counts(first, blocks, ids, order, rows.valid)
            lls.append(ll)
            counts = np.zeros_like(t4)
            counts[pairs[:, 0], :, pairs[:, 1], :] = block_counts
            t = counts.reshape(t.shape) + self.pseudocount
            t /= t.sum(axis=1, keepdims=True)
        self.transitions_ = t.reshape(n_symbols, c, n_symbols, c)
        self.counts_ = counts
        self.log_likelihoods_ = np.array(lls)
        self.groups_ = self._groups(counts.reshape(t.shape))
        self.n_contexts_ = self.n_contexts
        return self

    def _groups(self, counts: np.ndarray) -> np.ndarray:
        """Spectral clusters of the clone graph, weighted by time in a clone."""
        embedding = spectral.embed(counts, self.n_contexts, random_state=self.random_state)
        weights = counts.sum(axis=0) + counts.sum(axis=1)
        return spectral.cluster(embedding, self.n_contexts, weights=weights,
                                random_state=self.random_state)

    def _filter(self, episodes: object) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]:
        """Codes, forward variables, normalisers and valid mask, one row per
        episode."""
        check_fitted(self, "groups_")
        seq, starts = check_episodes(episodes)
        n_symbols = self.vocabulary_.size + 1
        rows = as_rows(encode(seq, self.vocabulary_), starts, pad=0)
        pairs, ids = _pair_ids(rows.codes, rows.valid, n_symbols)
        blocks = with_identity(self.transitions_[pairs[:, 0], :, pairs[:, 1], :])
        first = np.full((rows.codes.shape[0], self.n_clones), 1.0 / (n_symbols * self.n_clones))
        alphas, norms = forward_filter(first, blocks, ids)
        return rows.codes, alphas, norms, rows.valid

    def transform(self, episodes: object) -> np.ndarray:
        """The context of every step: int64 of shape (n,), episodes
        concatenated, in ``[0, n_contexts)``; causal (forward filter)."""
        return self.labels_and_log_likelihood(episodes)[0]

    def labels_and_log_likelihood(self, episodes: object) -> tuple[np.ndarray, float]:
        """:meth:`transform` and :meth:`log_likelihood` of the same walk from
        one run of the forward filter."""
        codes, alphas, norms, valid = self._filter(episodes)
        clone = codes * self.n_clones + alphas.argmax(axis=2)
        return self.groups_[clone[valid]], predictive_log_likelihood(norms, valid)

    def log_likelihood(self, episodes: object) -> float:
        """Sum of ``log P(x_t | x_0 .. x_{t-1})`` (natural log) over every
        step but the first of each episode."""
        _, _, norms, valid = self._filter(episodes)
        return predictive_log_likelihood(norms, valid)


def _pair_ids(codes: np.ndarray, valid: np.ndarray,
              n_symbols: int) -> tuple[np.ndarray, np.ndarray]:
    """The distinct symbol pairs ``(x_{t-1}, x_t)`` of the rows (int64,
    shape (P, 2)) and each step's pair index (int64, shape (B, L); P at
    column 0 and at padding: the identity block)."""
    keys = codes[:, :-1] * n_symbols + codes[:, 1:]
    real = valid[:, 1:]
    distinct, inverse = np.unique(keys[real], return_inverse=True)
    ids = np.full(codes.shape, distinct.size, dtype=np.int64)
    ids[:, 1:][real] = inverse
    return np.stack([distinct // n_symbols, distinct % n_symbols], axis=1), ids


def _expected_counts(first: np.ndarray, blocks: np.ndarray, ids: np.ndarray,
                     order: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, float]:
    """E-step: the expected clone transitions summed per block (float64,
    shape (P, C, C); the padding's left out) and the log-likelihood of the
    rows (natural log, every real step). ``order`` sorts the steps ``t >= 1``
    of the rows (row-major) by block (:func:`_by_block`)."""
    alphas, norms = forward_filter(first, blocks, ids)
    # weights[:, t] = beta_t / P(x_t | past): xi_{t-1,t} = alpha_{t-1} (x) weights_t * block
    weights = np.empty_like(alphas)
    beta = np.ones(first.shape)
    for t in range(ids.shape[1] - 1, 0, -1):
        weight = beta / norms[:, t, None]
        weights[:, t] = weight
        beta = np.matmul(blocks[ids[:, t]], weight[:, :, None])[:, :, 0]
    c = first.shape[1]
    before = alphas[:, :-1].reshape(-1, c)[order]
    after = weights[:, 1:].reshape(-1, c)[order]
    bounds = np.searchsorted(ids[:, 1:].ravel()[order], np.arange(blocks.shape[0] + 1))
    outer = np.zeros((blocks.shape[0] - 1, c, c))
    for p in range(outer.shape[0]):
        seg = slice(bounds[p], bounds[p + 1])
        outer[p] = before[seg].T.astype(np.float64) @ after[seg].astype(np.float64)
    return outer * blocks[:-1], float(np.log(norms[valid]).sum())


def _by_block(ids: np.ndarray) -> np.ndarray:
    """The steps ``t >= 1`` of the rows (row-major) sorted by block: int64
    of shape (B * (L - 1),)."""
    return np.argsort(ids[:, 1:].ravel(), kind="stable")
