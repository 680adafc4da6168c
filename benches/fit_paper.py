"""Fit the defaults on a 10M-step walk of the paper's world (seed 0), the
walk read from a file so that only the fit differs between two installs::

    python benches/fit_paper.py --walk /tmp/paper10m.npy   # writes the walk first if missing

Time it as whole processes, this install against an older one, in
alternating pairs (docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import context_discovery as cd


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--walk", type=Path, default=Path("paper10m.npy"))
    parser.add_argument("--steps", type=int, default=10_000_000)
    args = parser.parse_args()
    if not args.walk.exists():
        np.save(args.walk, cd.simulate(cd.RoomsWorld(), args.steps, seed=0).observations)
    model = cd.HierarchicalTransitionModel().fit(np.load(args.walk))
    print(model.n_contexts_)


if __name__ == "__main__":
    main()
