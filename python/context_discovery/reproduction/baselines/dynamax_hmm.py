"""dynamax's ``CategoricalHMM`` with a sticky transition prior as a peer (the
optional extra ``dynamax``: ``pip install "context-discovery[dynamax]"``).

dynamax fits the model by EM with a Dirichlet prior on each row of the
transition matrix whose self-transition gets ``stickiness`` extra
pseudo-counts (``transition_matrix_stickiness``): the MAP estimate favours
states that persist, as contexts do. The number of contexts is given, one
state each. The labels come from the same causal forward filter as the
hmmlearn peer
(:class:`~context_discovery.reproduction.baselines.categorical_hmm.CategoricalHMMPeer`);
dynamax's own posteriors are smoothed over the whole walk. dynamax fits episodes of one length in a
batch only, so the episodes are fitted as one sequence (the few transitions
across their boundaries counted); the filter restarts at every episode.
"""

from __future__ import annotations

import importlib
from types import ModuleType

import numpy as np

from ...errors import InvalidParameterError
from ...validation import check_float
from .categorical_hmm import CategoricalHMMPeer
from .filtering import check_episodes, encode

__all__ = ["DynamaxHMMPeer", "DYNAMAX_MISSING", "STICKINESS", "dynamax_hmm"]

#: What to do when dynamax is not installed (the end of the error message).
DYNAMAX_MISSING = ('dynamax is not installed (the optional extra dynamax): pip install '
                   '"context-discovery[dynamax]" (in a clone: pip install ".[dynamax]")')

#: dynamax's default ``emission_prior_concentration`` (the one-state model's prior).
EMISSION_CONCENTRATION = 1.1

#: The self-transition pseudo-counts of each state's transition prior: worth
#: ten thousand steps of staying, 1% of the peers' 1M-step training walks
#: (dynamax's default, 0, is no stickiness at all).
STICKINESS = 1e4


def dynamax_hmm(what: str = "DynamaxHMMPeer") -> ModuleType:
    """``dynamax.hidden_markov_model``, the optional extra ``dynamax``.

    Raises
    ------
    InvalidParameterError
        When dynamax cannot be imported: one line naming ``what`` and the
        extra to install.
    """
    try:
        return importlib.import_module("dynamax.hidden_markov_model")
    except ImportError:
        raise InvalidParameterError(f"{what}: {DYNAMAX_MISSING}") from None


class DynamaxHMMPeer(CategoricalHMMPeer):
    """A sticky categorical HMM (dynamax), one state per context.

    Parameters
    ----------
    n_contexts : int, default 2
        The number of states (given: the model cannot find it).
    stickiness : float, default 1e4
        ``transition_matrix_stickiness`` of dynamax's prior, at least 0
        (:data:`~context_discovery.reproduction.baselines.dynamax_hmm.STICKINESS`).
    n_iter : int, default 20
        EM iterations.
    random_state : int, default 0
        Seeds dynamax's initial parameters (``jax.random.PRNGKey``).

    Attributes
    ----------
    vocabulary_, startprob_, transmat_, emissionprob_, state_contexts_, n_contexts_
        As for the hmmlearn peer
        (:class:`~context_discovery.reproduction.baselines.categorical_hmm.CategoricalHMMPeer`).
    log_likelihoods_ : ndarray of float64, shape (n_iter,)
        dynamax's log joint probability (the prior included) per iteration.
    """

    def __init__(self, n_contexts: int = 2, stickiness: float = STICKINESS, n_iter: int = 20,
                 random_state: int = 0) -> None:
        super().__init__(n_states=n_contexts, n_contexts=n_contexts, n_iter=n_iter,
                         random_state=random_state)
        self.stickiness = check_float("stickiness", stickiness, 0.0)

    def fit(self, episodes: object, context: object = None) -> DynamaxHMMPeer:
        """Fit by EM (``context`` is ignored: one state per context).

        Raises
        ------
        InvalidParameterError
            When dynamax is not installed.
        """
        hmm = dynamax_hmm()
        import jax.numpy as jnp
        import jax.random as jr

        seq, _ = check_episodes(episodes)
        self.vocabulary_ = np.unique(seq)
        codes = encode(seq, self.vocabulary_)
        self.state_contexts_ = np.arange(self.n_states)
        self.n_contexts_ = self.n_contexts
        if self.n_states == 1:  # dynamax's Dirichlet priors need two states
            return self._one_state(codes)
        model = hmm.CategoricalHMM(num_states=self.n_states, emission_dim=1,
                                   num_classes=int(self.vocabulary_.size),
                                   transition_matrix_stickiness=self.stickiness)
        params, props = model.initialize(jr.PRNGKey(self.random_state))
        params, log_probs = model.fit_em(params, props, jnp.asarray(codes[:, None]),
                                         num_iters=self.n_iter, verbose=False)
        self.startprob_ = np.asarray(params.initial.probs, dtype=np.float64)
        self.transmat_ = np.asarray(params.transitions.transition_matrix, dtype=np.float64)
        self._set_emission(np.asarray(params.emissions.probs, dtype=np.float64)[:, 0, :])
        self.log_likelihoods_ = np.asarray(log_probs, dtype=np.float64)
        return self

    def _one_state(self, codes: np.ndarray) -> DynamaxHMMPeer:
        """One state: its emission is the MAP estimate under dynamax's
        default prior (the counts plus ``EMISSION_CONCENTRATION - 1``)."""
        counts = np.bincount(codes, minlength=self.vocabulary_.size) + (
            EMISSION_CONCENTRATION - 1.0)
        self.startprob_ = np.ones(1)
        self.transmat_ = np.ones((1, 1))
        self._set_emission((counts / counts.sum())[None, :])
        self.log_likelihoods_ = np.zeros(0)
        return self
