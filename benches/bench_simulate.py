"""Time the Rust-backed simulator and counting against the pure-Python reference.

Run after installing the package (``pip install .`` or ``maturin develop --release``)::

    python benches/bench_simulate.py            # defaults below
    python benches/bench_simulate.py --quick    # smaller sizes, a smoke test

Prints, for the rooms world (the paper's experiment, default parameters):

* ns per step of ``context_discovery.simulate`` (``--rust-steps``, default 10M)
  and of the pure-Python reference's ``simulate`` (``tests/reference/``; ``--ref-steps``, default
  200k), medians over ``--repeats`` runs, and their ratio;
* ms for ``counting.transitions`` + ``counting.transition_counts`` on the
  observations of a ``--count-symbols`` (default 10M) step walk, and the
  reference's ns per symbol on a shorter prefix;
* ns per step of the same walk filled into arrays whose pages were
  already written (``--rust-steps``, alternately with fresh arrays, as
  ``simulate`` makes them): what the first write to each page costs;
* the peak resident memory (``resource.getrusage``) of a fresh interpreter
  that runs one ``--rust-steps`` simulate, and the number of unique
  observations and transitions of that walk (the paper reports 46 and 376).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from bench_levels import median_time

import context_discovery as cd
from context_discovery import counting

# the pure-Python reference lives with the tests (it is not installed)
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import reference  # noqa: E402


def simulate_ns(world: cd.RoomsWorld, rust_steps: int, ref_steps: int, seed: int,
                repeats: int, ref_repeats: int) -> tuple[float, float]:
    """ns per step of ``cd.simulate`` (``rust_steps``) and of the pure-Python
    ``reference.simulate`` (``ref_steps``), medians of a few runs."""
    rust_s = median_time(lambda: cd.simulate(world, rust_steps, seed=seed), repeats, warmup=True)
    ref_s = median_time(lambda: reference.simulate(world, ref_steps, seed=seed), ref_repeats,
                        warmup=True)
    return rust_s / rust_steps * 1e9, ref_s / ref_steps * 1e9


def fresh_and_touched_ns(world: cd.RoomsWorld, steps: int, seed: int,
                         repeats: int) -> tuple[float, float]:
    """ns per step of the walk filling fresh arrays (``np.empty``, as
    ``simulate`` does) and arrays whose pages were written before, run
    alternately, medians: the difference is the cost of first-touch page
    faults."""
    from context_discovery.worlds.simulation import CHUNK_STEPS, _empty_trajectory, _walker

    def fill(touched: bool) -> float:
        walker = _walker(world, "neighborhood", None, seed)
        traj = _empty_trajectory(world, steps, seed, "neighborhood")
        arrays = (traj.observations, traj.positions, traj.context, traj.room_ids)
        if touched:
            for a in arrays:
                a.fill(0)
        start = time.perf_counter()
        for a in range(0, steps, CHUNK_STEPS):
            walker.fill(*(x[a:a + CHUNK_STEPS] for x in arrays))
        return time.perf_counter() - start

    fill(False)
    times: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(repeats):
        for touched in (False, True):
            times[touched].append(fill(touched))
    return (float(np.median(times[False])) / steps * 1e9,
            float(np.median(times[True])) / steps * 1e9)


def counting_ns(seq: np.ndarray, short: np.ndarray, repeats: int,
                ref_repeats: int) -> tuple[float, float]:
    """ns per symbol of ``transitions`` + ``transition_counts`` on ``seq``
    (the core) and of the reference's on ``short``."""

    def count(module: Any, symbols: np.ndarray) -> None:
        nodes, pairs = module.transitions(symbols)
        module.transition_counts(nodes, len(pairs))

    rust_s = median_time(lambda: count(counting, seq), repeats, warmup=True)
    ref_s = median_time(lambda: count(reference, short), ref_repeats, warmup=True)
    return rust_s / len(seq) * 1e9, ref_s / len(short) * 1e9


PEAK_RSS_SCRIPT = """
import json, resource, sys
import context_discovery as cd

def status_kib(key):
    # This process's own figures (Linux); None elsewhere.
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        return None

world = cd.RoomsWorld()
rss_before = status_kib("VmRSS")
traj = cd.simulate(world, int(sys.argv[1]), seed=int(sys.argv[2]))
print(json.dumps({"rss_before_kib": rss_before,
                  "maxrss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                  "hwm_kib": status_kib("VmHWM"),
                  "array_bytes": sum(a.nbytes for a in (traj.observations, traj.positions,
                                                        traj.context, traj.room_ids)),
                  "rooms": int(traj.room_ids.max()) + 1}))
"""


def peak_rss(n_steps: int, seed: int) -> dict:
    """Peak RSS of a fresh interpreter running one ``simulate`` of ``n_steps``.

    Call it before this process holds large arrays: on Linux a child's
    ``ru_maxrss`` starts from its parent's RSS at the fork (it survives
    ``exec``), so it is reported beside ``VmHWM``, the child's own peak.
    """
    out = subprocess.run(
        [sys.executable, "-c", PEAK_RSS_SCRIPT, str(n_steps), str(seed)],
        check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rust-steps", type=int, default=10_000_000)
    parser.add_argument("--ref-steps", type=int, default=200_000)
    parser.add_argument("--count-symbols", type=int, default=10_000_000)
    parser.add_argument("--ref-count-symbols", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="small sizes, one repeat")
    args = parser.parse_args(argv)
    if args.quick:
        args.rust_steps, args.ref_steps = 1_000_000, 20_000
        args.count_symbols, args.ref_count_symbols, args.repeats = 1_000_000, 20_000, 1

    world = cd.RoomsWorld()
    print(f"context-discovery {cd.__version__}, Python {sys.version.split()[0]}, "
          f"numpy {np.__version__}")
    print(f"world: {world!r}")
    print(f"medians over {args.repeats} runs (after one warm-up run)\n")

    # --- memory first, while this process is still small (see peak_rss) ---------------
    rss = peak_rss(args.rust_steps, args.seed)
    mib = 1 / 1024
    print(f"peak RSS of one {args.rust_steps:,}-step simulate in a fresh interpreter")
    if rss["rss_before_kib"] is not None:
        print(f"  before simulate (after import)  {rss['rss_before_kib'] * mib:8.1f} MiB")
    print(f"  peak, getrusage ru_maxrss       {rss['maxrss_kib'] * mib:8.1f} MiB")
    if rss["hwm_kib"] is not None:
        print(f"  peak, /proc VmHWM               {rss['hwm_kib'] * mib:8.1f} MiB")
    print(f"  (trajectory arrays {rss['array_bytes'] / 2**20:.1f} MiB, {rss['rooms']} rooms)\n")

    # --- simulate ---------------------------------------------------------------------
    ref_repeats = max(1, min(args.repeats, 3))
    rust_ns, ref_ns = simulate_ns(world, args.rust_steps, args.ref_steps, args.seed,
                                  args.repeats, ref_repeats)
    print("simulate, rooms world, neighborhood observations")
    print(f"  rust       {args.rust_steps:>12,} steps  {rust_ns * args.rust_steps / 1e6:10.1f} ms"
          f"  {rust_ns:10.2f} ns/step")
    print(f"  reference  {args.ref_steps:>12,} steps  {ref_ns * args.ref_steps / 1e6:10.1f} ms  "
          f"{ref_ns:10.2f} ns/step")
    print(f"  ratio reference / rust: {ref_ns / rust_ns:,.0f}x")
    fresh_ns, touched_ns = fresh_and_touched_ns(world, args.rust_steps, args.seed, args.repeats)
    print(f"  the walk into fresh arrays {fresh_ns:.2f} ns/step, into arrays already written "
          f"{touched_ns:.2f} ns/step (first-touch page faults: {fresh_ns - touched_ns:.2f})\n")

    # --- counting ---------------------------------------------------------------------
    seq = cd.simulate(world, args.count_symbols, seed=args.seed + 1).observations
    short = seq[: args.ref_count_symbols]
    count_ns, count_ref_ns = counting_ns(seq, short, args.repeats, ref_repeats)
    count_s, count_ref_s = count_ns * len(seq) / 1e9, count_ref_ns * len(short) / 1e9
    nodes, pairs = counting.transitions(seq)
    print(f"transitions + transition_counts ({len(pairs)} nodes)")
    print(f"  rust       {len(seq):>12,} symbols {count_s * 1e3:10.1f} ms  "
          f"{count_ns:10.2f} ns/symbol")
    print(f"  reference  {len(short):>12,} symbols {count_ref_s * 1e3:10.1f} ms  "
          f"{count_ref_ns:10.2f} ns/symbol")
    print(f"  ratio reference / rust: {count_ref_ns / count_ns:,.0f}x\n")

    # --- the walk's alphabet ------------------------------------------------------------
    walk = cd.simulate(world, args.rust_steps, seed=args.seed).observations
    n_obs = len(np.unique(walk))
    n_trans = len(counting.transitions(walk)[1])
    print(f"{args.rust_steps:,}-step walk: {n_obs} unique observations, {n_trans} unique "
          "transitions (paper: 46 and 376)")


if __name__ == "__main__":
    main()
