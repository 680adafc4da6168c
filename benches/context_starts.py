"""Where the context layer fails: the start of EM or the choice of the number
of contexts? On one development world, the levels of the defaults are fitted
once (``n_contexts=None``); then, on the events of each level asked for, EM is
run with the *true* number of contexts given, from the start the defaults use
(the top level clustered into K units) and from random persistent blocks
(one random context per block of ``--block`` events, several seeds). Each row
prints the training log-likelihood per event, the least and the largest mean
stay (in events and in steps) and the held-out accuracy on the informed steps
of a walk of the world's first validation seed.

    python benches/context_starts.py fourrooms --levels 0,3 --steps 10000000

Development worlds only (the held-out family draws are refused): this is a
diagnosis for the method work, not a result.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from context_discovery import HierarchicalTransitionModel
from context_discovery.errors import InvalidParameterError
from context_discovery.learning.contexts import fit_context_layer, unit_events
from context_discovery.learning.metrics import context_accuracy
from context_discovery.worlds.suite import SUITE


def _random_blocks(n_events: int, k: int, block: int, seed: int) -> np.ndarray:
    """One random context in ``[0, k)`` per block of ``block`` events."""
    rng = np.random.default_rng(seed)
    return np.repeat(rng.integers(0, k, -(-n_events // block)), block)[:n_events]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("world", help="a development world of the suite")
    parser.add_argument("--levels", default="0,3", help="levels whose events EM reads")
    parser.add_argument("--steps", type=int, default=10_000_000, help="training steps")
    parser.add_argument("--test-steps", type=int, default=1_000_000)
    parser.add_argument("--block", type=int, default=50, help="events per random block")
    parser.add_argument("--starts", type=int, default=3, help="random-block starts")
    parser.add_argument("--max-events", type=int, default=1_000_000,
                        help="the events EM reads at most")
    args = parser.parse_args()
    world = SUITE[args.world]
    if world.split != "development":
        raise InvalidParameterError(f"{args.world} is a held-out world: not diagnosed here")
    k = world.n_contexts
    train = world.walk(args.steps, world.train_seeds[0])
    test = world.walk(args.test_steps, world.validation_seeds[0])
    # the defaults' levels with a top level of k units: the start the
    # defaults' layer takes (the top level clustered into k units)
    model = HierarchicalTransitionModel(n_clusters=(30,) * 8 + (k,),
                                        n_contexts=None).fit(train.episodes)
    levels = [int(v) for v in args.levels.split(",")]
    rows = model.transform(train.episodes)
    test_rows = model.transform(test.episodes)
    print(f"{args.world}: {k} contexts, {model.n_levels_} levels, {args.steps:,} steps")
    for level in levels:
        n_units = model.levels_[level].n_units
        events = unit_events(rows[level], None, n_units)
        starts = {"top level": rows[-1][events.steps].astype(np.int64)}
        for s in range(args.starts):
            starts[f"blocks of {args.block}, seed {s}"] = _random_blocks(
                events.units.shape[0], k, args.block, s)
        for name, init in starts.items():
            layer, cand = fit_context_layer(events, init, k, n_units,
                                            max_events=args.max_events)
            layer = replace(layer, level=level)
            labels = layer.labels(test_rows[level], None)
            acc = context_accuracy(labels, test.context, test.informed)
            print(f"  level {level} ({events.units.shape[0]:,} events), {name}: "
                  f"log-likelihood {cand.log_likelihood:.4f} per event, stays "
                  f"{min(cand.dwell):.0f}-{max(cand.dwell):.0f} events "
                  f"({min(cand.dwell_steps):.0f}-{max(cand.dwell_steps):.0f} steps), "
                  f"held-out accuracy {acc:.3f}")


if __name__ == "__main__":
    main()
