"""Experience from any discrete-observation environment, to fit a model on:
observations encoded into integer symbols, one episode per ``reset``. (The
fitted model's context given back to a policy is
:class:`context_discovery.agents.ContextObservation`.)"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ...errors import InvalidParameterError, InvalidTypeError
from ...validation import check_bool, check_int, check_seed

__all__ = ["collect_observations", "encoder", "valid_move_policy"]

#: A policy: ``(observation, info) -> action``.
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


def encoder(space: spaces.Space) -> Callable[[Any], int]:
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
    encode = encoder(env.observation_space)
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
