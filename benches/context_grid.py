"""Every candidate the context layer could keep, on one development world:
the defaults' levels are fitted once, then on the events of levels 0, 3 and
5, EM is run for K = 1 .. 6 from each start the defaults use (the top level
clustered into K units, random persistent blocks of 20 and 200 events) and,
for the true K, from the true contexts. Each row prints the training
log-likelihood per event, the least and largest mean stay in steps, the
least share and the accuracy on the informed steps of a 1M-step walk of the
world's first validation seed; ``--json`` keeps them (the tables of
docs/results.md, "The context model", were read off these).

    python benches/context_grid.py fourrooms --steps 10000000 --json grid.json

Development worlds only (a held-out family draw is refused): this is the
diagnosis the context model's constants were chosen on, not a result.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from typing import Any

import numpy as np

from context_discovery import HierarchicalTransitionModel
from context_discovery.errors import InvalidParameterError
from context_discovery.learning import hierarchy
from context_discovery.learning.contexts import fit_context_layer, unit_events
from context_discovery.learning.contexts.selection import (
    MAX_EM_EVENTS,
    MAX_EM_EVENTS_LOW,
    RANDOM_START_BLOCKS,
    random_blocks,
    reference_level,
)
from context_discovery.learning.metrics import context_accuracy
from context_discovery.worlds.suite import SUITE


def fit_capturing_contexts(world: Any, steps: int, seed: int
                           ) -> tuple[HierarchicalTransitionModel, Any, Any, dict[str, Any]]:
    """The defaults fitted on ``steps`` steps of the world's training seed
    ``seed`` (an index), a 1M-step walk of its first validation seed, and
    the inputs of the fit's contexts stage (``levels``, ``starts``,
    ``rows_of``, ``top_level``)."""
    captured: dict[str, Any] = {}
    real = hierarchy.fit_contexts

    def spy(settings, levels, starts, rows_of, top_level):  # type: ignore[no-untyped-def]
        captured.update(levels=levels, starts=starts, rows_of=rows_of, top_level=top_level)
        return real(settings, levels, starts, rows_of, top_level)

    hierarchy.fit_contexts = spy  # the defaults' own inputs of the contexts stage
    try:
        train = world.walk(steps, world.train_seeds[seed])
        test = world.walk(1_000_000, world.validation_seeds[0])
        model = HierarchicalTransitionModel().fit(train.episodes)
    finally:
        hierarchy.fit_contexts = real
    return model, train, test, captured


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("world", help="a development world of the suite")
    parser.add_argument("--steps", type=int, default=10_000_000, help="training steps")
    parser.add_argument("--seed", type=int, default=0, help="index of the training seed")
    parser.add_argument("--json", help="write every candidate to this file")
    args = parser.parse_args()
    world = SUITE[args.world]
    if SUITE.split_of(args.world) != "development":
        raise InvalidParameterError(f"{args.world} is a held-out world: not diagnosed here")
    model, train, test, captured = fit_capturing_contexts(world, args.steps, args.seed)
    levels = captured["levels"]
    rows = captured["rows_of"](levels, list(range(len(levels))))
    test_rows = model.transform(test.episodes)
    print(f"{args.world}: defaults {model.n_contexts_} context(s): "
          f"{model.context_selection_.reason}")
    out: dict[str, Any] = {"world": args.world, "steps": args.steps, "seed": args.seed,
                           "true_k": world.n_contexts, "fits": []}
    tops: dict[int, np.ndarray] = {}
    reference = reference_level(len(levels))
    for level in [lv for lv in (0, 3, 5) if lv < len(levels) - 1]:
        v = levels[level].n_units
        events = unit_events(rows[level], captured["starts"], v)
        cap = MAX_EM_EVENTS_LOW if level < reference else MAX_EM_EVENTS
        n = events.units.shape[0]
        for k in range(1, 7):
            starts: dict[str, np.ndarray] = {}
            if k == 1:
                starts["one"] = np.zeros(n, dtype=np.int64)
            else:
                if k not in tops:
                    tops[k] = captured["rows_of"]([*levels[:-1], captured["top_level"](k)],
                                                  [-1])[0]
                starts["top"] = tops[k][events.steps].astype(np.int64)
                for block in RANDOM_START_BLOCKS:
                    starts[f"b{block}"] = random_blocks(n, k, block)
                if k == world.n_contexts:
                    truth = np.asarray(train.context)[events.steps].astype(np.int64)
                    starts["truth"] = np.where(truth < k, truth, -1)
            for name, init in starts.items():
                t = time.perf_counter()
                layer, cand = fit_context_layer(events, init, k, v, max_events=cap)
                layer = replace(layer, level=level)
                acc = (context_accuracy(layer.labels(test_rows[level], None), test.context,
                                        test.informed) if world.n_contexts > 1 else float("nan"))
                out["fits"].append({"level": level, "k": k, "start": name, "n_events": n,
                                    "ll": cand.log_likelihood, "dwell": cand.dwell,
                                    "dwell_steps": cand.dwell_steps, "share": cand.share,
                                    "acc": acc})
                print(f"  level {level} K={k} {name:5s} log-likelihood "
                      f"{cand.log_likelihood:.5f}, stays {min(cand.dwell_steps):.0f}-"
                      f"{max(cand.dwell_steps):.0f} steps ({min(cand.dwell):.0f} events), "
                      f"least share {min(cand.share):.3f}, accuracy {acc:.3f} "
                      f"({time.perf_counter() - t:.1f} s)", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, default=float)


if __name__ == "__main__":
    main()
