"""The world suite: named worlds with hidden contexts, each with a fixed seed
split, in two sets: a *development* set, on which methods and defaults are
chosen, and a *held-out* set, written down once and never tuned on.

Every world is a source of labelled walks: :meth:`SuiteWorld.walk` gives the
episodes a model is fitted on or transforms, the true context of every step
and the *informed* steps, at which the context can be known from what was
seen so far (in-room steps at or after the first observation specific to the
room's type in the current visit; for the Markov sources, steps at or after
the first symbol specific to the active chain in the current segment).

The suite (:data:`SUITE`) holds, in this order:

* the 20 *named* worlds, all of the development set (they have all been
  looked at): grid worlds of the rooms kind (the paper's world and
  variations: shared and rare cues, three and four room types, sparse and
  dense furniture, small and large rooms, noisy sensors), static ASCII maps
  whose rooms are the contexts, the four-room map, switching Markov chains
  (a non-grid source), and two sources without any hidden context (for
  which a method should find one context);
* the world family's development draws
  (:data:`~context_discovery.worlds.family.FAMILY_DEVELOPMENT_SEEDS`, named
  ``family-0000`` ...), also of the development set;
* the family's held-out draws
  (:data:`~context_discovery.worlds.family.FAMILY_HELD_OUT_SEEDS`,
  ``family-10000`` ...): the held-out set.

A family draw is built on first use (a draw walks :data:`~.family.CHECK_STEPS`
steps for its redraw rule), so listing the names or the named worlds costs
nothing. :data:`SUITE` describes each world (its ``description``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache, cached_property
from typing import Literal

from ..errors import InvalidParameterError
from ..validation import check_choice, check_int
from .family import FAMILY_DEVELOPMENT_SEEDS, FAMILY_HELD_OUT_SEEDS, draw, family_name, family_seed
from .grids import FourRooms, GridWorld
from .markov import SourceWalk, SwitchingMarkovSource
from .rooms import DEFAULT_OBJECT_SETS, RoomsWorld
from .sources import GridSource, Source, flip_bits, rooms_in_a_row

__all__ = [
    "SUITE",
    "SPLITS",
    "GridSource",
    "SuiteWorld",
    "Source",
    "family_world",
    "flip_bits",
    "suite_worlds",
]

Split = Literal["development", "held-out"]

#: The two sets of worlds.
SPLITS: tuple[Split, ...] = ("development", "held-out")


@dataclass(frozen=True)
class SuiteWorld:
    """One world of the suite.

    Attributes
    ----------
    name : str
    split : {"development", "held-out"}
    description : str
    n_contexts : int
        The true number of hidden contexts (1: none).
    make : callable
        Builds the source (called once, on first use).
    train_seeds, validation_seeds, test_seeds : tuple of int
        The fixed seed split: models are trained on walks of ``train_seeds``,
        defaults are chosen on walks of ``validation_seeds`` (of development
        worlds only), results are reported on walks of ``test_seeds``.
    """

    name: str
    split: Split
    description: str
    n_contexts: int
    make: Callable[[], Source] = field(repr=False, compare=False)
    train_seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    validation_seeds: tuple[int, ...] = (100, 101, 102, 103, 104)
    test_seeds: tuple[int, ...] = (1000, 1001, 1002, 1003, 1004)

    @cached_property
    def source(self) -> Source:
        """The world's source, built on first use."""
        return self.make()

    def walk(self, n_steps: int, seed: int) -> SourceWalk:
        """A labelled walk of ``n_steps`` steps drawn with ``seed``."""
        return self.source.walk(check_int("n_steps", n_steps, 2), seed=seed)


def _rooms(noise: float = 0.0, **kwargs: object) -> Callable[[], Source]:
    return lambda: GridSource(RoomsWorld(**kwargs), noise=noise)  # type: ignore[arg-type]


def _grid(text: str, name: str) -> Callable[[], Source]:
    return lambda: GridSource(GridWorld.from_ascii(text, name=name))


def _chains(**kwargs: object) -> Callable[[], Source]:
    return lambda: SwitchingMarkovSource(**kwargs)  # type: ignore[arg-type]


#: y/s rooms in which half the objects are one-cell or two-cell shapes that
#: both room types have: most views are shared, type-specific ones rarer.
SHARED_SMALL = {"y": (*DEFAULT_OBJECT_SETS["y"], "#", "##"),
                "s": (*DEFAULT_OBJECT_SETS["s"], "#", "##")}
#: As :data:`SHARED_SMALL` with three shared shapes of four: rarer cues still.
SHARED_RARE = {"y": (*DEFAULT_OBJECT_SETS["y"], "#", "##", "#/#"),
               "s": (*DEFAULT_OBJECT_SETS["s"], "#", "##", "#/#")}
#: Three and four room types, one shape each.
THREE_TYPES = {**DEFAULT_OBJECT_SETS, "t": ("###/.#.",)}
FOUR_TYPES = {**THREE_TYPES, "l": ("#./#./##",)}
#: Two room types with two shapes each, one of them small.
TWO_SHAPES = {"p": ("##/##", "#.#"), "x": ("#.#/.#./#.#", "#/./#")}


_MAP_DEV = rooms_in_a_row([["#...", "....", "....", "...."],       # pillars
                            ["###..", ".....", "....."],              # bars
                            [".#...", "###..", ".#...", "....."]])    # crosses
_MAP_HELD_OUT = rooms_in_a_row([["#....", ".....", "..#..", "....."],  # staggered pillars
                                 ["#...", "#...", "...."],              # vertical bars
                                 ["##...", "##...", "....."],           # blocks
                                 ["###..", ".#...", "....."]])          # tees


def _suite() -> dict[str, SuiteWorld]:
    # every named world has been looked at: all are development worlds now
    dev: Split = "development"
    worlds = [
        SuiteWorld("paper", dev, "the paper's world: y and s rooms, 20 objects, 50 x 50", 2,
                   _rooms()),
        SuiteWorld("shared-small", dev, "y and s rooms, half the objects small shapes both "
                   "types have (rare cues)", 2, _rooms(object_sets=SHARED_SMALL)),
        SuiteWorld("three-types", dev, "y, s and t rooms", 3, _rooms(object_sets=THREE_TYPES)),
        SuiteWorld("sparse", dev, "the paper's rooms with 8 objects", 2, _rooms(n_objects=8)),
        SuiteWorld("small-rooms", dev, "the paper's rooms, 30 x 30 with 8 objects", 2,
                   _rooms(size=30, n_objects=8)),
        SuiteWorld("noisy-0.01", dev, "the paper's world, each sensor bit flipped with "
                   "p = 0.01", 2, _rooms(noise=0.01)),
        SuiteWorld("map-three", dev, "an ASCII map of three rooms of different furniture in "
                   "a row", 3, _grid(_MAP_DEV, "map-three")),
        SuiteWorld("chains-2", dev, "two Markov chains over 24 shared symbols, 2 own symbols "
                   "each, switching every 1000 steps on average", 2, _chains(n_contexts=2)),
        SuiteWorld("chain-1", dev, "one Markov chain (no hidden context)", 1,
                   _chains(n_contexts=1, n_specific=0)),
        # held out until issue #23 made the world family the held-out set
        SuiteWorld("tl", dev, "t and l rooms (the alternative shapes)", 2,
                   _rooms(object_sets={"t": ("###\n.#.",), "l": ("#.\n#.\n##",)})),
        SuiteWorld("shared-rare", dev, "y and s rooms, three of four shapes shared small ones "
                   "(rarer cues)", 2, _rooms(object_sets=SHARED_RARE)),
        SuiteWorld("two-shapes", dev, "p and x rooms, two shapes per type", 2,
                   _rooms(object_sets=TWO_SHAPES)),
        SuiteWorld("four-types", dev, "y, s, t and l rooms", 4, _rooms(object_sets=FOUR_TYPES)),
        SuiteWorld("dense", dev, "the paper's rooms with 40 objects", 2, _rooms(n_objects=40)),
        SuiteWorld("large-rooms", dev, "the paper's rooms, 100 x 100 with 40 objects", 2,
                   _rooms(size=100, n_objects=40)),
        SuiteWorld("noisy-0.05", dev, "the paper's world, each sensor bit flipped with "
                   "p = 0.05", 2, _rooms(noise=0.05)),
        SuiteWorld("map-four", dev, "an ASCII map of four rooms of different furniture in a "
                   "row", 4, _grid(_MAP_HELD_OUT, "map-four")),
        SuiteWorld("fourrooms", dev, "the four-room map, 3x3 observations, the rooms as "
                   "contexts", 4, lambda: GridSource(FourRooms())),
        SuiteWorld("chains-4", dev, "four Markov chains over 32 shared symbols, switching "
                   "every 2000 steps on average", 4,
                   _chains(n_contexts=4, n_shared=32, switch_rate=0.0005, structure_seed=7)),
        SuiteWorld("iid", dev, "i.i.d. symbols (no hidden context)", 1,
                   _chains(n_contexts=1, n_specific=0, successors=24, concentration=100.0,
                           structure_seed=3)),
    ]
    return {w.name: w for w in worlds}


def _family_split(seed: int) -> Split:
    """``"held-out"`` for the family's held-out seeds, else ``"development"``."""
    return "held-out" if seed in FAMILY_HELD_OUT_SEEDS else "development"


@cache
def _draw_world(seed: int) -> SuiteWorld:
    """The family's draw of ``seed`` as a suite world (built once)."""
    d = draw(seed)
    redrawn = f" (attempt {d.attempt})" if d.attempt else ""
    return SuiteWorld(family_name(d.seed), _family_split(d.seed),
                      f"family draw {d.seed}{redrawn}: {d.description}", d.n_contexts, d.make,
                      train_seeds=(0, 1, 2), validation_seeds=(100, 101, 102),
                      test_seeds=(1000, 1001, 1002))


def family_world(name_or_seed: str | int) -> SuiteWorld:
    """A draw of the world family (:mod:`.family`) as a suite world, by its
    name (``family-0042``) or its seed; split ``"held-out"`` for
    :data:`~.family.FAMILY_HELD_OUT_SEEDS`, ``"development"`` for every
    other seed; 3 training, validation and test seeds.

    Raises
    ------
    InvalidParameterError
        For a name that is not a draw's.
    """
    if isinstance(name_or_seed, str):
        seed = family_seed(name_or_seed)
        if seed is None:
            raise InvalidParameterError(f"{name_or_seed!r} is not the name of a family draw "
                                        "(family-NNNN)")
        return _draw_world(seed)
    return _draw_world(check_int("seed", name_or_seed, 0))


class _Suite(Mapping[str, SuiteWorld]):
    """The suite by name: the named worlds, then the family's development
    and held-out draws, each draw built on first access."""

    def __init__(self, named: dict[str, SuiteWorld]) -> None:
        self._named = named

    @cached_property
    def _draws(self) -> dict[str, int]:
        """Draw name -> seed."""
        return {family_name(s): s for s in (*FAMILY_DEVELOPMENT_SEEDS, *FAMILY_HELD_OUT_SEEDS)}

    def __getitem__(self, name: str) -> SuiteWorld:
        if name in self._named:
            return self._named[name]
        if name in self._draws:
            return _draw_world(self._draws[name])
        raise KeyError(name)

    def __iter__(self) -> Iterator[str]:
        yield from self._named
        yield from self._draws

    def __len__(self) -> int:
        return len(self._named) + len(self._draws)

    def __contains__(self, name: object) -> bool:
        return name in self._named or name in self._draws

    def split_of(self, name: str) -> Split:
        """The split of a world, without building a family draw."""
        if name in self._named:
            return self._named[name].split
        return _family_split(self._draws[name])

    @property
    def named(self) -> dict[str, SuiteWorld]:
        """The 20 named worlds (no family draw)."""
        return dict(self._named)


#: Every world of the suite by name: the named worlds, then the family's
#: development draws, then its held-out draws (a mapping; a draw is built
#: when first looked up).
SUITE: _Suite = _Suite(_suite())


def suite_worlds(split: str | None = None, names: Sequence[str] | None = None) -> list[SuiteWorld]:
    """The suite's worlds of one split (None: both), or the ones named.

    ``"development"`` is the named worlds and the family's development
    draws; ``"held-out"`` the family's held-out draws.

    Raises
    ------
    InvalidParameterError
        For an unknown split or world name.
    """
    if names is not None:
        unknown = [n for n in names if n not in SUITE]
        if unknown:
            raise InvalidParameterError(f"unknown suite world(s) {unknown}; the suite has "
                                        f"{list(SUITE)}")
        return [SUITE[n] for n in names]
    if split is None:
        return list(SUITE.values())
    check_choice("split", split, SPLITS)
    return [SUITE[n] for n in SUITE if SUITE.split_of(n) == split]
