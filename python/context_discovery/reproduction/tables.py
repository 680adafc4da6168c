"""Markdown tables from the reports of ``context-discovery reproduce``, so
that the numbers quoted in the README and the docs are generated from the
``report.json`` files and never copied by hand.

``python -m context_discovery.reproduction.tables RESULTS_DIR`` prints the
table of the paper's experiments (from the reports of ``fourrooms``,
``fourrooms-partial``, ``rooms``, ``rooms-alt`` and ``continuous`` found in
``RESULTS_DIR``) and, when ``RESULTS_DIR/suite/report.json`` exists, the
suite's summary (one row a world). A report that is missing is left out of
the table; a report of another schema raises :class:`FileFormatError`.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import FileFormatError

__all__ = ["format_range", "load_report", "paper_table", "suite_table", "main"]

#: The paper's experiments, in the order of the table.
PAPER_EXPERIMENTS = ("fourrooms", "fourrooms-partial", "rooms", "rooms-alt", "continuous")


def format_range(entry: Mapping[str, Any] | None, digits: int = 3) -> str:
    """``{"median": m, "min": a, "max": b}`` as ``"m [a, b]"`` (``"n/a"`` for
    None or a median that is None)."""
    if entry is None or entry.get("median") is None:
        return "n/a"
    return (f"{entry['median']:.{digits}f} [{entry['min']:.{digits}f}, "
            f"{entry['max']:.{digits}f}]")


def load_report(path: Path) -> dict[str, Any]:
    """One ``report.json``, checked to be a report of ``reproduce``.

    Raises
    ------
    FileFormatError
        When the file is not JSON or has no ``experiment`` and ``summary``.
    """
    try:
        report = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise FileFormatError(f"{path}: not a readable report.json ({err})") from None
    if not isinstance(report, dict) or not {"experiment", "summary"} <= report.keys():
        raise FileFormatError(f"{path}: not a report of context-discovery reproduce "
                              f"(no 'experiment' and 'summary' fields)")
    return report


def _reports(results: Path, names: Sequence[str]) -> dict[str, dict[str, Any]]:
    found = {}
    for name in names:
        path = results / name / "report.json"
        if path.is_file():
            found[name] = load_report(path)
    return found


def _markdown(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _rooms_rows(name: str, summary: Mapping[str, Any], label: str) -> list[list[str]]:
    ours, paper = summary["default"], summary.get("paper", {})
    return [
        [f"{label}: the context found, held-out accuracy on informed steps (`{name}`)",
         format_range(ours["top_accuracy_informed"]),
         format_range(paper.get("top_accuracy_informed"))],
        [f"{label}: bits per step, flat -> given the context",
         f"{ours['top_bits_flat']['median']:.3f} -> {ours['top_bits_conditioned']['median']:.3f}",
         (f"{paper['top_bits_flat']['median']:.3f} -> "
          f"{paper['top_bits_conditioned']['median']:.3f}") if paper else "n/a"],
    ]


def paper_table(results: Path) -> str:
    """The table of the paper's experiments from the reports under ``results``:
    one row a headline number, the defaults beside the paper's settings."""
    reports = _reports(results, PAPER_EXPERIMENTS)
    rows: list[list[str]] = []
    if "fourrooms" in reports:
        s = reports["fourrooms"]["summary"]
        rows.append(["four rooms, fully observable: ARI of 4 spectral clusters (`fourrooms`)",
                     f"{s['ari_states']:.3f}", f"{s['variants']['paper/agglomerative']:.3f}"])
    if "fourrooms-partial" in reports:
        s = reports["fourrooms-partial"]["summary"]
        rows.append(["four rooms, 3x3 views: flat spectral clusters, ARI (`fourrooms-partial`)",
                     f"{s['flat_ari']['njw']:.3f}", f"{s['flat_ari']['paper']:.3f}"])
        rows.append(["... the hierarchy's top level (4 units), ARI / accuracy",
                     f"{s['hierarchy_top_ari']:.3f} / {s['hierarchy_top_accuracy']:.3f}", ""])
    if "rooms" in reports:
        rows += _rooms_rows("rooms", reports["rooms"]["summary"], "rooms world (y / s)")
    if "rooms-alt" in reports:
        rows += _rooms_rows("rooms-alt", reports["rooms-alt"]["summary"], "rooms world (T / L)")
    if "continuous" in reports:
        s = reports["continuous"]["summary"]
        for config, entry in s.items():
            if isinstance(entry, Mapping) and "accuracy" in entry:
                rows.append([f"continuous range sensor ({config}): the context found, "
                             f"accuracy on in-room steps (`continuous`)",
                             format_range(entry["accuracy"]), ""])
    return _markdown(["experiment", "defaults", "paper's settings"], rows)


def suite_table(report: Mapping[str, Any], method: str = "defaults",
                reference: str | None = "ceiling", split: bool = True) -> str:
    """The suite's summary: one row a world (its split when ``split``),
    ``method``'s median [min, max] accuracy, the reference's (when the report
    has it) and the contexts found on each seed against the true number."""
    rows = []
    for world, methods in report["summary"].items():
        entry = methods.get(method)
        if entry is None:
            continue
        row = [world, *([entry["split"]] if split else []), str(entry["contexts_true"]),
               format_range(entry["accuracy"])]
        if reference is not None:
            ref = methods.get(reference)
            row.append(format_range(ref["accuracy"]) if ref else "n/a")
        found = entry["contexts_found"]
        right = sum(k == entry["contexts_true"] for k in found)
        row.append(f"{right} of {len(found)} ({', '.join(map(str, found))})")
        rows.append(row)
    header = ["world", *(["split"] if split else []), "contexts", method]
    if reference is not None:
        header.append(reference)
    header.append("contexts right (found)")
    return _markdown(header, rows)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m context_discovery.reproduction.tables RESULTS_DIR``."""
    parser = argparse.ArgumentParser(
        prog="python -m context_discovery.reproduction.tables",
        description="Markdown tables from the report.json files of context-discovery reproduce.")
    parser.add_argument("results", type=Path, help="the --out directory of reproduce")
    parser.add_argument("--suite", type=Path, default=None,
                        help="the suite's report.json (default: RESULTS/suite/report.json)")
    args = parser.parse_args(argv)
    try:
        print(paper_table(args.results))
        suite_path = args.suite or args.results / "suite" / "report.json"
        if suite_path.is_file():
            report = load_report(suite_path)
            summary = report["summary"].values()
            has_reference = any("ceiling" in m for m in summary)
            splits = {e["split"] for m in summary for e in m.values()}
            print()
            print(suite_table(report, reference="ceiling" if has_reference else None,
                              split=len(splits) > 1))
    except FileFormatError as err:
        print(f"tables: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
