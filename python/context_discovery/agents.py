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

from .errors import InvalidParameterError, InvalidTypeError
from .learning.hierarchy import HierarchicalTransitionModel
from .validation import check_bool, check_int_tuple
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

    The observation becomes ``{"observation": obs, "context": values}``, a
    ``Dict`` space whose ``"context"`` is ``MultiDiscrete([n + 1, ...])``:
    the units of the chosen ``levels`` (as ``transform`` gives them), then,
    with ``predict``, the model's ``predict`` (the context; the top level's
    unit for a model without a context layer), each plus one, 0 while it has
    none yet in the episode (a -1 in ``transform`` or ``predict``); ``n`` is
    the level's number of units, or the model's ``n_contexts_``.
    Observations are encoded into the model's symbols as
    :func:`collect_observations` encodes them, each ``reset`` starts a new
    episode of the tracker, so the values at each step are exactly
    ``model.transform(episodes)`` and ``model.predict(episodes)`` of the
    episodes seen so far.

    Parameters
    ----------
    env : gymnasium.Env
        An environment with a ``Discrete``, ``MultiBinary`` or
        ``MultiDiscrete`` observation space (that the model was fitted on).
    model : HierarchicalTransitionModel
        A fitted model.
    levels : sequence of int, default ()
        The levels whose units to add, in this order (``0 .. n_levels_ -
        1``; negative values count from the top: -1 is the top level).
    predict : bool, default True
        Add the model's ``predict`` last.

    Raises
    ------
    InvalidParameterError
        For a level out of range, or nothing to add (no level and
        ``predict=False``).
    """

    def __init__(self, env: gym.Env, model: HierarchicalTransitionModel,
                 levels: Sequence[int] = (), predict: bool = True) -> None:
        if not isinstance(model, HierarchicalTransitionModel):
            raise InvalidTypeError(f"model must be a HierarchicalTransitionModel, got "
                                   f"{type(model).__name__}")
        tracker = model.tracker()  # NotFittedError for a model not fitted
        n = model.n_levels_
        rows = [row % n for row in check_int_tuple("levels", levels, low=-n, high=n - 1,
                                                   min_len=0)]
        predict = check_bool("predict", predict)
        if not rows and not predict:
            raise InvalidParameterError("ContextObservation has nothing to add: give levels or "
                                        "predict=True")
        super().__init__(env)
        self._encode = encoder(env.observation_space)
        self._tracker = tracker
        self._levels = np.array(rows, dtype=np.intp)
        # predict: the context layer's context, or the top level's unit
        self._predict = predict
        self._context = model.context_layer_ is not None
        n_units = [model.levels_[row].n_units + 1 for row in rows]
        if self._predict:
            n_units.append((int(model.n_contexts_) if self._context    # type: ignore[arg-type]
                            else model.levels_[-1].n_units) + 1)
        self.observation_space = spaces.Dict({
            "observation": env.observation_space,
            "context": spaces.MultiDiscrete(n_units, dtype=np.int64),
        })

    def _with_context(self, obs: Any) -> dict[str, Any]:
        units = self._tracker.update(self._encode(obs))
        values = units[self._levels].astype(np.int64)
        if self._predict:
            last = self._tracker.context if self._context else int(units[-1])
            values = np.append(values, last)
        return {"observation": obs, "context": values + 1}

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
