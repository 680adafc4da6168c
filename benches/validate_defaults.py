"""The defaults against variants of one parameter on the suite's development
worlds only (held-out worlds are refused): training seeds 0-4 scored on the
validation seeds 100-104, the way the defaults were chosen
(``run_suite(..., scored_on="validation")``).

    python benches/validate_defaults.py n_init 10,3 [--worlds paper,map-three] [--jobs 2]

prints one line per run and, per world and value, the median [min, max]
top-level accuracy, how many runs found the true number of contexts, the
median bits per step of next-observation prediction on the validation walk
and the median fit time. Values are integers, floats or words (``n_contexts
auto,1,2``). ``docs/results.md`` quotes its runs for ``n_init`` (10, 3, 5) and
``n_restarts`` (4) in "Fit time", for ``min_dwell`` (50, 100) and
``n_contexts`` (held-out prediction) in "Short walks can over-split".
"""

from __future__ import annotations

import argparse
from functools import partial

from context_discovery import HierarchicalTransitionModel
from context_discovery.errors import InvalidParameterError
from context_discovery.reproduction.baselines import HierarchicalPeer
from context_discovery.reproduction.suite import run_suite, summarize
from context_discovery.worlds.suite import suite_worlds


def _value(text: str) -> int | float | str:
    """A parameter value from the command line: an int, a float or a word."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _variant(param: str, value: object, n_contexts: int) -> HierarchicalPeer:
    """The defaults with ``param=value`` (the true number of contexts unused,
    as for the defaults)."""
    return HierarchicalPeer(HierarchicalTransitionModel(**{param: value}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("param", help="a parameter of HierarchicalTransitionModel")
    parser.add_argument("values", help="comma-separated values, e.g. 10,3 or auto,1,2")
    parser.add_argument("--worlds", default="development",
                        help="comma-separated development worlds (default: all of them)")
    parser.add_argument("--steps", type=int, default=10_000_000, help="training steps")
    parser.add_argument("--test-steps", type=int, default=1_000_000)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    args = parser.parse_args()
    values = [_value(v) for v in args.values.split(",")]
    factories = {f"{args.param}={v}": partial(_variant, args.param, v) for v in values}
    try:
        for make in factories.values():
            make(0).model.check_params()  # a bad parameter fails before any walk
        worlds = (suite_worlds("development") if args.worlds == "development"
                  else suite_worlds(names=args.worlds.split(",")))
        runs = run_suite(worlds, tuple(factories),
                         n_steps=args.steps, test_steps=args.test_steps, seeds=args.seeds,
                         factories=factories, progress=print, n_jobs=args.jobs,
                         scored_on="validation")
    except (InvalidParameterError, TypeError) as error:
        parser.error(str(error))
    for world, methods in summarize(runs).items():
        for name, entry in methods.items():
            acc = entry["accuracy"]
            summary = ("n/a" if acc["median"] is None else
                       f"{acc['median']:.3f} [{acc['min']:.3f}, {acc['max']:.3f}]")
            right = sum(k == entry["contexts_true"] for k in entry["contexts_found"])
            bits = entry["bits_per_step"]
            shown = "" if bits is None else f", {bits:.5f} bits/step"
            print(f"{world:14s} {name}: {summary}, contexts right {right}/"
                  f"{len(entry['contexts_found'])}{shown}, fit {entry['seconds_fit']:.1f} s")


if __name__ == "__main__":
    main()
