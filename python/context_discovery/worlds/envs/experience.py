"""Experience from any discrete-observation environment, to fit a model on,
and the fitted model's tracked context given back to a policy
(:class:`ContextObservation`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ...errors import InvalidParameterError, InvalidTypeError
from ...learning.hierarchy import HierarchicalTransitionModel
from ...validation import check_bool, check_int, check_int_tuple, check_seed

__all__ = ["ContextObservation", "collect_observations", "fit_on_env", "valid_move_policy"]

# a policy: (observation, info) -> action
Policy = Callable[[Any, dict[str, Any]], Any]


def valid_move_policy(rng: np.random.Generator, action_space: spaces.Space) -> Policy:
    """The paper's exploration policy: uniformly one of the valid moves given
    by ``info["action_mask"]``; without a mask, a uniform sample of
    ``action_space`` (drawn from ``rng``)."""

    def policy(observation: Any, info: dict[str, Any]) -> Any:
        mask = info.get("action_mask")
        if mask is not None:
            valid = np.flatnonzero(np.asarray(mask))
            if valid.size:
                return int(valid[rng.integers(valid.size)])
        if isinstance(action_space, spaces.Discrete):
            return int(action_space.start + rng.integers(action_space.n))
        return action_space.sample()

    return policy


def _encoder(space: spaces.Space) -> Callable[[Any], int]:
    """Map an observation of a discrete space to one non-negative integer."""
    if isinstance(space, spaces.Discrete):
        start = int(space.start)
        return lambda obs: int(obs) - start
    if isinstance(space, spaces.MultiBinary):
        n = int(np.prod(space.shape))
        if n > 62:
            raise InvalidParameterError(
                f"MultiBinary({space.shape}) has too many bits to encode ({n} > 62)"
            )
        weights = 1 << np.arange(n, dtype=np.int64)
        return lambda obs: int(np.asarray(obs, dtype=np.int64).ravel() @ weights)
    if isinstance(space, spaces.MultiDiscrete):
        nvec = np.asarray(space.nvec, dtype=np.int64).ravel()
        offsets = np.asarray(getattr(space, "start", np.zeros_like(nvec)), dtype=np.int64).ravel()
        if float(np.prod(nvec.astype(np.float64))) >= 2**62:
            raise InvalidParameterError(
                f"MultiDiscrete({space.nvec}) has too many values to encode"
            )
        return lambda obs: int(
            np.ravel_multi_index(tuple(np.asarray(obs, dtype=np.int64).ravel() - offsets),
                                 tuple(nvec))
        )
    raise InvalidTypeError(
        f"observations must be discrete (Discrete, MultiBinary or MultiDiscrete), got "
        f"{type(space).__name__}; discretise them first, e.g. with a wrapper"
    )


def collect_observations(
    env: gym.Env,
    n_steps: int,
    policy: Policy | None = None,
    seed: int = 0,
    *,
    return_infos: bool = False,
) -> list[np.ndarray] | tuple[list[np.ndarray], list[dict[str, np.ndarray]]]:
    """Run a policy in an environment and record its observations, one array
    per episode, ready for :meth:`HierarchicalTransitionModel.fit`.

    Parameters
    ----------
    env : gymnasium.Env
        Any environment whose observation space is ``Discrete``,
        ``MultiBinary`` or ``MultiDiscrete`` (the last two are encoded into
        one integer per observation: binary digits, or a mixed-radix index).
    n_steps : int
        Observations to record in all (the first observation of each episode,
        from ``reset``, counts as one).
    policy : callable(observation, info) -> action, optional
        Default: :func:`valid_move_policy` (uniform over the valid moves when
        ``info`` has an ``action_mask``, uniform over the action space
        otherwise), seeded by ``seed``.
    seed : int, default 0
        Seeds the first ``reset`` (later episodes continue the environment's
        generator) and the default policy.
    return_infos : bool, default False
        Also return, per episode, the ``info`` entries that are numbers or
        small arrays (for this package's environments: ``position``,
        ``context``, ``room_id``), stacked into arrays aligned with the
        observations.

    Returns
    -------
    episodes : list of ndarray of int64
        Observations of each episode, in order. An episode ends when the
        environment terminates or truncates it, or when ``n_steps`` is reached.
    infos : list of dict of str to ndarray
        Only with ``return_infos``.
    """
    n_steps = check_int("n_steps", n_steps, 1)
    seed = check_seed(seed)
    if policy is not None and not callable(policy):
        raise InvalidTypeError(f"policy must be a callable (observation, info) -> action or "
                               f"None, got {type(policy).__name__}")
    return_infos = check_bool("return_infos", return_infos)
    encode = _encoder(env.observation_space)
    if policy is None:
        policy = valid_move_policy(np.random.default_rng(seed), env.action_space)
    env.action_space.seed(seed)
    episodes: list[np.ndarray] = []
    infos: list[dict[str, np.ndarray]] = []
    current: list[int] = []
    current_info: list[dict[str, Any]] = []

    def record(obs: Any, info: dict[str, Any]) -> None:
        current.append(encode(obs))
        if return_infos:
            current_info.append(info)

    def close_episode() -> None:
        episodes.append(np.asarray(current, dtype=np.int64))
        if return_infos:
            infos.append(_stack_infos(current_info))
        current.clear()
        current_info.clear()

    obs, info = env.reset(seed=seed)
    record(obs, info)
    total = 1
    while total < n_steps:
        obs, _reward, terminated, truncated, info = env.step(policy(obs, info))
        record(obs, info)
        total += 1
        if (terminated or truncated) and total < n_steps:
            close_episode()
            obs, info = env.reset()
            record(obs, info)
            total += 1
    close_episode()
    if return_infos:
        return episodes, infos
    return episodes


def _stack_infos(items: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    if not items:
        return out
    for key in items[0]:
        if key == "action_mask":
            continue
        try:
            arr = np.asarray([it[key] for it in items])
        except (KeyError, ValueError):
            continue
        if arr.dtype != object:
            out[key] = arr
    return out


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
        self._encode = _encoder(env.observation_space)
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
