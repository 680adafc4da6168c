"""Peak memory of fitting and transforming a long rooms walk given as chunks,
against the one-shot call on the same walk.

Each mode runs in a fresh interpreter (run one at a time: the one-shot mode
of 100M steps takes several GB)::

    python benches/bench_chunks.py --mode chunks --chunks 10 --chunk-steps 10000000
    python benches/bench_chunks.py --mode oneshot --chunks 10 --chunk-steps 10000000

The walk is ``--chunks`` rooms-world walks of ``--chunk-steps`` steps, chunk
``i`` simulated with seed ``i`` (from the world's start cell: the rooms
regenerate with the seed, so the previous chunk's last cell may be taken; uint16
observations, as :func:`~context_discovery.simulate` returns them).
``chunks`` fits :class:`~context_discovery.Chunks` of a function that
simulates each chunk again whenever the chunks are read (the walk is never
held whole); ``oneshot`` joins the chunks into one array and fits that.
Both then transform (all levels, or ``--levels -1``) and print one JSON line:
seconds of fit and transform, the peak resident memory of the process
(``resource.getrusage``), and a checksum of the units and restart scores, so
that the two modes can be compared.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from collections.abc import Iterator

import numpy as np

import context_discovery as cd


def walk(n_chunks: int, chunk_steps: int) -> Iterator[np.ndarray]:
    """The chunks of the walk, simulated one after the other."""
    world = cd.RoomsWorld()
    for i in range(n_chunks):
        yield cd.simulate(world, chunk_steps, seed=i).observations


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mode", choices=("chunks", "oneshot"), required=True)
    ap.add_argument("--chunks", type=int, default=10)
    ap.add_argument("--chunk-steps", type=int, default=10_000_000)
    ap.add_argument("--levels", type=int, nargs="*", default=None)
    args = ap.parse_args(argv)
    observations: object
    if args.mode == "chunks":
        observations = cd.Chunks(lambda: walk(args.chunks, args.chunk_steps))
    else:
        observations = np.concatenate(list(walk(args.chunks, args.chunk_steps)))
    model = cd.HierarchicalTransitionModel()
    t0 = time.perf_counter()
    model.fit(observations)  # type: ignore[arg-type]
    t1 = time.perf_counter()
    units = model.transform(observations, levels=args.levels)  # type: ignore[arg-type]
    t2 = time.perf_counter()
    pieces = [units] if isinstance(units, np.ndarray) else units
    print(json.dumps({
        "mode": args.mode, "steps": args.chunks * args.chunk_steps,
        "fit_seconds": round(t1 - t0, 2), "transform_seconds": round(t2 - t1, 2),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
        "units_checksum": sum(int(u.sum(dtype=np.int64)) for u in pieces),
        "restart_scores": model.restart_scores_.tolist(),
    }))


if __name__ == "__main__":
    main(sys.argv[1:])
