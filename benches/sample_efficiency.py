"""The defaults on the paper's world from short training walks, over many
training seeds: the accuracy on the informed steps of one 1M-step test walk
(the world's first test seed), per training length, median and minimum.

    python benches/sample_efficiency.py --steps 100000,300000 --seeds 10

Training walks use seeds 0, 1, ...; the world's validation (100-104) and test
(1000-1004) seeds are never trained on.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from context_discovery import HierarchicalTransitionModel
from context_discovery.learning.metrics import context_accuracy
from context_discovery.worlds.suite import SUITE


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--world", default="paper", help="a world of the suite")
    parser.add_argument("--steps", default="100000,300000", help="training lengths")
    parser.add_argument("--seeds", type=int, default=10, help="training seeds 0 .. N-1")
    parser.add_argument("--test-steps", type=int, default=1_000_000)
    args = parser.parse_args()
    world = SUITE[args.world]
    test = world.walk(args.test_steps, world.test_seeds[0])
    for n in (int(float(s)) for s in args.steps.split(",")):
        accs, found = [], []
        start = time.perf_counter()
        for seed in range(args.seeds):
            model = HierarchicalTransitionModel().fit(world.walk(n, seed).episodes)
            labels = model.predict(test.episodes)
            accs.append(context_accuracy(labels, test.context, test.informed))
            found.append(int(model.n_contexts_ or 0))
        print(f"{args.world}, {n:,} training steps, {args.seeds} seeds: accuracy median "
              f"{np.median(accs):.3f} min {min(accs):.3f} (each: "
              f"{', '.join(f'{a:.3f}' for a in accs)}); contexts found {found}; "
              f"{time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
