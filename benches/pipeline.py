"""The whole pipeline in one table: every stage at 1M and 10M steps (100M
with ``--large``, 1e9 with ``--huge``), its time and peak memory, the
scaling exponent of each stage, and the Rust core against the pure-Python
reference in the same run::

    python benches/pipeline.py                      # 1M and 10M steps, about a minute
    python benches/pipeline.py --large --out t.json # also 100M; the table as JSON too

Stages, on rooms-world walks (default world and model):

* ``simulate``: ``cd.simulate(world, n, seed=0)``, the whole trajectory;
* ``fit``: ``HierarchicalTransitionModel().fit`` (the defaults) on the
  observations of that walk;
* ``transform``: ``model.transform`` (all levels) of an ``n``-step walk of
  seed 1, with the model fitted on 10M steps (the same model at every size);
* ``tracker``: ``ContextTracker.update_many`` over the same walk, in chunks
  of at most 10M steps (as a stream is fed; each chunk's output dropped).

Every run is a fresh interpreter (this script with ``--stage``) that
prepares the stage's input and runs the stage on a few thousand steps (so
lazy imports and other one-time costs are not timed), then runs it once:
what a user's first large call costs, the kernel's zeroing of fresh pages
included (a process that
repeats a call reuses the pages freed by the previous one and is faster: a
100M-step ``simulate`` took 3.4 s fresh and 0.8 s repeated in one process,
so repeating in one process would make the one-run large sizes look slower
per step than the small ones).

Time: the median of ``--repeat`` runs (default 3 below 100M steps, 1 from
100M on). The scaling exponent is the least-squares slope of log time
against log steps over the sizes run (1: linear).

Memory: before the stage, the kernel's peak-RSS mark is reset (``5`` into
``/proc/self/clear_refs``); ``VmHWM`` after it, minus the resident memory
just before it, is everything the stage holds at its peak, the output
included (numpy, the Rust core and the BLAS alike; the largest over the
runs). tracemalloc would miss the core's and BLAS's allocations, and a
child's ``ru_maxrss`` cannot be reset, so it would include the
preparation's own peak (the walk that the fit's input comes from). Linux
only.

Reference: ``simulate`` and ``transitions`` + ``transition_counts`` of the
core against the pure-Python reference of ``tests/reference/`` on the same ``--ref-steps``
(default 200,000) steps, medians after a warm-up run (``bench_simulate``'s
measurements).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from bench_levels import median_time
from bench_simulate import counting_ns, simulate_ns

import context_discovery as cd

STAGES = ("simulate", "fit", "transform", "tracker")
MODEL_STEPS = 10_000_000  # the model that transform and tracker use is fitted on this many
CHUNK = 10_000_000  # the tracker's chunk
LARGE = 100_000_000  # from here on one run by default
FITTED: list[cd.HierarchicalTransitionModel] = []  # a fit stage's last model


def _status_kib(key: str) -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    raise KeyError(key)


def _prepare(stage: str, n: int, model_path: str) -> Callable[[], object]:
    """The stage on ``n`` steps as a call, its input made here (not
    measured), after the same stage on a few thousand steps (one-time costs:
    lazy imports, thread pools)."""
    world = cd.RoomsWorld()
    if stage == "simulate":
        cd.simulate(world, 5_000, seed=0)
        return lambda: cd.simulate(world, n, seed=0)
    if stage == "fit":
        cd.HierarchicalTransitionModel(n_clusters=(4, 2)).fit(
            cd.simulate(world, 20_000, seed=2).observations)
        train = cd.simulate(world, n, seed=0).observations

        def fit() -> None:
            FITTED.clear()  # the previous run's model is freed first
            FITTED.append(cd.HierarchicalTransitionModel().fit(train))

        return fit
    model = cd.HierarchicalTransitionModel.load(model_path)
    test = cd.simulate(world, n, seed=1).observations
    if stage == "transform":
        model.transform(test[:5_000])
        return lambda: model.transform(test)
    tracker = model.tracker()
    tracker.update_many(test[:5_000])

    def track() -> None:
        tracker.reset()
        for start in range(0, n, CHUNK):
            tracker.update_many(test[start:start + CHUNK])

    return track


def run_stage(stage: str, n: int, model_path: str) -> dict[str, float]:
    """In this (fresh) process: prepare, reset the peak mark, run the stage once."""
    call = _prepare(stage, n, model_path)
    before = _status_kib("VmRSS")
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
    seconds = median_time(call, 1)
    peak = _status_kib("VmHWM")
    if stage == "fit" and n == MODEL_STEPS:  # the model of transform and tracker, not timed
        FITTED[-1].save(model_path)
    return {"seconds": seconds, "peak_growth_mib": (peak - before) / 1024}


def measure(stage: str, n: int, repeat: int, model_path: str) -> dict[str, Any]:
    """One row: ``run_stage`` in ``repeat`` fresh interpreters; the median
    time and the largest peak."""
    runs = [json.loads(subprocess.run(
        [sys.executable, __file__, "--stage", stage, "--steps", str(n), "--model", model_path],
        check=True, capture_output=True, text=True).stdout.strip().splitlines()[-1])
        for _ in range(repeat)]
    seconds = statistics.median(r["seconds"] for r in runs)
    return {"stage": stage, "steps": n, "runs": repeat, "seconds": seconds,
            "ns_per_step": seconds / n * 1e9,
            "peak_growth_mib": max(r["peak_growth_mib"] for r in runs)}


def exponent(rows: list[dict[str, Any]], stage: str) -> float | None:
    """Least-squares slope of log seconds against log steps (None below 2 sizes)."""
    own = [r for r in rows if r["stage"] == stage]
    if len(own) < 2:
        return None
    slope, _ = np.polyfit(np.log([r["steps"] for r in own]), np.log([r["seconds"] for r in own]),
                          1)
    return float(slope)


def reference_ratios(n: int) -> dict[str, dict[str, float]]:
    """ns per step of the core and of the reference on the same ``n`` steps."""
    world = cd.RoomsWorld()
    rust, ref = simulate_ns(world, n, n, 0, 5, 3)
    seq = cd.simulate(world, n, seed=1).observations
    count_rust, count_ref = counting_ns(seq, seq, 5, 3)
    return {"simulate": {"rust_ns": rust, "reference_ns": ref, "ratio": ref / rust},
            "transitions + transition_counts": {"rust_ns": count_rust,
                                                "reference_ns": count_ref,
                                                "ratio": count_ref / count_rust}}


def machine() -> dict[str, Any]:
    """Where and when: CPU, cores, memory, versions, the date."""
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                if line.startswith("model name")), platform.processor())
    mem = int(open("/proc/meminfo").readline().split()[1]) / 2**20
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gib": round(mem, 1),
            "python": platform.python_version(), "numpy": np.__version__,
            "context_discovery": cd.__version__,
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def table(rows: list[dict[str, Any]], exponents: dict[str, float | None],
          ratios: dict[str, dict[str, float]], ref_steps: int) -> str:
    """The Markdown table."""
    lines = ["| stage | steps | time | ns/step | peak memory growth | runs |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['stage']} | {r['steps']:,} | {r['seconds']:.3f} s | "
                     f"{r['ns_per_step']:.2f} | {r['peak_growth_mib']:,.0f} MiB | {r['runs']} |")
    lines += ["", "| stage | scaling exponent (log time vs log steps) |", "|---|---|"]
    lines += [f"| {s} | {'-' if e is None else f'{e:.2f}'} |" for s, e in exponents.items()]
    lines += ["", f"| core vs pure-Python reference, {ref_steps:,} steps | core | reference "
              "| ratio |", "|---|---|---|---|"]
    lines += [f"| {name} | {v['rust_ns']:.2f} ns/step | {v['reference_ns']:,.0f} ns/step | "
              f"{v['ratio']:,.0f}x |" for name, v in ratios.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--large", action="store_true", help="also 100M steps")
    parser.add_argument("--huge", action="store_true", help="also 1e9 steps")
    parser.add_argument("--repeat", type=int, default=None,
                        help="runs per stage (default 3 below 100M steps, 1 from 100M)")
    parser.add_argument("--ref-steps", type=int, default=200_000)
    parser.add_argument("--out", type=Path, default=None, help="also write the table as JSON")
    parser.add_argument("--stage", choices=STAGES, help=argparse.SUPPRESS)
    parser.add_argument("--steps", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--model", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.stage is not None:  # a child: one stage, one size
        print(json.dumps(run_stage(args.stage, args.steps, args.model)))
        return
    sizes = [1_000_000, 10_000_000] + [LARGE] * args.large + [1_000_000_000] * args.huge
    info = machine()
    print(f"{info['cpu']}, {info['cores']} cores, {info['memory_gib']} GiB; Python "
          f"{info['python']}, numpy {info['numpy']}, context-discovery "
          f"{info['context_discovery']}; {info['date']}", flush=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        model_path = str(Path(tmp) / "model.npz")
        for stage in STAGES:  # fit before transform: the 10M fit saves the model
            for n in sizes:
                repeat = args.repeat or (3 if n < LARGE else 1)
                rows.append(measure(stage, n, repeat, model_path))
                print(f"  {stage} {n:,}: {rows[-1]['seconds']:.3f} s", file=sys.stderr,
                      flush=True)
    exponents = {stage: exponent(rows, stage) for stage in STAGES}
    ratios = reference_ratios(args.ref_steps)
    print(table(rows, exponents, ratios, args.ref_steps))
    if args.out is not None:
        command = " ".join(["python", "benches/pipeline.py", *(argv or sys.argv[1:])])
        args.out.write_text(json.dumps({"command": command, "machine": info, "rows": rows,
                                        "exponents": exponents, "reference": ratios},
                                       indent=1) + "\n")


if __name__ == "__main__":
    main()
