"""hmmlearn's ``CategoricalHMM`` as a peer (the optional extra ``peers``:
``pip install context-discovery[peers]``).

hmmlearn fits the model (Baum-Welch); the labels come from a forward filter
written here (:func:`.filtering.forward_filter`, all episodes at once), since
hmmlearn's own posteriors are smoothed over the whole sequence, not causal.
"""

from __future__ import annotations

import importlib
from types import ModuleType

import numpy as np

from ...errors import InvalidParameterError
from ...validation import check_int, check_seed
from .filtering import (
    as_rows,
    check_context,
    check_episodes,
    check_fitted,
    encode,
    forward_filter,
    predictive_log_likelihood,
    with_identity,
)

__all__ = ["CategoricalHMMPeer", "BICCategoricalHMMPeer", "UNSEEN_PROBABILITY",
           "HMMLEARN_MISSING", "hmmlearn_hmm"]

#: What to do when hmmlearn is not installed (the end of the error message).
HMMLEARN_MISSING = ('hmmlearn is not installed (the optional extra peers): pip install '
                    '"context-discovery[peers]" (in a clone: pip install ".[peers]")')

#: The probability with which every state emits the reserved symbol (any
#: symbol never seen in training), the emission rows renormalised: such a
#: symbol neither stops the filter nor makes the log-likelihood infinite.
UNSEEN_PROBABILITY = 1e-6


def hmmlearn_hmm(what: str = "CategoricalHMMPeer") -> ModuleType:
    """``hmmlearn.hmm``, the optional extra ``peers``.

    Raises
    ------
    InvalidParameterError
        When hmmlearn cannot be imported: one line naming ``what`` needs it
        and the extra to install (instead of a ModuleNotFoundError traceback).
    """
    try:
        return importlib.import_module("hmmlearn.hmm")
    except ImportError:
        raise InvalidParameterError(f"{what}: {HMMLEARN_MISSING}") from None


class CategoricalHMMPeer:
    """A categorical HMM (hmmlearn) whose states are the contexts.

    With ``n_states == n_contexts`` each state is a context. With more
    states, each state is mapped to the context it spends most training
    steps in (majority over the filtered states of the training walk): this
    uses the training walk's true contexts, which :meth:`fit` then needs (the
    protocol of the comparison, not an unsupervised method). The number of
    contexts is given: the model has no way to find it.

    Parameters
    ----------
    n_states : int, default 2
        Hidden states, at least ``n_contexts``.
    n_contexts : int, default 2
    n_iter : int, default 20
        Baum-Welch iterations at most (hmmlearn's ``tol`` of 0.01 may stop
        it earlier).
    random_state : int, default 0
        Seeds hmmlearn's initial parameters.

    Attributes
    ----------
    vocabulary_ : ndarray of int64, shape (V,)
        The training symbols, sorted; any other symbol is the reserved
        symbol ``V``.
    startprob_ : ndarray of float64, shape (n_states,)
    transmat_ : ndarray of float64, shape (n_states, n_states)
    emissionprob_ : ndarray of float64, shape (n_states, V + 1)
        hmmlearn's, with
        :data:`~context_discovery.reproduction.baselines.categorical_hmm.UNSEEN_PROBABILITY`
        for the reserved symbol.
    state_contexts_ : ndarray of int64, shape (n_states,)
        The context of each state.
    log_likelihoods_ : ndarray of float64, shape (n_iterations,)
        hmmlearn's training log-likelihood per iteration (its ``monitor_``).
    n_contexts_ : int
    """

    def __init__(self, n_states: int = 2, n_contexts: int = 2, n_iter: int = 20,
                 random_state: int = 0) -> None:
        self.n_contexts = check_int("n_contexts", n_contexts, 1)
        self.n_states = check_int("n_states", n_states, self.n_contexts)
        self.n_iter = check_int("n_iter", n_iter, 1)
        self.random_state = check_seed(random_state, "random_state")

    def fit(self, episodes: object, context: object = None) -> CategoricalHMMPeer:
        """Fit the HMM (and, with more states than contexts, map the states).

        Parameters
        ----------
        episodes : list of ndarray of int, shape (n_i,), or ndarray
        context : ndarray of int, shape (n,), optional
            The true context of each training step (-1: none); needed when
            ``n_states > n_contexts``.

        Raises
        ------
        InvalidParameterError
            When the state map needs ``context`` and it is missing, or
            hmmlearn is not installed.
        """
        CategoricalHMM = hmmlearn_hmm().CategoricalHMM  # noqa: N806 (a class)

        seq, starts = check_episodes(episodes)
        mapped = self.n_states > self.n_contexts
        if mapped and context is None:
            raise InvalidParameterError(
                f"context is needed to map n_states={self.n_states} states to "
                f"n_contexts={self.n_contexts} contexts, got None")
        truth = check_context(context, seq.size, self.n_contexts) if mapped else None
        self.vocabulary_ = np.unique(seq)
        codes = encode(seq, self.vocabulary_)
        lengths = np.diff(np.r_[np.flatnonzero(starts), seq.size])
        model = CategoricalHMM(n_components=self.n_states, n_features=self.vocabulary_.size,
                               n_iter=self.n_iter, random_state=self.random_state,
                               implementation="scaling")
        model.fit(codes[:, None], lengths=lengths)
        self.startprob_ = model.startprob_
        self.transmat_ = model.transmat_
        self._set_emission(model.emissionprob_)
        self.log_likelihoods_ = np.array(model.monitor_.history)
        self.state_contexts_ = np.arange(self.n_states)
        if truth is not None:
            self.state_contexts_ = self._majority(self._states(codes, starts)[0], truth)
        self.n_contexts_ = self.n_contexts
        return self

    def _set_emission(self, emission: np.ndarray) -> None:
        """``emissionprob_`` from fitted emissions (n_states, V): the reserved
        symbol's column of :data:`UNSEEN_PROBABILITY` added, rows
        renormalised."""
        emission = np.hstack([emission, np.full((self.n_states, 1), UNSEEN_PROBABILITY)])
        self.emissionprob_ = emission / emission.sum(axis=1, keepdims=True)

    def _majority(self, states: np.ndarray, context: np.ndarray) -> np.ndarray:
        """Each state's most frequent context (the most frequent context
        overall for a state never seen with one)."""
        known = context >= 0
        table = np.zeros((self.n_states, self.n_contexts), dtype=np.int64)
        np.add.at(table, (states[known], context[known]), 1)
        overall = int(table.sum(axis=0).argmax())
        return np.where(table.sum(axis=1) > 0, table.argmax(axis=1), overall)

    def _states(self, codes: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, float]:
        """The most probable state under the forward filter at every step
        (int64, shape (n,)) and the predictive log-likelihood."""
        n_symbols = self.vocabulary_.size + 1
        rows = as_rows(codes, starts, pad=n_symbols)
        # the step into x: A diag(E[:, x]); the padding symbol: the identity
        blocks = with_identity(self.transmat_[None] * self.emissionprob_.T[:, None, :])
        first = self.startprob_ * self.emissionprob_[:, rows.codes[:, 0]].T
        alphas, norms = forward_filter(first, blocks, rows.codes)
        return (alphas.argmax(axis=2)[rows.valid].astype(np.int64),
                predictive_log_likelihood(norms, rows.valid))

    def _checked(self, episodes: object) -> tuple[np.ndarray, np.ndarray]:
        check_fitted(self, "state_contexts_")
        seq, starts = check_episodes(episodes)
        return encode(seq, self.vocabulary_), starts

    def transform(self, episodes: object) -> np.ndarray:
        """The context of every step: int64 of shape (n,), episodes
        concatenated, in ``[0, n_contexts)``; causal (forward filter)."""
        return self.labels_and_log_likelihood(episodes)[0]

    def labels_and_log_likelihood(self, episodes: object) -> tuple[np.ndarray, float]:
        """:meth:`transform` and :meth:`log_likelihood` of the same walk from
        one run of the forward filter."""
        states, log_likelihood = self._states(*self._checked(episodes))
        return self.state_contexts_[states], log_likelihood

    def log_likelihood(self, episodes: object) -> float:
        """Sum of ``log P(x_t | x_0 .. x_{t-1})`` (natural log) over every
        step but the first of each episode."""
        return self._states(*self._checked(episodes))[1]


class BICCategoricalHMMPeer(CategoricalHMMPeer):
    """A categorical HMM (hmmlearn) whose number of states, one state per
    context, is chosen by hmmlearn's own ``bic()`` on the training walk:
    ``1 .. max_states`` states are fitted and the one with the smallest BIC
    kept. No label is used; the number of contexts it reports is the number
    of states chosen.

    Parameters
    ----------
    max_states : int, default 6
        The most states tried.
    n_iter, random_state
        As for :class:`CategoricalHMMPeer`.

    Attributes
    ----------
    bics_ : ndarray of float64, shape (max_states,)
        The BIC of each number of states (lower is better).
    n_contexts_ : int
        The number of states chosen.
    """

    def __init__(self, max_states: int = 6, n_iter: int = 20, random_state: int = 0) -> None:
        self.max_states = check_int("max_states", max_states, 1)
        super().__init__(n_states=1, n_contexts=1, n_iter=n_iter, random_state=random_state)

    def fit(self, episodes: object, context: object = None) -> BICCategoricalHMMPeer:
        """Fit 1 to ``max_states`` states and keep the smallest BIC
        (``context`` is ignored: the choice is unsupervised).

        Raises
        ------
        InvalidParameterError
            When hmmlearn is not installed.
        """
        CategoricalHMM = hmmlearn_hmm("BICCategoricalHMMPeer").CategoricalHMM  # noqa: N806
        seq, starts = check_episodes(episodes)
        codes = encode(seq, np.unique(seq))[:, None]
        lengths = np.diff(np.r_[np.flatnonzero(starts), seq.size])
        bics = []
        for k in range(1, self.max_states + 1):
            model = CategoricalHMM(n_components=k, n_features=int(codes.max()) + 1,
                                   n_iter=self.n_iter, random_state=self.random_state,
                                   implementation="scaling")
            model.fit(codes, lengths=lengths)
            bics.append(float(model.bic(codes, lengths=lengths)))
        self.bics_ = np.asarray(bics)
        best = int(np.argmin(self.bics_)) + 1
        # refit the chosen number as a plain peer (same seed: the same fit)
        self.n_states = self.n_contexts = best
        super().fit(episodes)
        return self
