"""The world family: a generator of worlds with hidden contexts, drawn from
documented distributions, and the suite's held-out set (a fixed list of its
seeds).

A draw is fixed by its seed alone: :func:`draw` takes numpy's PCG64
generator ``numpy.random.default_rng((seed, attempt))`` (a SeedSequence of
the two integers; the same numbers on every platform), draws the *kind*
first and then its parameters.
:func:`context_discovery.worlds.suite.family_world` gives the draw as a
suite world named ``family-0042`` (:func:`family_name`).

Kinds and their parameters (``U{a..b}``: integers uniform in ``[a, b]``;
``U[a, b]``: reals uniform; ``logU[a, b]``: log-uniform):

==============  =====  ==========================================================
kind            prob.  parameters
==============  =====  ==========================================================
``rooms``       0.35   the paper's rooms (:class:`RoomsWorld`): ``U{2..5}`` room
                       types, each with ``U{1..4}`` shapes; a shape is a random
                       polyomino of ``U{1..6}`` cells (random growth: each new
                       cell a free 4-neighbour of a random cell of the shape),
                       every shape distinct; a share ``U[0, 0.75]`` of each
                       type's shapes (rounded down) taken, in order, from a
                       pool common to the types (so the pool's shape ``j``
                       is in every type with more than ``j`` shared slots;
                       the share realised is in the description); side
                       ``U{20..100}``; ``U{5..40}`` objects, cut to
                       ``(side - 3)^2 // (4 g)`` when more (``g``: the largest
                       grown area of the world's shapes, as ``RoomsWorld``
                       counts it), so the objects' grown cells cover at most a
                       quarter of the placement area and every room can be
                       furnished; sensor noise 0 with probability 1/2, else
                       ``U[0, 0.05]`` (:func:`~.sources.flip_bits`)
``map``         0.15   a static map of ``U{3..6}`` rooms in a row (side
                       ``U{8..16}``, a door in each wall between two rooms),
                       room ``i`` furnished by one distinct random polyomino of
                       ``U{1..6}`` cells repeated on a tile with free gaps of
                       ``U{1..3}`` rows and columns (:func:`~.sources.rooms_in_a_row`)
``four-rooms``  0.15   a 2 x 2 layout of unfurnished rooms (the four-room
                       world's kind): inner height ``U{7..19}``, the top rooms'
                       heights ``U{3..h - 4}`` on each side apart, widths
                       ``U{3..10}`` per column, one hallway cell in each of
                       the four walls between two rooms at a uniform place
``chains``      0.25   switching Markov chains (:class:`SwitchingMarkovSource`):
                       ``U{2..5}`` chains over ``U{16..64}`` shared symbols with
                       ``U{0..4}`` own symbols each, mean stay ``logU[200, 5000]``
                       steps (``switch_rate = 1 / stay``); 4 successors,
                       concentration 1, own-symbol rate 0.01 (the source's
                       defaults); a structure seed ``U{0..2^31 - 1}``
``none``        0.10   no hidden context, one of two with probability 1/2: a
                       single Markov chain over ``U{16..64}`` symbols, or one
                       furnished room (a ``map`` of one room, side
                       ``U{8..16}``, every free cell of context 0)
==============  =====  ==========================================================

The redraw rule. A draw of two contexts or more in which no step is
informed is redrawn with the next attempt (``attempt + 1``, same seed):
either by construction (``chains`` with no own symbol: their informed steps
are those after an own symbol) or when a walk of :data:`CHECK_STEPS` steps
with walk seed 0 (the first training seed) has no informed step. After
:data:`MAX_ATTEMPTS` attempts the draw fails (WorldError; no committed seed
comes near). The ``none`` kind is never redrawn: it has nothing to inform.
The redraws make the kinds' probabilities of the accepted draws differ a
little from the table (``chains`` with no own symbol never survive).

The split. :data:`FAMILY_DEVELOPMENT_SEEDS` are development draws (methods
may be chosen on them); :data:`FAMILY_HELD_OUT_SEEDS` are the held-out set,
committed with this code before any method work on it: nothing may be
chosen by looking at them. A draw has 3 training seeds, 3 validation seeds
and 3 test seeds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import WorldError
from ..validation import check_int, check_seed
from .grids import GridWorld, parse_shape
from .markov import SwitchingMarkovSource
from .rooms import RoomsWorld, _grown_area
from .sources import GridSource, Source, rooms_in_a_row

__all__ = [
    "CHECK_STEPS",
    "FAMILY_DEVELOPMENT_SEEDS",
    "FAMILY_HELD_OUT_SEEDS",
    "KINDS",
    "MAX_ATTEMPTS",
    "FamilyDraw",
    "draw",
    "family_name",
    "family_seed",
    "four_rooms_map",
    "random_polyomino",
]

#: The kinds and their probabilities (the order of the draw).
KINDS: dict[str, float] = {"rooms": 0.35, "map": 0.15, "four-rooms": 0.15, "chains": 0.25,
                           "none": 0.10}
#: Steps of the walk (walk seed 0) that the redraw rule looks at.
CHECK_STEPS = 200_000
#: Attempts of one seed before the draw fails.
MAX_ATTEMPTS = 100
#: Development draws: methods and defaults may be chosen on them. Twenty,
#: so that every kind is among them (seeds 0-9 drew no ``map``).
FAMILY_DEVELOPMENT_SEEDS: tuple[int, ...] = tuple(range(20))
#: The held-out draws: fixed before any method work on them, never tuned on.
FAMILY_HELD_OUT_SEEDS: tuple[int, ...] = tuple(range(10_000, 10_040))
#: The name prefix of a draw.
PREFIX = "family-"


@dataclass(frozen=True)
class FamilyDraw:
    """One accepted draw of the family.

    Attributes
    ----------
    seed : int
    attempt : int
        The attempt accepted by the redraw rule (0: the first).
    kind : str
        A key of :data:`KINDS`.
    parameters : dict
        The drawn parameters (plain numbers, strings and lists).
    n_contexts : int
    description : str
        One line: the kind and its key parameters.
    make : callable
        Builds the source.
    """

    seed: int
    attempt: int
    kind: str
    parameters: dict[str, Any]
    n_contexts: int
    description: str
    make: Callable[[], Source] = field(repr=False, compare=False)


def family_name(seed: int) -> str:
    """The name of the draw of ``seed``: ``family-0042``."""
    return f"{PREFIX}{check_seed(seed):04d}"


def family_seed(name: str) -> int | None:
    """The seed of a draw's name, or None when ``name`` is not one."""
    digits = name[len(PREFIX):] if name.startswith(PREFIX) else ""
    if not digits.isdigit() or family_name(int(digits)) != name:
        return None
    return int(digits)


def random_polyomino(rng: np.random.Generator, n_cells: int) -> str:
    """A connected shape of ``n_cells`` cells grown at random (each new cell
    a free 4-neighbour of a uniformly chosen cell of the shape, in a uniform
    direction), as shape text (rows joined by ``/``)."""
    n_cells = check_int("n_cells", n_cells, 1)
    cells = [(0, 0)]
    while len(cells) < n_cells:
        r, c = cells[int(rng.integers(len(cells)))]
        dr, dc = ((-1, 0), (1, 0), (0, -1), (0, 1))[int(rng.integers(4))]
        if (r + dr, c + dc) not in cells:
            cells.append((r + dr, c + dc))
    rows, cols = zip(*cells, strict=True)
    grid = np.zeros((max(rows) - min(rows) + 1, max(cols) - min(cols) + 1), dtype=bool)
    grid[np.array(rows) - min(rows), np.array(cols) - min(cols)] = True
    return "/".join("".join("#" if x else "." for x in row) for row in grid)


def _distinct_shapes(rng: np.random.Generator, n: int) -> list[str]:
    """``n`` distinct random polyominoes of ``U{1..6}`` cells each (a
    duplicate is drawn again)."""
    shapes: list[str] = []
    while len(shapes) < n:
        shape = random_polyomino(rng, int(rng.integers(1, 7)))
        if shape not in shapes:
            shapes.append(shape)
    return shapes


def _draw_rooms(rng: np.random.Generator) -> tuple[dict[str, Any], int, Callable[[], Source]]:
    n_types = int(rng.integers(2, 6))
    per_type = [int(rng.integers(1, 5)) for _ in range(n_types)]
    share = float(rng.uniform(0.0, 0.75))
    shared = [math.floor(share * m) for m in per_type]
    pool_size = max(shared)
    shapes = _distinct_shapes(rng, pool_size + sum(m - s for m, s in zip(per_type, shared,
                                                                          strict=True)))
    pool, own = shapes[:pool_size], iter(shapes[pool_size:])
    object_sets = {chr(ord("a") + t): tuple(pool[:shared[t]])
                   + tuple(next(own) for _ in range(per_type[t] - shared[t]))
                   for t in range(n_types)}
    users = [sum(s > j for s in shared) for j in range(pool_size)]
    realised = sum(sum(users[j] > 1 for j in range(s)) for s in shared) / sum(per_type)
    side = int(rng.integers(20, 101))
    drawn = int(rng.integers(5, 41))
    grown = max(_grown_area(parse_shape(s)) for s in shapes)
    n_objects = max(1, min(drawn, (side - 3) ** 2 // (4 * grown)))
    noise = 0.0 if rng.random() < 0.5 else float(rng.uniform(0.0, 0.05))
    parameters = {"object_sets": {k: list(v) for k, v in object_sets.items()},
                  "shared": round(realised, 3), "size": side, "n_objects": n_objects,
                  "n_objects_drawn": drawn, "noise": round(noise, 4)}
    return parameters, n_types, lambda: GridSource(
        RoomsWorld(object_sets=object_sets, n_objects=n_objects, size=side), noise=noise)


def _tile(rng: np.random.Generator, shape: str) -> list[str]:
    """A furniture tile: ``shape`` with free gaps of ``U{1..3}`` rows below
    and columns to its right."""
    rows = shape.split("/")
    gap_r, gap_c = int(rng.integers(1, 4)), int(rng.integers(1, 4))
    width = len(rows[0]) + gap_c
    return [r + "." * gap_c for r in rows] + ["." * width] * gap_r


def _draw_map(rng: np.random.Generator, n_rooms: int) -> tuple[dict[str, Any], str]:
    side = int(rng.integers(8, 17))
    tiles = [_tile(rng, s) for s in _distinct_shapes(rng, n_rooms)]
    return {"n_rooms": n_rooms, "side": side, "tiles": ["/".join(t) for t in tiles]}, \
        rooms_in_a_row(tiles, side=side)


def four_rooms_map(rng: np.random.Generator) -> tuple[dict[str, Any], str]:
    """A four-room-like ASCII map (rooms ``a`` top-left, ``b`` top-right,
    ``c`` bottom-left, ``d`` bottom-right; hallways ``.``) and its
    parameters, drawn as the module's table says."""
    inner = int(rng.integers(7, 20))
    top = [int(rng.integers(3, inner - 3)) for _ in range(2)]  # left, right
    widths = [int(rng.integers(3, 11)) for _ in range(2)]
    height, width = inner + 2, widths[0] + widths[1] + 3
    rows = [["#"] * width for _ in range(height)]
    wall = 1 + widths[0]  # the vertical wall's column
    for side in range(2):
        left = 1 if side == 0 else wall + 1
        for r in range(1, inner + 1):
            if r == 1 + top[side]:
                continue  # the horizontal wall of this column
            letter = "ab"[side] if r <= top[side] else "cd"[side]
            for c in range(left, left + widths[side]):
                rows[r][c] = letter
        door = left + int(rng.integers(widths[side]))
        rows[1 + top[side]][door] = "."
    rows[1 + int(rng.integers(min(top)))][wall] = "."  # between the top rooms
    low = max(top) + 2
    rows[low + int(rng.integers(inner + 1 - low))][wall] = "."  # between the bottom rooms
    parameters = {"inner_height": inner, "top_heights": top, "widths": widths}
    return parameters, "\n".join("".join(r) for r in rows)


def _draw_chains(rng: np.random.Generator, n_chains: int,
                 n_specific: int) -> tuple[dict[str, Any], Callable[[], Source]]:
    n_shared = int(rng.integers(16, 65))
    stay = float(np.exp(rng.uniform(np.log(200.0), np.log(5000.0)))) if n_chains > 1 else 0.0
    structure_seed = int(rng.integers(0, 2**31))
    parameters = {"n_chains": n_chains, "n_shared": n_shared, "n_specific": n_specific,
                  "mean_stay": round(stay, 1), "structure_seed": structure_seed}
    switch = 1.0 / stay if n_chains > 1 else 0.0
    return parameters, lambda: SwitchingMarkovSource(
        n_contexts=n_chains, n_shared=n_shared, n_specific=n_specific,
        switch_rate=switch, structure_seed=structure_seed)


def _grid_maker(text: str, name: str) -> Callable[[], Source]:
    return lambda: GridSource(GridWorld.from_ascii(text, name=name))


def _draw_once(seed: int, attempt: int) -> FamilyDraw:
    """The draw of one attempt, before the redraw rule."""
    rng = np.random.default_rng((seed, attempt))
    kind = str(rng.choice(list(KINDS), p=list(KINDS.values())))
    name = family_name(seed)
    make: Callable[[], Source]
    if kind == "rooms":
        parameters, n_contexts, make = _draw_rooms(rng)
        sets = parameters["object_sets"]
        description = (f"rooms: {n_contexts} types, shapes {[len(v) for v in sets.values()]} "
                       f"({parameters['shared']:.0%} shared), {parameters['n_objects']} objects, "
                       f"side {parameters['size']}, noise {parameters['noise']}")
    elif kind == "map":
        n_contexts = int(rng.integers(3, 7))
        parameters, text = _draw_map(rng, n_contexts)
        make = _grid_maker(text, name)
        description = f"map: {n_contexts} furnished rooms in a row, side {parameters['side']}"
    elif kind == "four-rooms":
        n_contexts = 4
        parameters, text = four_rooms_map(rng)
        make = _grid_maker(text, name)
        description = (f"four-rooms: inner height {parameters['inner_height']}, top rooms "
                       f"{parameters['top_heights']}, widths {parameters['widths']}")
    elif kind == "chains":
        n_contexts = int(rng.integers(2, 6))
        parameters, make = _draw_chains(rng, n_contexts, int(rng.integers(0, 5)))
        description = (f"chains: {n_contexts} chains over {parameters['n_shared']} symbols, "
                       f"{parameters['n_specific']} own each, mean stay "
                       f"{parameters['mean_stay']:.0f}")
    else:
        n_contexts = 1
        if rng.random() < 0.5:
            parameters, make = _draw_chains(rng, 1, 0)
            parameters["source"] = "chain"
            description = f"none: one Markov chain over {parameters['n_shared']} symbols"
        else:
            parameters, text = _draw_map(rng, 1)
            parameters["source"] = "room"
            # no room letter: every free cell is context 0
            make = _grid_maker(text.replace("a", "."), name)
            description = f"none: one furnished room, side {parameters['side']}"
    return FamilyDraw(seed, attempt, kind, parameters, n_contexts, description, make)


def _built(source: Source) -> Callable[[], Source]:
    """A maker of the source already built."""
    return lambda: source


def _checked_source(candidate: FamilyDraw) -> Source | None:
    """The source of ``candidate``, or None when the redraw rule rejects it
    (see the module's docstring)."""
    if candidate.kind == "chains" and candidate.parameters["n_specific"] == 0:
        return None  # informed steps follow an own symbol: there is none
    source = candidate.make()
    if candidate.n_contexts > 1 and not source.walk(CHECK_STEPS, seed=0).informed.any():
        return None
    return source


def draw(seed: int, max_attempts: int = MAX_ATTEMPTS) -> FamilyDraw:
    """The family's draw of ``seed``, after the redraw rule.

    Raises
    ------
    WorldError
        When ``max_attempts`` attempts all have contexts and no informed step.
    """
    seed = check_seed(seed)
    max_attempts = check_int("max_attempts", max_attempts, 1)
    for attempt in range(max_attempts):
        candidate = _draw_once(seed, attempt)
        source = _checked_source(candidate)
        if source is not None:
            # the source built for the check is the draw's (built once)
            return replace(candidate, make=_built(source))
    raise WorldError(f"seed={seed}: {max_attempts} attempts of the family all drew a world "
                     "with hidden contexts and no informed step")
