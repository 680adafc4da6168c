"""A map of your own, with named rooms.

Letters in an ASCII map are the free cells of the room of that name (``.`` is
a hallway, context -1, ``#`` a wall). The robot sees only its 3x3
neighbourhood; here the two rooms are furnished differently (pillars in
room ``a``, a wall stub in room ``b``), so their observations differ. Fit a
short schedule on one walk, score every level on another
(:mod:`context_discovery.learning.evaluation`).
"""

import context_discovery as cd
from context_discovery.learning import evaluation

MAP = """
###############
#aaaaa#bbbbbbb#
#a#a#a#bbbbbbb#
#aaaaa.bbb###b#
#a#a#a#bbbbbbb#
#aaaaa#bbbbbbb#
###############
"""

world = cd.GridWorld.from_ascii(MAP)
print(f"map {world.shape}, {world.n_free} free cells, rooms {world.context_names}")

train = cd.simulate(world, 200_000, seed=0)  # Rust core: milliseconds
test = cd.simulate(world, 100_000, seed=1)

model = cd.HierarchicalTransitionModel(n_clusters=(10, 6, 2), n_restarts=1, min_count=10)
model.fit(train.observations)

result = evaluation.evaluate_levels(
    model, test.observations, test.context, train_observations=train.observations
)
for scores in result.levels:
    bits = scores.bits or {}
    print(
        f"level {scores.level}: {scores.size.n_units} units, "
        f"purity {scores.purity:.3f}, accuracy {scores.accuracy:.3f}, "
        f"coverage {scores.coverage:.3f}, bits per step {bits.get('conditioned', float('nan')):.3f}"
    )
top = result.levels[-1]
print(f"top-level accuracy over the in-room steps: {top.accuracy:.3f}")
