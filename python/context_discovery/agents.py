"""The fitted model in an agent's loop: experience from a Gymnasium
environment fitted into a model (:func:`fit_on_env`), and the context the
model tracks given back to the policy with each observation
(:class:`ContextObservation`). Needs ``gymnasium`` (``pip install ".[gym]"``).

The fourth part of the package, beside the library (:mod:`context_discovery.learning`),
the worlds (:mod:`context_discovery.worlds`) and the paper's reproduction: it
joins the first two, which know nothing of each other.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .errors import InvalidTypeError
from .learning.hierarchy import HierarchicalTransitionModel
from .validation import check_int_tuple
from .worlds.envs.experience import Policy, collect_observations, encoder

__all__ = ["ContextObservation", "fit_on_env"]


def fit_on_env(
    env: gym.Env,
    n_steps: int,
    model: Any = None,
    policy: Policy | None = None,
    seed: int = 0,
) -> Any:
    """Collect ``n_steps`` observations with :func:`collect_observations` and
    fit a model on them.

    Parameters
    ----------
    env, n_steps, policy, seed
        As for :func:`collect_observations`.
    model : HierarchicalTransitionModel, optional
        The (unfitted) estimator; default ``HierarchicalTransitionModel()``.
        A schedule of fewer levels (e.g. ``n_clusters=(30, 30, 2)``) suits
        short collections.

    Returns
    -------
    The fitted model.
    """
    if model is None:
        model = HierarchicalTransitionModel()
    return model.fit(collect_observations(env, n_steps, policy=policy, seed=seed))


class ContextObservation(gym.Wrapper):
    """Add the context the model tracks to each observation of ``env``.

    The observation becomes ``{"observation": obs, "context": units}``, a
    ``Dict`` space whose ``"context"`` is ``MultiDiscrete([n + 1, ...])``
    over the chosen rows of ``transform``: the row's active unit (or
    context) plus one, 0 while it has none yet in the episode (a -1 in
    ``transform``); ``n`` is the level's number of units, or the model's
    ``n_contexts_`` for the context layer.
    Observations are encoded into the model's symbols as
    :func:`collect_observations` encodes them, each ``reset`` starts a new
    episode of the tracker, so the context at each step is exactly
    ``model.transform(episodes)`` of the episodes seen so far.

    Parameters
    ----------
    env : gymnasium.Env
        An environment with a ``Discrete``, ``MultiBinary`` or
        ``MultiDiscrete`` observation space (that the model was fitted on).
    model : HierarchicalTransitionModel
        A fitted model.
    levels : sequence of int, default (-1,)
        The rows of ``model.transform`` to add, in this order: ``0 ..
        n_levels_ - 1`` the levels and, when the model has a context layer
        (``n_contexts`` not None), ``n_levels_`` the contexts. Negative
        values count from the last row: ``(-1,)`` is the context layer
        alone, or the top level for a model without one.
    """

    def __init__(self, env: gym.Env, model: HierarchicalTransitionModel,
                 levels: Sequence[int] = (-1,)) -> None:
        if not isinstance(model, HierarchicalTransitionModel):
            raise InvalidTypeError(f"model must be a HierarchicalTransitionModel, got "
                                   f"{type(model).__name__}")
        super().__init__(env)
        self._encode = encoder(env.observation_space)
        self._tracker = model.tracker()
        # the tracker's rows are transform's: the levels, then the context layer
        n = model.n_outputs_
        rows = [row % n for row in check_int_tuple("levels", levels, low=-n, high=n - 1)]
        self._levels = np.array(rows, dtype=np.intp)
        n_units = [(model.levels_[row].n_units if row < model.n_levels_
                    else int(model.n_contexts_ or 0)) + 1 for row in rows]
        self.observation_space = spaces.Dict({
            "observation": env.observation_space,
            "context": spaces.MultiDiscrete(n_units, dtype=np.int64),
        })

    def _with_context(self, obs: Any) -> dict[str, Any]:
        units = self._tracker.update(self._encode(obs))
        return {"observation": obs, "context": units[self._levels].astype(np.int64) + 1}

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
        """Reset the environment and start a new episode of the tracker."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._tracker.reset()
        return self._with_context(obs), info

    def step(self, action: Any) -> tuple[dict[str, Any], Any, bool, bool, dict[str, Any]]:
        """Step the environment and the tracker."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._with_context(obs), reward, terminated, truncated, info
