"""The supervised bigram filter: a world's ceiling for bigram evidence.

A reference, not a method: it is given the true statistics of the world,
counted from a labelled training walk (the training walk's true ``context``
in :meth:`CeilingPeer.fit`), and run forward (causally) on the test walk.
Its accuracy on the informed steps is the best a filter over the
observations' bigrams can do: the *ceiling* of the world. The suite reports
it beside every method and never counts it as a default
(:data:`~context_discovery.reproduction.suite.REFERENCE_METHODS`).

The model is a hidden Markov model over the states ``0 .. K - 1`` (the
contexts) and, when the training walk has steps of no context (``-1``:
corridors, hallways, doors), one more state ``K``, *outside any room*. Its
tables, counted with ``numpy.bincount`` and smoothed by adding
:data:`SMOOTHING` to every count:

* the state switching matrix ``A[i, j] = P(z_t = j | z_{t-1} = i)``;
* the per-state bigram tables ``E[j, a, b] = P(x_t = b | x_{t-1} = a, z_t = j)``;
* for the first step of an episode, the state frequencies and the per-state
  symbol frequencies ``P(x_0 | z_0)``.

The step into ``x_t`` is the matrix ``M_t[i, j] = A[i, j] E[j, x_{t-1}, x_t]``
(one block per symbol pair), run by
:func:`~context_discovery.reproduction.baselines.filtering.forward_filter` on all
episodes at once.

The outside state is not a context. The label of a step is the most probable
*real* context under the filter (the outside state left out of the argmax):
the suite scores the informed steps, all of which are in a context, and
there the real context of highest filtered probability is the Bayes choice.
A label -1 would be left out of the accuracy by
:func:`~context_discovery.learning.metrics.context_accuracy` rather than
counted wrong, which would flatter the ceiling.
"""

from __future__ import annotations

import numpy as np

from ...errors import InvalidParameterError
from ...memory import check_memory
from ...validation import check_float, check_int
from .filtering import (
    as_rows,
    check_context,
    check_episodes,
    check_fitted,
    check_transitions,
    encode,
    forward_filter,
    predictive_log_likelihood,
    with_identity,
)

__all__ = ["CeilingPeer", "SMOOTHING"]

#: Added to every count of the tables (add-alpha smoothing). Light: an
#: observed bigram has a count of 1 at least, so a bigram never seen in a
#: state keeps at most 1% of the weight of one seen once, and with the
#: counts of a 10M-step walk (thousands per row) the tables are the counted
#: frequencies to four digits or more. Not zero: a bigram of the test walk
#: that the training walk never showed in any state (a noisy sensor, a rare
#: arrangement of furniture) must not stop the filter, and a switch never
#: seen directly (a y-room to an s-room without the corridor) keeps a tiny
#: probability instead of none.
SMOOTHING = 0.01

#: Bytes per (state, symbol, symbol) entry: the counts, the bigram table and
#: the filter's blocks (the blocks hold ``n_states`` entries per entry).
_BYTES_PER_ENTRY = 8 * 3


class CeilingPeer:
    """The supervised bigram filter (labels used: a reference, not a method).

    Parameters
    ----------
    n_contexts : int, default 2
        The true number of contexts; the training labels are in
        ``[-1, n_contexts)``.
    smoothing : float, default 0.01
        Added to every count (:data:`~context_discovery.reproduction.baselines.ceiling.SMOOTHING`).

    Attributes
    ----------
    vocabulary_ : ndarray of int64, shape (V,)
        The training symbols, sorted; any other symbol is the reserved
        symbol ``V`` (counted nowhere: it gets the smoothing only).
    n_states_ : int
        ``S``: ``n_contexts``, plus one for the outside state when the
        training walk has steps of no context.
    transmat_ : ndarray of float64, shape (S, S)
    bigrams_ : ndarray of float64, shape (S, V + 1, V + 1)
        ``P(x_t | x_{t-1}, z_t)``.
    startprob_ : ndarray of float64, shape (S,)
    unigrams_ : ndarray of float64, shape (S, V + 1)
        ``P(x_0 | z_0)``.
    n_contexts_ : int
    """

    def __init__(self, n_contexts: int = 2, smoothing: float = SMOOTHING) -> None:
        self.n_contexts = check_int("n_contexts", n_contexts, 1, 127)
        self.smoothing = check_float("smoothing", smoothing, 0.0)
        if self.smoothing == 0.0:
            raise InvalidParameterError("smoothing must be > 0 (an unseen bigram would stop "
                                        "the filter), got 0.0")

    def fit(self, episodes: object, context: object = None) -> CeilingPeer:
        """Count the tables on a labelled walk.

        Parameters
        ----------
        episodes : list of ndarray of int, shape (n_i,), or ndarray
        context : ndarray of int, shape (n,)
            The true context of each step (-1: outside any context).

        Raises
        ------
        InvalidParameterError
            Without ``context`` (the ceiling is supervised).
        CapacityError
            When the tables of the training vocabulary do not fit in memory.
        """
        if context is None:
            raise InvalidParameterError("context is needed: the ceiling is counted from the "
                                        "training walk's true contexts, got None")
        seq, starts = check_episodes(episodes)
        check_transitions(starts)
        truth = check_context(context, seq.size, self.n_contexts)
        k = self.n_contexts
        n_states = k + int((truth < 0).any())
        state = np.where(truth >= 0, truth, k)
        self.vocabulary_ = np.unique(seq)
        size = self.vocabulary_.size + 1
        check_memory("episodes", int(self.vocabulary_.size),
                     n_states * n_states * size * size * _BYTES_PER_ENTRY,
                     f"{_BYTES_PER_ENTRY} bytes per state pair and symbol pair of the "
                     "training vocabulary")
        codes = encode(seq, self.vocabulary_)
        step = ~starts[1:]  # steps with a predecessor in their episode
        before, after = state[:-1][step], state[1:][step]
        a = self.smoothing
        self.transmat_ = _normalised(np.bincount(before * n_states + after,
                                                 minlength=n_states * n_states)
                                     .reshape(n_states, n_states) + a)
        pairs = (after * size + codes[:-1][step]) * size + codes[1:][step]
        self.bigrams_ = _normalised(np.bincount(pairs, minlength=n_states * size * size)
                                    .reshape(n_states, size, size) + a)
        self.startprob_ = _normalised(np.bincount(state, minlength=n_states) + a)
        self.unigrams_ = _normalised(np.bincount(state * size + codes,
                                                 minlength=n_states * size)
                                     .reshape(n_states, size) + a)
        self.n_states_ = n_states
        self.n_contexts_ = k
        return self

    def labels_and_log_likelihood(self, episodes: object) -> tuple[np.ndarray, float]:
        """:meth:`transform` and :meth:`log_likelihood` of the same walk from
        one run of the filter (the slow part: about 10 microseconds a step
        on one long episode), as the suite scores them."""
        check_fitted(self, "bigrams_")
        seq, starts = check_episodes(episodes)
        codes = encode(seq, self.vocabulary_)
        size = self.vocabulary_.size + 1
        pair = np.r_[0, codes[:-1] * size + codes[1:]]  # the block into each step
        rows = as_rows(pair, starts, pad=size * size)
        # M[(a, b)][i, j] = A[i, j] E[j, a, b]; the padding pair: the identity
        blocks = with_identity(self.transmat_[None]
                               * self.bigrams_.reshape(self.n_states_, -1).T[:, None, :])
        first = self.startprob_ * self.unigrams_[:, codes[starts]].T
        alphas, norms = forward_filter(first, blocks, rows.codes)
        labels = alphas[:, :, :self.n_contexts_].argmax(axis=2)[rows.valid].astype(np.int64)
        return labels, predictive_log_likelihood(norms, rows.valid)

    def transform(self, episodes: object) -> np.ndarray:
        """The most probable real context of every step under the forward
        filter: int64 of shape (n,), episodes concatenated, in
        ``[0, n_contexts)``; causal."""
        return self.labels_and_log_likelihood(episodes)[0]

    def log_likelihood(self, episodes: object) -> float:
        """Sum of ``log P(x_t | x_0 .. x_{t-1})`` (natural log) over every
        step but the first of each episode."""
        return self.labels_and_log_likelihood(episodes)[1]


def _normalised(counts: np.ndarray) -> np.ndarray:
    """``counts`` divided by their sum over the last axis."""
    out = counts.astype(np.float64)
    return out / out.sum(axis=-1, keepdims=True)
