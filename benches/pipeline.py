"""The whole pipeline in one table: every stage at 1M and 10M steps (100M
with ``--large``, 1e9 with ``--huge``), its time and peak memory, the
scaling exponent of each stage, and the Rust core against the pure-Python
reference in the same run::

    python benches/pipeline.py                      # 1M and 10M steps, about a minute
    python benches/pipeline.py --large --out t.json # also 100M; the table as JSON too
    python benches/pipeline.py --vs 79def21         # this install against a commit

With ``--vs COMMIT`` (or ``--vs PYTHON``, an interpreter in which another
version is installed) every stage runs at 10M steps (``--vs-steps``) in
fresh processes of this install (A) and of the other (B), alternately
A B A B ... ``--repeat`` pairs (default 3), and the table gives each
side's median, the ratio A/B of each pair (median, min, max: pairing keeps
the ratio meaningful when the shared machine's speed drifts) and each
side's peak memory. A commit is built once into a virtual environment
under ``--vs-cache`` (a git worktree of this repository and ``pip
install`` of it: a few minutes). Stages the other version lacks (the
tracker before it existed) show "-". Two stages join the four below in
this mode: ``update`` (one ``tracker.update`` call from Python per step,
1M steps) and ``whole`` (one process that simulates 10M steps, fits the
defaults and transforms another 10M-step walk: its peak resident memory,
the interpreter included).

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
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import context_discovery as cd

STAGES = ("simulate", "fit", "transform", "tracker")
#: The stages of ``--vs``: the four, one update per call, and the whole pipeline's peak.
VS_STAGES = (*STAGES, "update", "whole")
UPDATE_STEPS = 1_000_000  # the update stage's calls (at most)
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


def _prepare(stage: str, n: int, model_path: str) -> Callable[[], object] | None:
    """The stage on ``n`` steps as a call, its input made here (not
    measured), after the same stage on a few thousand steps (one-time costs:
    lazy imports, thread pools); None when this version lacks the stage.
    ``whole`` is not warmed up: its memory is the whole process's."""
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
    if stage == "whole":
        def whole() -> None:
            train = cd.simulate(world, n, seed=0).observations
            model = cd.HierarchicalTransitionModel().fit(train)
            del train
            model.transform(cd.simulate(world, n, seed=1).observations)

        return whole
    model = cd.HierarchicalTransitionModel.load(model_path)
    test = cd.simulate(world, n, seed=1).observations
    if stage == "transform":
        model.transform(test[:5_000])
        return lambda: model.transform(test)
    if not hasattr(model, "tracker"):  # a version before the tracker
        return None
    tracker = model.tracker()
    tracker.update_many(test[:5_000])
    if stage == "update":
        symbols = [int(v) for v in test[:min(n, UPDATE_STEPS)]]

        def update() -> None:
            tracker.reset()
            step = tracker.update
            for v in symbols:
                step(v)

        return update

    def track() -> None:
        tracker.reset()
        for start in range(0, n, CHUNK):
            tracker.update_many(test[start:start + CHUNK])

    return track


def run_stage(stage: str, n: int, model_path: str) -> dict[str, float | None]:
    """In this (fresh) process: prepare, reset the peak mark, run the stage
    once. ``peak_mib``: the process's peak resident memory (``whole``'s
    figure); ``peak_growth_mib``: the stage's own growth."""
    call = _prepare(stage, n, model_path)
    if call is None:
        return {"seconds": None, "peak_growth_mib": None, "peak_mib": None}
    before = _status_kib("VmRSS")
    if stage != "whole":
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    start = time.perf_counter()
    call()
    seconds = time.perf_counter() - start
    peak = _status_kib("VmHWM")
    # the model of transform and tracker (the 10M fit's, or the first), not timed
    if stage == "fit" and (n == MODEL_STEPS or not Path(model_path).exists()):
        FITTED[-1].save(model_path)
    return {"seconds": seconds, "peak_growth_mib": (peak - before) / 1024,
            "peak_mib": peak / 1024}


def run_child(python: str, stage: str, n: int, model_path: str) -> dict[str, Any]:
    """``run_stage`` in a fresh interpreter ``python`` (this script, whichever
    version that interpreter has installed)."""
    out = subprocess.run(
        [python, __file__, "--stage", stage, "--steps", str(n), "--model", model_path],
        check=True, capture_output=True, text=True).stdout
    result: dict[str, Any] = json.loads(out.strip().splitlines()[-1])
    return result


def measure(stage: str, n: int, repeat: int, model_path: str) -> dict[str, Any]:
    """One row: ``run_stage`` in ``repeat`` fresh interpreters; the median
    time and the largest peak."""
    runs = [run_child(sys.executable, stage, n, model_path) for _ in range(repeat)]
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
    from bench_simulate import counting_ns, simulate_ns  # the reference lives in tests/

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


def other_python(vs: str, cache: Path) -> tuple[str, str]:
    """The interpreter of the other side and what it is: ``vs`` itself when it
    is an executable file, else a commit of this repository, installed once
    into ``cache/<hash>/venv`` from a git worktree (its build shown)."""
    if Path(vs).is_file() and os.access(vs, os.X_OK):
        version = subprocess.run([vs, "-c", "import context_discovery as cd; print(cd.__file__)"],
                                 check=True, capture_output=True, text=True).stdout.strip()
        return vs, f"{vs} ({version})"
    root = Path(__file__).resolve().parents[1]
    sha = subprocess.run(["git", "-C", str(root), "rev-parse", "--verify", f"{vs}^{{commit}}"],
                         check=True, capture_output=True, text=True).stdout.strip()
    home = cache / sha
    python = home / "venv" / "bin" / "python"
    if not python.exists():
        print(f"building {sha[:12]} into {home} (once; a few minutes)", file=sys.stderr,
              flush=True)
        home.mkdir(parents=True, exist_ok=True)
        if not (home / "src").exists():
            subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach",
                            str(home / "src"), sha], check=True)
        subprocess.run([sys.executable, "-m", "venv", str(home / "venv.part")], check=True)
        subprocess.run([str(home / "venv.part" / "bin" / "python"), "-m", "pip", "install",
                        "-q", str(home / "src")], check=True)
        (home / "venv.part").rename(home / "venv")  # a half-built venv never counts
    return str(python), f"commit {sha[:12]}"


def _spread(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def compare(python_b: str, n: int, repeat: int, tmp: Path) -> list[dict[str, Any]]:
    """Every stage of :data:`VS_STAGES` at ``n`` steps, this install (A) and
    ``python_b`` (B) alternately, ``repeat`` pairs each; each side fits and
    reads its own model."""
    rows = []
    sides = {"A": (sys.executable, str(tmp / "model-a.npz")),
             "B": (python_b, str(tmp / "model-b.npz"))}
    for stage in VS_STAGES:
        steps = min(n, UPDATE_STEPS) if stage == "update" else n
        runs: dict[str, list[dict[str, Any]]] = {"A": [], "B": []}
        for _ in range(repeat):
            for side, (python, model) in sides.items():
                runs[side].append(run_child(python, stage, n, model))
        row: dict[str, Any] = {"stage": stage, "steps": steps, "runs": repeat}
        for side, results in runs.items():
            seconds = [r["seconds"] for r in results if r["seconds"] is not None]
            row[side] = None if not seconds else {
                "seconds": _spread(seconds),
                "ns_per_step": statistics.median(seconds) / steps * 1e9,
                "peak_mib": max(r["peak_mib"] for r in results),
                "peak_growth_mib": max(r["peak_growth_mib"] for r in results)}
        if row["A"] is not None and row["B"] is not None:
            row["ratio"] = _spread([a["seconds"] / b["seconds"]
                                    for a, b in zip(runs["A"], runs["B"], strict=True)])
        rows.append(row)
        print(f"  {stage}: " + ", ".join(
            f"{side} {row[side]['seconds']['median']:.3f} s" for side in "AB" if row[side]),
            file=sys.stderr, flush=True)
    return rows


def vs_table(rows: list[dict[str, Any]], b_name: str) -> str:
    """The Markdown table of :func:`compare`."""
    def side(r: dict[str, Any] | None, stage: str) -> str:
        if r is None:
            return "-"
        if stage == "update":
            return f"{r['ns_per_step'] / 1000:.2f} us/call"
        return f"{r['seconds']['median']:.3f} s"

    def peak(r: dict[str, Any] | None, stage: str) -> str:
        if r is None:
            return "-"
        return f"{r['peak_mib' if stage == 'whole' else 'peak_growth_mib']:,.0f} MiB"

    lines = [f"A: this install; B: {b_name}. Medians of {rows[0]['runs']} alternating pairs; "
             "the ratio A/B per pair (median [min, max]); memory: the stage's peak growth "
             "(`whole`: the process's peak).", "",
             "| stage | steps | A | B | A/B | A memory | B memory |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        ratio = r.get("ratio")
        cell = "-" if ratio is None else (
            f"**{ratio['median']:.2f}x** [{ratio['min']:.2f}, {ratio['max']:.2f}]")
        lines.append(f"| {r['stage']} | {r['steps']:,} | {side(r['A'], r['stage'])} | "
                     f"{side(r['B'], r['stage'])} | {cell} | {peak(r['A'], r['stage'])} | "
                     f"{peak(r['B'], r['stage'])} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--large", action="store_true", help="also 100M steps")
    parser.add_argument("--huge", action="store_true", help="also 1e9 steps")
    parser.add_argument("--repeat", type=int, default=None,
                        help="runs per stage (default 3 below 100M steps, 1 from 100M)")
    parser.add_argument("--ref-steps", type=int, default=200_000)
    parser.add_argument("--out", type=Path, default=None, help="also write the table as JSON")
    parser.add_argument("--vs", default=None, metavar="COMMIT|PYTHON",
                        help="compare with a commit (built once) or another interpreter")
    parser.add_argument("--vs-steps", type=int, default=MODEL_STEPS,
                        help="steps of every stage with --vs (default 10M)")
    parser.add_argument("--vs-cache", type=Path,
                        default=Path.home() / ".cache" / "context-discovery-bench",
                        help="where --vs COMMIT builds its virtual environment")
    parser.add_argument("--stage", choices=VS_STAGES, help=argparse.SUPPRESS)
    parser.add_argument("--steps", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--model", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.stage is not None:  # a child: one stage, one size
        print(json.dumps(run_stage(args.stage, args.steps, args.model)))
        return
    info = machine()
    print(f"{info['cpu']}, {info['cores']} cores, {info['memory_gib']} GiB; Python "
          f"{info['python']}, numpy {info['numpy']}, context-discovery "
          f"{info['context_discovery']}; {info['date']}", flush=True)
    if args.vs is not None:
        python_b, b_name = other_python(args.vs, args.vs_cache)
        with tempfile.TemporaryDirectory() as tmp:
            vs_rows = compare(python_b, args.vs_steps, args.repeat or 3, Path(tmp))
        print(vs_table(vs_rows, b_name))
        if args.out is not None:
            command = " ".join(["python", "benches/pipeline.py", *(argv or sys.argv[1:])])
            args.out.write_text(json.dumps({"command": command, "machine": info, "vs": b_name,
                                            "rows": vs_rows}, indent=1) + "\n")
        return
    sizes = [1_000_000, 10_000_000] + [LARGE] * args.large + [1_000_000_000] * args.huge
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
