"""A non-grid source of hidden contexts: Markov chains over a shared
alphabet that take turns, switching rarely.

Each context is a Markov chain of its own over the same ``n_shared`` symbols,
plus ``n_specific`` symbols that only that context emits (rarely: the chain
enters one of them with probability ``specific_rate`` per step). At every
step the source switches, with probability ``switch_rate``, to another
context drawn uniformly; the new chain continues from the current symbol (from
a uniformly drawn shared symbol if the current one belongs to the old
context). A context is known at a step once a symbol specific to it has
occurred in the current segment (:attr:`SourceWalk.informed`).

With one context the source has no hidden context at all (a single Markov
chain), and with ``successors = n_shared`` and ``concentration`` large it
approaches an i.i.d. source.

The walk is drawn as ``n_episodes`` independent episodes advanced side by
side (one numpy step for all episodes at a time), so a 10M-step walk takes a
second; the same seed gives the same walk on every platform (numpy's PCG64).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidParameterError
from ..validation import check_float, check_int, check_seed
from .informed import since_first_hit

__all__ = ["SwitchingMarkovSource", "SourceWalk"]


@dataclass(frozen=True, eq=False)
class SourceWalk:
    """A walk of a :class:`SwitchingMarkovSource`.

    Attributes
    ----------
    episodes : list of ndarray of int64, shape (n_steps_per_episode,)
        The symbols, one array per episode (what ``fit`` takes).
    context : ndarray of int8, shape (n,)
        The active chain at every step, episodes concatenated.
    segment_ids : ndarray of int64, shape (n,)
        A new id at every switch and every episode start.
    informed : ndarray of bool, shape (n,)
        Steps at or after the first symbol specific to the active chain in
        the current segment.
    """

    episodes: list[np.ndarray]
    context: np.ndarray
    segment_ids: np.ndarray
    informed: np.ndarray


class SwitchingMarkovSource:
    """Markov chains over a shared alphabet that switch rarely.

    Parameters
    ----------
    n_contexts : int, default 2
        Number of chains (hidden contexts); 1 gives a single Markov source.
    n_shared : int, default 24
        Symbols every chain uses, ``0 .. n_shared - 1``.
    n_specific : int, default 2
        Symbols of each chain's own (numbered after the shared ones).
    successors : int, default 4
        Successors of each symbol in a chain (its row's non-zero entries,
        drawn without replacement from the shared symbols).
    concentration : float, default 1.0
        Dirichlet concentration of each row's probabilities.
    specific_rate : float, default 0.01
        Per-step probability that a chain emits one of its specific symbols.
    switch_rate : float, default 0.001
        Per-step probability of switching to another chain.
    structure_seed : int, default 0
        Seeds the chains themselves (the world); walks are seeded apart.
    """

    def __init__(self, n_contexts: int = 2, n_shared: int = 24, n_specific: int = 2,
                 successors: int = 4, concentration: float = 1.0,
                 specific_rate: float = 0.01, switch_rate: float = 0.001,
                 structure_seed: int = 0) -> None:
        self.n_contexts = check_int("n_contexts", n_contexts, 1, 127)
        self.n_shared = check_int("n_shared", n_shared, 2)
        self.n_specific = check_int("n_specific", n_specific, 0 if n_contexts == 1 else 1)
        self.successors = check_int("successors", successors, 1, self.n_shared)
        self.concentration = check_float("concentration", concentration, 1e-6)
        self.specific_rate = check_float("specific_rate", specific_rate, 0.0, 1.0)
        self.switch_rate = check_float("switch_rate", switch_rate, 0.0, 1.0)
        self.structure_seed = check_seed(structure_seed, "structure_seed")
        self.transitions = self._chains()

    @property
    def n_symbols(self) -> int:
        """Size of the alphabet: the shared symbols and every chain's own."""
        return self.n_shared + self.n_contexts * self.n_specific

    def _chains(self) -> np.ndarray:
        """The row-stochastic ``(n_contexts, n_symbols, n_symbols)`` matrices."""
        rng = np.random.default_rng(self.structure_seed)
        k, s, a = self.n_contexts, self.n_shared, self.n_symbols
        chains = np.zeros((k, a, a))
        for c in range(k):
            for row in range(a):
                succ = rng.choice(s, size=self.successors, replace=False)
                chains[c, row, succ] = rng.dirichlet(np.full(self.successors,
                                                             self.concentration))
            own = s + c * self.n_specific + np.arange(self.n_specific)
            if own.size:
                # a specific symbol is entered rarely, from any symbol
                chains[c] *= 1.0 - self.specific_rate
                chains[c][:, own] += self.specific_rate / own.size
        return chains

    def walk(self, n_steps: int, seed: int = 0, n_episodes: int = 100) -> SourceWalk:
        """``n_episodes`` episodes of ``n_steps // n_episodes`` steps each.

        Raises
        ------
        InvalidParameterError
            When an episode would have fewer than 2 steps.
        """
        n_steps = check_int("n_steps", n_steps, 2)
        n_episodes = check_int("n_episodes", n_episodes, 1)
        length = n_steps // n_episodes
        if length < 2:
            raise InvalidParameterError(
                f"n_steps={n_steps} over n_episodes={n_episodes} leaves fewer than 2 steps "
                "per episode")
        rng = np.random.default_rng(check_seed(seed))
        symbols, context = self._draw(rng, length, n_episodes)
        segment = np.empty((n_episodes, length), dtype=bool)
        segment[:, 0] = True
        segment[:, 1:] = context[:, 1:] != context[:, :-1]
        segment_ids = np.cumsum(segment.ravel()) - 1
        informed = self._informed(symbols.ravel(), context.ravel(), segment_ids)
        return SourceWalk(episodes=list(symbols), context=context.ravel().astype(np.int8),
                          segment_ids=segment_ids, informed=informed)

    def _draw(self, rng: np.random.Generator, length: int,
              n_episodes: int) -> tuple[np.ndarray, np.ndarray]:
        """Symbols and contexts, ``(n_episodes, length)`` each."""
        k, s = self.n_contexts, self.n_shared
        cumulative = np.cumsum(self.transitions, axis=2)
        cumulative[:, :, -1] = 1.0  # guard the last bin against rounding
        symbols = np.empty((n_episodes, length), dtype=np.int64)
        context = np.empty((n_episodes, length), dtype=np.int64)
        ctx = rng.integers(0, k, size=n_episodes)
        sym = rng.integers(0, s, size=n_episodes)
        for t in range(length):
            if t and k > 1:
                switch = rng.random(n_episodes) < self.switch_rate
                ctx = np.where(switch, (ctx + rng.integers(1, k, size=n_episodes)) % k, ctx)
                # a symbol of the old chain's own is left for a shared one
                sym = np.where(switch & (sym >= s), rng.integers(0, s, size=n_episodes), sym)
            if t:
                u = rng.random(n_episodes)
                rows = cumulative[ctx, sym]
                sym = np.minimum((rows < u[:, None]).sum(axis=1), rows.shape[1] - 1)
            symbols[:, t] = sym
            context[:, t] = ctx
        return symbols, context

    def _informed(self, symbols: np.ndarray, context: np.ndarray,
                  segment_ids: np.ndarray) -> np.ndarray:
        """Steps at or after the first symbol of the active chain's own in the
        current segment."""
        s, m = self.n_shared, self.n_specific
        own = (symbols >= s) & ((symbols - s) // max(m, 1) == context) if m else \
            np.zeros(symbols.shape, dtype=bool)
        return since_first_hit(own, segment_ids)

    def __repr__(self) -> str:
        return (f"SwitchingMarkovSource(n_contexts={self.n_contexts}, n_shared={self.n_shared}, "
                f"n_specific={self.n_specific}, successors={self.successors}, "
                f"specific_rate={self.specific_rate}, switch_rate={self.switch_rate}, "
                f"structure_seed={self.structure_seed})")
