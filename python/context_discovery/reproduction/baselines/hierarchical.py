"""The hierarchical transition model as a peer: its ``predict`` (the context
layer's contexts, or the top level's units without one) gives the contexts
(-1 before the first event in an episode)."""

from __future__ import annotations

import numpy as np

from ...learning.hierarchy import HierarchicalTransitionModel
from .filtering import check_fitted, checked_episodes

__all__ = ["HierarchicalPeer"]


class HierarchicalPeer:
    """A :class:`~context_discovery.learning.hierarchy.HierarchicalTransitionModel`
    seen through the peers' interface.

    Parameters
    ----------
    model : HierarchicalTransitionModel
        Unfitted; e.g. ``HierarchicalTransitionModel.paper()`` or the
        defaults. Its schedule fixes the number of top units.

    Attributes
    ----------
    n_contexts_ : int
        The contexts of the model's context layer, or its top level's
        number of units when it has none.
    n_levels_ : int
        The model's levels.
    """

    def __init__(self, model: HierarchicalTransitionModel) -> None:
        self.model = model

    def fit(self, episodes: object, context: object = None) -> HierarchicalPeer:
        """Fit the model.

        Parameters
        ----------
        episodes : list of ndarray of int, shape (n_i,), or ndarray
        context : ignored
            Accepted so that every peer is fitted alike.
        """
        # checked once: the model takes the checked episodes as they are
        self.model.fit(checked_episodes(episodes))
        found = self.model.n_contexts_  # None without a context layer
        self.n_contexts_ = int(self.model.levels_[-1].n_units if found is None else found)
        self.n_levels_ = int(self.model.n_levels_)
        return self

    def transform(self, episodes: object) -> np.ndarray:
        """The model's ``predict`` (the context layer's contexts, or the top
        level's units without one) at every step: int64 of shape (n), in
        ``[-1, n_contexts_)``; causal."""
        check_fitted(self, "n_contexts_")
        return np.asarray(self.model.predict(checked_episodes(episodes)), dtype=np.int64)

    def log_likelihood(self, episodes: object) -> float:
        """Sum of ``log P(x_t | x_0 .. x_{t-1})`` (natural log, the model's
        prediction from ``x_{t-1}`` and its ``predict`` at ``t - 1``: the
        context, or the top unit) over every step but the first of each
        episode."""
        check_fitted(self, "n_contexts_")
        return float(self.model.log_likelihood(checked_episodes(episodes)).sum())
