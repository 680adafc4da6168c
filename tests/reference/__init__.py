"""Pure-Python reference implementation of the simulator and of the counting.

Everything the Rust core (``context_discovery._native``) computes, written
again for clarity, with plain Python loops over Python ints: the generator
(:class:`SplitMix64`, :class:`Xoshiro256StarStar`), the random walk in a
:class:`~context_discovery.worlds.GridWorld` (and so :class:`FourRooms`) and in
the :class:`~context_discovery.worlds.RoomsWorld` (room generation included),
both observation models, and the transition counting of
:mod:`context_discovery.counting`.

It follows ``docs/simulation.md`` draw for draw, so that for one seed
:func:`simulate` here and :func:`context_discovery.simulate` give identical
trajectories; the tests check that. numpy is used only to read the inputs and
to build the output arrays, never inside the loops. It is slow (a few
microseconds per step) and meant for cross-checking, not for experiments.
"""

from .counting import (
    lookup_transitions,
    pair_unit_counts,
    run_length,
    transition_counts,
    transitions,
)
from .rng import SplitMix64, Xoshiro256StarStar
from .walk import MOVES, generate_room, neighborhood_code, simulate

__all__ = [
    "MOVES",
    "SplitMix64",
    "Xoshiro256StarStar",
    "neighborhood_code",
    "generate_room",
    "simulate",
    "transitions",
    "lookup_transitions",
    "transition_counts",
    "pair_unit_counts",
    "run_length",
]
