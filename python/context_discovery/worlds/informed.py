"""Informed steps: the steps at which a walk's hidden context can be known
from what was seen so far. One implementation for every world: a step is
informed when it has a context and some step of the same *segment* (a room
visit, a stretch of one Markov chain) up to and including it observed an
observation specific to that context. Scores of context discovery count
these steps (:mod:`context_discovery.learning.metrics` takes the mask)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np

__all__ = ["informed_mask", "informed_steps", "since_first_hit", "specific_from_walk"]


class _Walk(Protocol):
    """What :func:`informed_mask` reads of a trajectory."""

    @property
    def observations(self) -> np.ndarray: ...

    @property
    def context(self) -> np.ndarray: ...

    @property
    def room_ids(self) -> np.ndarray: ...


def since_first_hit(hit: np.ndarray, segment_ids: np.ndarray) -> np.ndarray:
    """Steps at or after the first ``hit`` of their segment (a stretch of
    equal ``segment_ids``): bool, shape (n,)."""
    if hit.size == 0:
        return np.zeros(0, dtype=bool)
    first = np.r_[True, segment_ids[1:] != segment_ids[:-1]]
    hits = np.cumsum(hit)
    before = (hits - hit)[first][np.cumsum(first) - 1]  # hits before each segment
    return hits - before > 0


def informed_steps(observations: np.ndarray, context: np.ndarray, segment_ids: np.ndarray,
                   specific: Mapping[int, np.ndarray] | np.ndarray) -> np.ndarray:
    """Steps with a context at or after the first observation specific to
    that context in their segment.

    Parameters
    ----------
    observations, context, segment_ids : ndarray of int, shape (n,)
        The walk: its observations, the true context of each step (-1: none)
        and the segment of each step.
    specific : mapping of int to array of int, or array of int
        Context -> its specific observations, or one flat array of
        observations specific to some context (any context's then informs).

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    obs = np.asarray(observations, dtype=np.int64)
    ctx = np.asarray(context, dtype=np.int64)
    if obs.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    size = int(obs.max()) + 1
    if isinstance(specific, Mapping):
        table = np.zeros((max([*specific.keys(), -1]) + 2, size), dtype=bool)
        for k, values in specific.items():
            v = np.asarray(values, dtype=np.int64)
            table[k, v[v < size]] = True
        row = np.where(ctx >= 0, np.minimum(ctx, table.shape[0] - 1), table.shape[0] - 1)
        table[-1] = False  # steps without a context never inform
        hit = table[row, obs]
    else:
        flat = np.zeros(size, dtype=bool)
        v = np.asarray(specific, dtype=np.int64)
        flat[v[(v >= 0) & (v < size)]] = True
        hit = flat[obs] & (ctx >= 0)
    return (ctx >= 0) & since_first_hit(hit, np.asarray(segment_ids))


def specific_from_walk(observations: np.ndarray, context: np.ndarray) -> dict[int, np.ndarray]:
    """Context-specific observations as seen in one walk: observations that
    occur at steps of exactly one context. A cheap, walk-dependent
    alternative to a world's own (a rare shared observation seen in only one
    context by chance counts as specific)."""
    obs = np.asarray(observations, dtype=np.int64)
    ctx = np.asarray(context, dtype=np.int64)
    if not (ctx >= 0).any():
        return {}
    n_types = int(ctx.max()) + 1
    sets = [set(np.unique(obs[ctx == k]).tolist()) for k in range(n_types)]
    out = {}
    for k in range(n_types):
        others = set().union(*(sets[j] for j in range(n_types) if j != k))
        out[k] = np.array(sorted(sets[k] - others), dtype=np.int64)
    return out


def informed_mask(trajectory: _Walk,
                  specific: Mapping[int, np.ndarray] | np.ndarray | None = None) -> np.ndarray:
    """The informed steps of a trajectory of a grid world: in-room steps at
    or after the first observation specific to the room's type (or room) in
    the current room visit (a stretch of equal ``room_ids``: the rooms world
    makes a new room, and a new id, each time the robot leaves through the
    door).

    Parameters
    ----------
    trajectory : Trajectory
        Its ``observations``, ``context`` and ``room_ids``.
    specific : mapping of int to array, or array of int, optional
        Context -> its specific observations (for the rooms world
        :meth:`RoomsWorld.type_specific_observations
        <context_discovery.worlds.rooms.RoomsWorld.type_specific_observations>`,
        the source the experiments use), or one flat array. Default:
        :func:`specific_from_walk` of this trajectory.

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    if specific is None:
        specific = specific_from_walk(trajectory.observations, trajectory.context)
    return informed_steps(trajectory.observations, trajectory.context,
                          np.asarray(trajectory.room_ids, dtype=np.int64), specific)
