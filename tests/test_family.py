"""The world family (:mod:`context_discovery.worlds.family`): deterministic
draws pinned by golden descriptions, every committed draw builds and walks,
the redraw rule, and the suite's splits."""

from __future__ import annotations

import numpy as np
import pytest

from context_discovery.errors import InvalidParameterError, WorldError
from context_discovery.worlds import family
from context_discovery.worlds.family import (
    FAMILY_DEVELOPMENT_SEEDS,
    FAMILY_HELD_OUT_SEEDS,
    FamilyDraw,
    draw,
    family_name,
    family_seed,
    random_polyomino,
)
from context_discovery.worlds.markov import SwitchingMarkovSource
from context_discovery.worlds.suite import SUITE, family_world, suite_worlds

#: Seed -> (attempt, description): the family's draws, fixed forever (numpy's
#: PCG64 from the seed and the attempt). 10007's first attempt drew chains
#: with no own symbol, which the redraw rule refuses.
GOLDEN = {
    0: (0, "four-rooms: inner height 13, top rooms [4, 5], widths [3, 3]"),
    2: (0, "rooms: 2 types, shapes [2, 2] (0% shared), 39 objects, side 95, noise 0.0196"),
    5: (0, "chains: 2 chains over 38 symbols, 4 own each, mean stay 502"),
    10006: (0, "rooms: 5 types, shapes [3, 2, 2, 3, 3] (23% shared), 40 objects, side 65, "
               "noise 0.0159"),
    10007: (1, "rooms: 2 types, shapes [4, 2] (0% shared), 9 objects, side 37, noise 0.0311"),
    10011: (0, "map: 5 furnished rooms in a row, side 15"),
    10026: (0, "none: one Markov chain over 41 symbols"),
}


@pytest.mark.parametrize("seed", list(GOLDEN))
def test_draws_are_the_golden_ones(seed: int) -> None:
    d = draw(seed)
    assert (d.attempt, d.description) == GOLDEN[seed]


def test_the_shapes_and_tiles_of_a_draw_are_golden() -> None:
    assert draw(2).parameters["object_sets"] == {"a": ["##./###", "#"],
                                                 "b": [".#/##/.#", "##/##/#."]}
    assert draw(10011).parameters["tiles"][:2] == ["#.../....", "#.../#.../...."]
    assert draw(5).parameters["structure_seed"] == 1106653215


def test_every_committed_draw_builds_and_walks() -> None:
    seeds = (*FAMILY_DEVELOPMENT_SEEDS, *FAMILY_HELD_OUT_SEEDS)
    assert len(FAMILY_HELD_OUT_SEEDS) >= 40
    assert not set(FAMILY_DEVELOPMENT_SEEDS) & set(FAMILY_HELD_OUT_SEEDS)
    kinds = set()
    for seed in seeds:
        world = family_world(seed)
        kinds.add(draw(seed).kind)
        assert world.name == family_name(seed) and SUITE[world.name] is world
        walk = world.walk(2_000, world.test_seeds[0])
        n = sum(len(e) for e in walk.episodes)
        assert walk.context.shape == walk.informed.shape == (n,)
        assert set(np.unique(walk.context)) <= set(range(-1, world.n_contexts))
        assert not (walk.informed & (walk.context < 0)).any()
        assert len(world.train_seeds) == len(world.test_seeds) == 3
    assert kinds == set(family.KINDS)
    # every kind is among the development draws too
    assert {draw(s).kind for s in FAMILY_DEVELOPMENT_SEEDS} == set(family.KINDS)


def test_a_draw_has_rooms_of_distinct_connected_shapes() -> None:
    rng = np.random.default_rng(0)
    for n in range(1, 7):
        shape = random_polyomino(rng, n)
        assert shape.count("#") == n
    for seed in FAMILY_DEVELOPMENT_SEEDS:
        d = draw(seed)
        if d.kind == "rooms":
            shapes = [s for v in d.parameters["object_sets"].values() for s in v]
            own = [set(v) for v in d.parameters["object_sets"].values()]
            # every type has a shape of its own
            assert all(s - set().union(*(o for o in own if o is not s)) for s in own)
            assert all(1 <= s.count("#") <= 6 for s in shapes)


def _never_informed(seed: int, attempt: int) -> FamilyDraw:
    """Two chains whose own symbols are never emitted: no step is ever
    informed (the walk shows it, not the parameters)."""
    return FamilyDraw(seed, attempt, "chains", {"n_specific": 1}, 2, "mute own symbols",
                      lambda: SwitchingMarkovSource(specific_rate=0.0))


def test_the_redraw_rule_redraws_a_world_with_no_informed_step(
        monkeypatch: pytest.MonkeyPatch) -> None:
    real = family._draw_once
    monkeypatch.setattr(family, "_draw_once",
                        lambda s, a: _never_informed(s, a) if a < 2 else real(s, a))
    d = draw(3)
    assert d.attempt == 2 and d == real(3, 2)
    with pytest.raises(WorldError, match=r"seed=3: 2 attempts"):
        draw(3, max_attempts=2)


def test_the_redraw_rule_refuses_chains_without_own_symbols() -> None:
    assert family._draw_once(10007, 0).kind == "chains"
    assert family._draw_once(10007, 0).parameters["n_specific"] == 0
    assert draw(10007).attempt == 1


def test_names_and_seeds() -> None:
    assert family_name(42) == "family-0042" and family_seed("family-0042") == 42
    assert family_seed("family-42") is None and family_seed("paper") is None
    assert family_world("family-10003").split == "held-out"
    assert family_world("family-0003").split == "development"
    with pytest.raises(InvalidParameterError, match=r"'moon'"):
        family_world("moon")


def test_the_suite_splits_are_the_named_worlds_and_the_family() -> None:
    held = suite_worlds("held-out")
    assert [w.name for w in held] == [family_name(s) for s in FAMILY_HELD_OUT_SEEDS]
    development = [w.name for w in suite_worlds("development")]
    assert development == [*SUITE.named, *(family_name(s) for s in FAMILY_DEVELOPMENT_SEEDS)]
    assert len(SUITE.named) == 20 and {w.split for w in SUITE.named.values()} == {"development"}
