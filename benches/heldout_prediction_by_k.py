"""Held-out next-observation prediction as a criterion for the number of
contexts: the defaults with ``n_contexts`` fixed at 1..K (and "auto"),
trained on one development world's training walk and scored on its
validation walk (bits per predicted step, and top-level accuracy on the
informed steps).

    python benches/heldout_prediction_by_k.py paper 0 [--steps 1000000] [--valid-steps 200000]

The README ("Short walks can over-split") quotes its runs: a number of
contexts above the true one predicts the validation walk better on every
walk tried, so held-out prediction would over-split more than the
persistence rule.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from context_discovery import HierarchicalTransitionModel
from context_discovery.learning import metrics
from context_discovery.reproduction.peers import HierarchicalPeer
from context_discovery.worlds.suite import SUITE


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("world", help="a development world of the suite")
    parser.add_argument("seed", type=int, help="index of the training / validation seed (0-4)")
    parser.add_argument("--steps", type=int, default=1_000_000, help="training steps")
    parser.add_argument("--valid-steps", type=int, default=200_000, help="validation steps")
    parser.add_argument("--max-contexts", type=int, default=5)
    args = parser.parse_args()
    world = SUITE.get(args.world)
    if world is None or world.split != "development":
        parser.error(f"{args.world!r} is not a development world of the suite")
    if not 0 <= args.seed < len(world.train_seeds):
        parser.error(f"seed must be in [0, {len(world.train_seeds) - 1}], got {args.seed}")
    train = world.walk(args.steps, world.train_seeds[args.seed])
    valid = world.walk(args.valid_steps, world.validation_seeds[args.seed])
    predicted = sum(len(e) for e in valid.episodes) - len(valid.episodes)
    for k in ("auto", *range(1, args.max_contexts + 1)):
        model = HierarchicalTransitionModel(n_contexts=k)
        peer = HierarchicalPeer(model).fit(train.episodes, np.asarray(train.context))
        bits = -peer.log_likelihood(valid.episodes) / math.log(2) / max(predicted, 1)
        acc = (metrics.score_or_none(metrics.context_accuracy, peer.transform(valid.episodes),
                                     valid.context, valid.informed)
               if valid.informed.any() else None)
        shown = "n/a" if acc is None else f"{acc:.3f}"
        print(f"{args.world} seed {args.seed} n_contexts={k}: {model.n_contexts_} contexts, "
              f"{bits:.5f} bits per step, accuracy {shown}", flush=True)


if __name__ == "__main__":
    main()
