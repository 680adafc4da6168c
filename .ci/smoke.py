"""What a user does first with an installed wheel: simulate, fit, transform."""

import numpy as np

import context_discovery as cd

world = cd.RoomsWorld()
train = cd.simulate(world, 200_000, seed=0)
model = cd.HierarchicalTransitionModel(n_clusters=(30, 30, 2), n_restarts=1).fit(train.observations)
units = model.transform(cd.simulate(world, 20_000, seed=1).observations)
# three levels and the context layer (its row last)
assert units.shape == (model.n_outputs_, 20_000) == (4, 20_000), units.shape
assert np.all(units[-1, -1000:] >= 0) and model.n_contexts_ >= 1, units
print(f"context-discovery {cd.__version__}: simulate, fit and transform work")
