"""What a user does first with an installed wheel: simulate, fit, transform, predict."""

import numpy as np

import context_discovery as cd

world = cd.RoomsWorld()
train = cd.simulate(world, 200_000, seed=0)
model = cd.HierarchicalTransitionModel(n_clusters=(30, 30, 2), n_restarts=1).fit(train.observations)
test = cd.simulate(world, 20_000, seed=1).observations
units = model.transform(test)  # the three levels' units
assert units.shape == (model.n_levels_, 20_000) == (3, 20_000), units.shape
contexts = model.predict(test)  # the context layer's contexts
assert np.all(contexts[-1000:] >= 0) and model.n_contexts_ >= 1, contexts
print(f"context-discovery {cd.__version__}: simulate, fit, transform and predict work")
