"""The defaults against variants of one parameter on the suite's development
worlds only (the held-out worlds are never run here): training seeds 0-4
scored on the validation seeds 100-104, the way the defaults were chosen.

    python benches/validate_defaults.py n_init 10,3 [--steps N] [--jobs 2]

prints one line per (world, seed, value) and, per world and value, the median
[min, max] top-level accuracy, how many runs found the true number of
contexts and the median fit time. The README's "Fit time" section quotes its
runs for ``n_init`` (10, 3, 5) and ``n_restarts`` (4).
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import numpy as np

from context_discovery import HierarchicalTransitionModel, metrics
from context_discovery.reproduction.peers import HierarchicalPeer
from context_discovery.reproduction.sweep import sweep
from context_discovery.worlds.suite import SUITE


def _runs(world_name: str, index: int, param: str, values: tuple[int, ...], n_steps: int,
          test_steps: int) -> list[dict[str, Any]]:
    """One (world, seed) task: every value of ``param`` on the same walks."""
    world = SUITE[world_name]
    train = world.walk(n_steps, world.train_seeds[index])
    check = world.walk(test_steps, world.validation_seeds[index])
    out = []
    for value in values:
        peer = HierarchicalPeer(HierarchicalTransitionModel(**{param: value}))
        t0 = time.perf_counter()
        peer.fit(train.episodes, np.asarray(train.context))
        seconds = time.perf_counter() - t0
        accuracy = (metrics.score_or_none(metrics.context_accuracy,
                                          peer.transform(check.episodes), check.context,
                                          check.informed)
                    if check.informed.any() else None)
        out.append({"world": world_name, "seed": index, "value": value, "accuracy": accuracy,
                    "contexts": int(peer.n_contexts_), "true": world.n_contexts,
                    "seconds": seconds})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("param", help="an integer parameter of HierarchicalTransitionModel")
    parser.add_argument("values", help="comma-separated values, e.g. 10,3")
    parser.add_argument("--steps", type=int, default=10_000_000, help="training steps")
    parser.add_argument("--test-steps", type=int, default=1_000_000)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--worlds", default=None,
                        help="comma-separated development worlds (default: all of them)")
    args = parser.parse_args()
    values = tuple(int(v) for v in args.values.split(","))
    HierarchicalTransitionModel(**{args.param: values[0]}).check_params()
    dev = [w.name for w in SUITE.values() if w.split == "development"]
    if args.worlds is not None:
        named = args.worlds.split(",")
        unknown = sorted(set(named) - set(dev))
        if unknown:
            parser.error(f"not development worlds: {', '.join(unknown)} (choose from "
                         f"{', '.join(dev)})")
        dev = [name for name in dev if name in named]
    tasks = [(name, i, args.param, values, args.steps, args.test_steps)
             for name in dev for i in range(args.seeds)]
    rows: list[dict[str, Any]] = []
    for done in sweep(_runs, tasks, args.jobs):
        rows += done
        for r in done:
            acc = "n/a" if r["accuracy"] is None else f"{r['accuracy']:.3f}"
            print(f"{r['world']} seed {r['seed']} {args.param}={r['value']}: {acc}, "
                  f"{r['contexts']} contexts (true {r['true']}), {r['seconds']:.1f} s",
                  flush=True)
    for name in dev:
        for value in values:
            group = [r for r in rows if r["world"] == name and r["value"] == value]
            acc = [r["accuracy"] for r in group if r["accuracy"] is not None]
            summary = (f"{statistics.median(acc):.3f} [{min(acc):.3f}, {max(acc):.3f}]"
                       if acc else "n/a")
            right = sum(r["contexts"] == r["true"] for r in group)
            seconds = statistics.median(r["seconds"] for r in group)
            print(f"{name:14s} {args.param}={value}: {summary}, contexts right "
                  f"{right}/{len(group)}, fit {seconds:.1f} s")


if __name__ == "__main__":
    main()
