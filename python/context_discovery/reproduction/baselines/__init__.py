"""The baselines (the peers) of the hierarchical transition model, side by side on the world
suite (``context_discovery.worlds.suite``): each is a small estimator with
``fit(episodes, context=None)`` and a causal ``transform(episodes)`` (the
label at step ``t`` depends on the steps ``0 .. t`` of its episode only),
most with ``log_likelihood(episodes)``.

* :class:`.CategoricalHMMPeer`: hmmlearn's ``CategoricalHMM`` (the optional
  extra ``peers``), one state per context or more states mapped to contexts
  by majority on the training walk (which uses its true contexts);
  :class:`.BICCategoricalHMMPeer` the same with its number of states chosen
  by hmmlearn's own ``bic()`` (no label used);
* :class:`.DynamaxHMMPeer`: dynamax's ``CategoricalHMM`` with a sticky
  transition prior (the optional extra ``dynamax``; ``reproduce peers
  --methods ...,dynamax``), one state per context;
* :class:`.CloneHMMPeer`: the cloned HMM of George et al. 2021 without
  actions, its clone graph clustered spectrally into contexts;
* :class:`.FlatSpectralPeer`: spectral clusters of the observations;
* :class:`.HierarchicalPeer`: the paper's settings and the defaults of
  :class:`~context_discovery.learning.hierarchy.HierarchicalTransitionModel`.

Every peer but the defaults and ``hmm-bic`` is given the true number of
contexts: none of the others can find it from the data. :data:`PEERS` builds each by name from that
number.

``log_likelihood`` is the total natural-log probability of each symbol given
the past of its episode, over every step but the first of each episode, so
bits per predicted step are ``-ll / ln 2 / (n - n_episodes)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from ...learning.hierarchy import HierarchicalTransitionModel
from .categorical_hmm import (
    UNSEEN_PROBABILITY,
    BICCategoricalHMMPeer,
    CategoricalHMMPeer,
    hmmlearn_hmm,
)
from .ceiling import CeilingPeer
from .clone_hmm import CloneHMMPeer
from .dynamax_hmm import DynamaxHMMPeer, dynamax_hmm
from .flat import FlatSpectralPeer, observation_clusters
from .hierarchical import HierarchicalPeer

__all__ = [
    "PEERS",
    "NEEDS_HMMLEARN",
    "NEEDS_DYNAMAX",
    "check_dependencies",
    "Peer",
    "PredictivePeer",
    "CategoricalHMMPeer",
    "BICCategoricalHMMPeer",
    "CeilingPeer",
    "CloneHMMPeer",
    "DynamaxHMMPeer",
    "FlatSpectralPeer",
    "HierarchicalPeer",
    "UNSEEN_PROBABILITY",
    "observation_clusters",
]


class Peer(Protocol):
    """What the suite runner needs of a method."""

    n_contexts_: int

    def fit(self, episodes: object, context: object = None) -> Peer: ...

    def transform(self, episodes: object) -> np.ndarray: ...


class PredictivePeer(Peer, Protocol):
    """A peer that also predicts the next symbol."""

    def log_likelihood(self, episodes: object) -> float: ...


#: Name -> a new unfitted peer, from the true number of contexts (ignored by
#: ``"defaults"``, whose schedule fixes its top level). ``"hmm-4x"`` and ``"ceiling"``
#: (the supervised bigram filter, a reference) need the training walk's
#: contexts in ``fit``.
PEERS: dict[str, Callable[[int], Peer]] = {
    "hmm": lambda k: CategoricalHMMPeer(n_states=k, n_contexts=k),
    "hmm-4x": lambda k: CategoricalHMMPeer(n_states=4 * k, n_contexts=k),
    "hmm-bic": lambda k: BICCategoricalHMMPeer(max_states=6),
    "dynamax": lambda k: DynamaxHMMPeer(n_contexts=k),
    "chmm": lambda k: CloneHMMPeer(n_clones=10, n_contexts=k),
    "flat-spectral": lambda k: FlatSpectralPeer(n_contexts=k),
    "paper": lambda k: HierarchicalPeer(HierarchicalTransitionModel.paper()),
    "defaults": lambda k: HierarchicalPeer(HierarchicalTransitionModel()),
    "ceiling": lambda k: CeilingPeer(n_contexts=k),
}

#: The methods of :data:`PEERS` that need hmmlearn (the extra ``peers``).
NEEDS_HMMLEARN: tuple[str, ...] = ("hmm", "hmm-4x", "hmm-bic")
#: The methods of :data:`PEERS` that need dynamax (the extra ``dynamax``; not
#: among ``reproduce peers``' default methods).
NEEDS_DYNAMAX: tuple[str, ...] = ("dynamax",)


def check_dependencies(methods: Sequence[str], what: str = "the method") -> None:
    """Raise :class:`~context_discovery.errors.InvalidParameterError` when a
    method of ``methods`` needs an optional dependency that is not
    installed, before any run starts (so nothing is half done).

    ``what`` says in the message where the methods come from (``"--methods"``,
    ``"reproduce peers, default methods"``).
    """
    needing = [m for m in methods if m in NEEDS_HMMLEARN]
    if needing:
        hmmlearn_hmm(f"{what} {', '.join(repr(m) for m in needing)}")
    needing = [m for m in methods if m in NEEDS_DYNAMAX]
    if needing:
        dynamax_hmm(f"{what} {', '.join(repr(m) for m in needing)}")
