"""A context layer on the observations themselves, measured beside the
defaults on development worlds (held-out worlds are refused): what issue
23's design pointer "a candidate on the raw observations" would change.

    python benches/observation_layer.py [--worlds paper,family-0019] [--jobs 2] [--json FILE]
    python benches/observation_layer.py --worlds map-four,family-0000 --from-levels

Per world (training seed 0, 10M steps; scored on a 1M-step walk of the
world's first validation seed, informed steps), the defaults are fitted as
they are; then a layer is fitted on the events of the observations (each
step's observation, numbered as the training walk's distinct values), with
the defaults' own machinery: the same starts (the top level clustered into
``K`` units, random blocks of 200 events), the same number of events EM
reads as below the reference level (250k), the same persistence rule
(``min_dwell`` 30, the held-out gain, the least share, the stay ratio).
It prints the defaults' contexts and accuracy, the observation layer's,
the observation layer from the true contexts at the true ``K``, and which
of the two the defaults' policy across layers would keep (the most
contexts; on a tie the one whose least lasting context lasts the most
steps). ``--from-levels`` also starts the observation layer, for K = 2
.. 6, from the layer of level 0 and of level 3 fitted with that K (its
contexts at the observations' events) and prints its accuracy, stays,
least share and held-out log-likelihood. Not a method of the package: a
diagnosis.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np
from context_grid import fit_capturing_contexts

from context_discovery.errors import InvalidParameterError
from context_discovery.learning.contexts import fit_context_layer, unit_events
from context_discovery.learning.contexts.em import held_out_log_likelihood, split_events
from context_discovery.learning.contexts.selection import (
    HELD_OUT_SHARE,
    MAX_EM_EVENTS,
    MAX_EM_EVENTS_LOW,
    MIN_SHARE,
    best_start,
    reference_level,
    select_contexts,
)
from context_discovery.learning.counting import as_episodes
from context_discovery.learning.metrics import context_accuracy
from context_discovery.learning.prediction import _index
from context_discovery.reproduction.sweep import sweep
from context_discovery.worlds.suite import SUITE, suite_worlds


def _from_levels(events: Any, v: int, captured: dict[str, Any], model: Any, test: Any,
                 test_ids: np.ndarray, test_starts: np.ndarray,
                 accuracy: Any) -> list[dict[str, Any]]:
    """The observation layer for K = 2 .. 6 started from the layer of levels
    0 and 3 fitted with that K (the defaults' starts), EM on the first 80%
    of the events it reads, the rest held out."""
    levels, rows_of, top_level = captured["levels"], captured["rows_of"], captured["top_level"]
    starts, reference = captured["starts"], reference_level(len(captured["levels"]))
    n = min(events.units.shape[0], MAX_EM_EVENTS_LOW)
    n_fit = n - int(n * HELD_OUT_SHARE)
    head, tail = split_events(events, n_fit)
    tail = split_events(tail, n - n_fit)[0]
    test_rows = model.transform(test.episodes)
    out = []
    for level in (lv for lv in (0, 3) if lv < len(levels) - 1):
        row = rows_of(levels, [level])[0]
        level_events = unit_events(row, starts, levels[level].n_units)
        cap = MAX_EM_EVENTS_LOW if level < reference else MAX_EM_EVENTS
        for k in range(2, 7):
            top = rows_of([*levels[:-1], top_level(k)], [-1])[0][level_events.steps]
            layer, cand = best_start(level_events, k, levels[level].n_units, cap,
                                     lambda top=top: top.astype(np.int64))
            init = layer.labels(row, starts)[events.steps[:n_fit]].astype(np.int64)
            obs, obs_cand = fit_context_layer(head, init, k, v, max_events=None)
            out.append({"level": level, "k": k,
                        "level_accuracy": accuracy(layer.labels(test_rows[level], test_starts)),
                        "level_least_dwell": min(cand.dwell),
                        "accuracy": accuracy(obs.labels(test_ids, test_starts)),
                        "least_dwell": min(obs_cand.dwell), "least_share": min(obs_cand.share),
                        "held_out_log_likelihood": held_out_log_likelihood(obs, tail)})
    return out


def measure(name: str, steps: int, from_levels: bool = False) -> dict[str, Any]:
    """The defaults and the observation layer on one development world."""
    world = SUITE[name]
    model, train, test, captured = fit_capturing_contexts(world, steps, 0)
    several = world.n_contexts > 1

    def accuracy(labels: np.ndarray) -> float:
        return (context_accuracy(labels, test.context, test.informed) if several
                else float("nan"))

    # the observations numbered as the model numbers them (its vocabulary of
    # the training walk's distinct values; one it never saw: -1, no event)
    vocabulary = model.vocabulary_
    train_walk, test_walk = as_episodes(train.episodes), as_episodes(test.episodes)
    ids, test_ids = _index(vocabulary, train_walk.symbols), _index(vocabulary, test_walk.symbols)
    v, test_starts = len(vocabulary), test_walk.starts
    events = unit_events(ids, captured["starts"], v)
    levels, rows_of, top_level = captured["levels"], captured["rows_of"], captured["top_level"]
    tops: dict[int, np.ndarray] = {}

    def top_start(k: int) -> np.ndarray:
        if k not in tops:
            tops[k] = rows_of([*levels[:-1], top_level(k)], [-1])[0]
        return tops[k][events.steps].astype(np.int64)

    t = time.perf_counter()
    layer, selection = select_contexts(
        lambda k: best_start(events, k, v, MAX_EM_EVENTS_LOW, lambda: top_start(k)),
        int(model.max_contexts), float(model.min_dwell), MIN_SHARE)
    seconds = time.perf_counter() - t
    kept = model.context_selection_.chosen
    obs = selection.chosen
    obs_wins = (obs.n_contexts, min(obs.dwell_steps)) > (kept.n_contexts, min(kept.dwell_steps))
    out: dict[str, Any] = {
        "world": name, "true_k": world.n_contexts, "n_observations": v,
        "defaults": {"k": model.n_contexts_, "accuracy": accuracy(model.predict(test.episodes)),
                     "least_stay_steps": min(kept.dwell_steps)},
        "observations": {"k": selection.n_contexts,
                         "accuracy": accuracy(layer.labels(test_ids, test_starts)),
                         "least_stay_steps": min(obs.dwell_steps), "reason": selection.reason,
                         "seconds": seconds},
        "kept": "observations" if obs_wins else "defaults",
    }
    if several:
        n = min(events.units.shape[0], MAX_EM_EVENTS_LOW)
        truth = np.asarray(train.context)[events.steps[:n]].astype(np.int64)
        head, _ = split_events(events, n)
        from_truth, _ = fit_context_layer(head, np.where(truth < world.n_contexts, truth, -1),
                                          world.n_contexts, v, max_events=None)
        out["observations_from_truth"] = accuracy(from_truth.labels(test_ids, test_starts))
    if from_levels:
        out["from_levels"] = _from_levels(events, v, captured, model, test, test_ids,
                                          test_starts, accuracy)
    return out


def _line(r: dict[str, Any]) -> str:
    d, o = r["defaults"], r["observations"]
    truth = r.get("observations_from_truth", float("nan"))
    return (f"{r['world']:12s} true {r['true_k']}  defaults {d['k']} {d['accuracy']:.3f}  "
            f"observations {o['k']} {o['accuracy']:.3f} (from the truth {truth:.3f}, "
            f"{r['n_observations']} observations, {o['seconds']:.1f} s)  kept: {r['kept']}")


def _from_level_lines(r: dict[str, Any]) -> list[str]:
    return [f"  from level {f['level']}'s layer of K={f['k']} ({f['level_accuracy']:.3f}, "
            f"least stay {f['level_least_dwell']:.0f} events): {f['accuracy']:.3f}, least "
            f"stay {f['least_dwell']:.0f} events, least share {f['least_share']:.3f}, "
            f"held-out {f['held_out_log_likelihood']:.5f} per event"
            for f in r.get("from_levels", [])]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--worlds", default="development",
                        help="comma-separated development worlds (default: all of them)")
    parser.add_argument("--steps", type=int, default=10_000_000, help="training steps")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--from-levels", action="store_true",
                        help="also start the observation layer from levels 0 and 3's layers")
    parser.add_argument("--json", help="write every world's result to this file")
    args = parser.parse_args()
    try:
        names = ([w.name for w in suite_worlds("development")] if args.worlds == "development"
                 else args.worlds.split(","))
        held_out = [n for n in names if SUITE.split_of(n) != "development"]
        if held_out:
            raise InvalidParameterError(f"held-out worlds are not diagnosed here: {held_out}")
        results = []
        for result in sweep(measure, [(n, args.steps, args.from_levels) for n in names],
                            args.jobs):
            print("\n".join([_line(result), *_from_level_lines(result)]), flush=True)
            results.append(result)
    except (InvalidParameterError, KeyError, TypeError) as error:
        parser.error(str(error))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1, default=float)


if __name__ == "__main__":
    main()
