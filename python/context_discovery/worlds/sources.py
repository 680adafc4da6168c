"""What the suite needs of a world, and the grid worlds as such sources: a
labelled walk with its informed steps (:class:`Source`, :class:`GridSource`),
the noisy sensor (:func:`flip_bits`) and a map of furnished rooms in a row
(:func:`rooms_in_a_row`). Shared by the suite
(:mod:`context_discovery.worlds.suite`) and the world family
(:mod:`context_discovery.worlds.family`)."""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property
from typing import Protocol

import numpy as np

from ..validation import check_float, check_seed
from .grids import GridWorld, neighborhood_codes
from .informed import informed_steps
from .markov import SourceWalk
from .rooms import RoomsWorld
from .simulation import simulate

__all__ = ["GridSource", "Source", "flip_bits", "rooms_in_a_row"]

#: Bits of a ``"neighborhood"`` code that a noisy sensor may flip: the eight
#: neighbours (bit 4, the robot's own free cell, is always 0).
_NEIGHBOUR_BITS = (0, 1, 2, 3, 5, 6, 7, 8)


class Source(Protocol):
    """What the suite needs of a world: labelled walks and a context count."""

    @property
    def n_contexts(self) -> int: ...

    def walk(self, n_steps: int, seed: int = 0) -> SourceWalk: ...


def flip_bits(observations: np.ndarray, p: float, seed: int) -> np.ndarray:
    """``"neighborhood"`` observations seen through a noisy sensor: each of the
    eight neighbour bits flipped independently with probability ``p``.

    Parameters
    ----------
    observations : ndarray of int, shape (n,)
    p : float in [0, 1]
    seed : int
        Seeds the noise (numpy's PCG64), apart from the walk's own seed.

    Returns
    -------
    ndarray of uint16, shape (n,)
    """
    p = check_float("p", p, 0.0, 1.0)
    rng = np.random.default_rng(check_seed(seed))
    noisy = np.asarray(observations).astype(np.uint16)
    for bit in _NEIGHBOUR_BITS:
        flip = np.asarray(rng.random(noisy.shape[0]) < p, dtype=np.uint16)
        noisy ^= flip << bit
    return noisy


class GridSource:
    """A grid world as a suite source.

    Parameters
    ----------
    world : RoomsWorld or GridWorld
        For a :class:`RoomsWorld`, a visit is one generated room (its
        ``room_ids``) and the specific observations are the world's
        :meth:`~RoomsWorld.type_specific_observations`; for a static
        :class:`GridWorld`, a visit is a stretch of steps in one context and
        an observation is specific to a context when no free cell of another
        context shows it.
    noise : float, default 0.0
        Bit-flip probability of the sensor (:func:`flip_bits`); the informed
        steps are those of the noiseless walk.
    """

    def __init__(self, world: RoomsWorld | GridWorld, noise: float = 0.0) -> None:
        self.world = world
        self.noise = check_float("noise", noise, 0.0, 1.0)

    @property
    def n_contexts(self) -> int:
        if isinstance(self.world, RoomsWorld):
            return len(self.world.room_types)
        return int(self.world.contexts.max()) + 1

    @cached_property
    def specific(self) -> dict[int, np.ndarray]:
        """Context -> its specific (noiseless) observations."""
        if isinstance(self.world, RoomsWorld):
            return self.world.type_specific_observations()
        codes = neighborhood_codes(self.world.layout)
        free = ~self.world.layout & (self.world.contexts >= 0)
        seen = [set(np.unique(codes[free & (self.world.contexts == k)]).tolist())
                for k in range(self.n_contexts)]
        return {k: np.array(sorted(own - set().union(*(s for j, s in enumerate(seen) if j != k))),
                            dtype=np.int64) for k, own in enumerate(seen)}

    def walk(self, n_steps: int, seed: int = 0) -> SourceWalk:
        """One random walk of ``n_steps`` (one episode)."""
        trajectory = simulate(self.world, n_steps, seed=seed)
        context = trajectory.context
        if isinstance(self.world, RoomsWorld):
            visits = trajectory.room_ids.astype(np.int64)
        else:
            visits = np.cumsum(np.r_[True, context[1:] != context[:-1]]) - 1
        informed = informed_steps(trajectory.observations, context, visits, self.specific)
        observations = trajectory.observations
        if self.noise > 0:
            # the noise is seeded apart from the walk, by the same seed
            observations = flip_bits(observations, self.noise, seed=seed + 2**32)
        return SourceWalk(episodes=[observations], context=context, segment_ids=visits,
                          informed=informed)



def rooms_in_a_row(furniture: Sequence[Sequence[str]], side: int = 14) -> str:
    """An ASCII map: rooms ``a``, ``b``, ... of ``side`` x ``side`` free cells
    in a row, a door (``.``) in the middle of each wall between two rooms;
    ``furniture[i]`` is a tile (rows of ``#``/``.``) repeated over room i with
    a free margin of one cell."""
    width = len(furniture) * (side + 1) + 1
    rows = [["#"] * width for _ in range(side + 2)]
    for i, tile in enumerate(furniture):
        letter = chr(ord("a") + i)
        left = 1 + i * (side + 1)
        for r in range(side):
            for c in range(side):
                inner = 1 <= r < side - 1 and 1 <= c < side - 1
                mark = tile[(r - 1) % len(tile)][(c - 1) % len(tile[0])] if inner else "."
                rows[1 + r][left + c] = "#" if mark == "#" else letter
        if i:
            rows[1 + side // 2][left - 1] = "."
    return "\n".join("".join(r) for r in rows)
