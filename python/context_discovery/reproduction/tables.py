"""Markdown tables from the reports of ``context-discovery reproduce``, so
that the numbers quoted in the README and the docs are generated from the
``report.json`` files and never copied by hand.

``python -m context_discovery.reproduction.tables RESULTS_DIR`` prints the
table of the paper's experiments (from the reports of ``fourrooms``,
``fourrooms-partial``, ``rooms``, ``rooms-alt`` and ``continuous`` found in
``RESULTS_DIR``) and, when ``RESULTS_DIR/suite/report.json`` exists, the
suite's summary (one row a world). With ``--page PAGE`` it writes instead a
whole docs page (:func:`results_page`): those two tables, then every
experiment's own tables (per configuration, per seed, per level), and the
suite's (and the peers') per world, seed and method, development and
held-out worlds apart, each under the command that made its report and the
page's own command at the top. Timings are left out, so the page changes
only when a number does. A report that is missing is left out; a report of
another schema raises :class:`FileFormatError`.
"""

from __future__ import annotations

import argparse
import json
import shlex
import statistics
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from ..errors import FileFormatError
from ..files import atomic_write

__all__ = ["format_range", "load_report", "paper_table", "suite_table", "target_table",
           "meets_target", "worlds_label", "results_page", "main", "TARGET_MEDIAN_GAP",
           "TARGET_MIN_GAP"]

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


#: Issue 23's targets against a world's ceiling: the median accuracy at
#: least the ceiling's median minus the first, the minimum at least it minus
#: the second.
TARGET_MEDIAN_GAP, TARGET_MIN_GAP = 0.02, 0.08


def meets_target(entry: Mapping[str, Any], ceiling: Mapping[str, Any] | None) -> bool | None:
    """Whether ``entry`` (a method's summary on one world) meets the targets
    against ``ceiling``'s (None: no ceiling or no informed step; then the
    contexts found decide)."""
    acc = entry["accuracy"]
    ref = None if ceiling is None else ceiling["accuracy"]
    if not acc or acc.get("median") is None or not ref or ref.get("median") is None:
        found = entry["contexts_found"]
        return all(k == entry["contexts_true"] for k in found) if found else None
    return bool(acc["median"] >= ref["median"] - TARGET_MEDIAN_GAP
                and acc["min"] >= ref["median"] - TARGET_MIN_GAP)


def _target(entry: Mapping[str, Any], ceiling: Mapping[str, Any] | None) -> str:
    met = meets_target(entry, ceiling)
    return "n/a" if met is None else ("yes" if met else "no")


def suite_table(report: Mapping[str, Any], method: str = "defaults",
                reference: str | None = "ceiling", split: bool = True) -> str:
    """The suite's summary: one row a world (its split when ``split``),
    ``method``'s median [min, max] accuracy, the reference's (when the report
    has it), whether the targets against it are met (:func:`meets_target`)
    and the contexts found on each seed against the true number."""
    rows = []
    for world, methods in report["summary"].items():
        entry = methods.get(method)
        if entry is None:
            continue
        row = [world, *([entry["split"]] if split else []), str(entry["contexts_true"]),
               format_range(entry["accuracy"])]
        if reference is not None:
            ref = methods.get(reference)
            row += [format_range(ref["accuracy"]) if ref else "n/a", _target(entry, ref)]
        found = entry["contexts_found"]
        right = sum(k == entry["contexts_true"] for k in found)
        row.append(f"{right} of {len(found)} ({', '.join(map(str, found))})")
        rows.append(row)
    header = ["world", *(["split"] if split else []), "contexts", method]
    if reference is not None:
        header += [reference, "target"]
    header.append("contexts right (found)")
    return _markdown(header, rows)


def target_table(reports: Sequence[Mapping[str, Any]], method: str = "defaults") -> str:
    """One row per suite report (a set of worlds): how many worlds meet the
    targets against their ceiling (:func:`meets_target`) and in how many
    runs the number of contexts found is right."""
    rows = []
    for report in reports:
        entries = [(m[method], m.get("ceiling")) for m in report["summary"].values()
                   if method in m]
        met = [meets_target(e, c) for e, c in entries]
        found = [(k, e["contexts_true"]) for e, _ in entries for k in e["contexts_found"]]
        right = sum(k == true for k, true in found)
        rows.append([worlds_label(report), str(len(entries)),
                     f"{sum(m is True for m in met)} of {len(entries)}",
                     f"{right} of {len(found)} ({right / max(len(found), 1):.0%})"])
    return _markdown(["worlds", "count", "median >= ceiling - 0.02, min >= ceiling - 0.08",
                      "contexts right"], rows)


def worlds_label(report: Mapping[str, Any]) -> str:
    """What a suite report's worlds are: the named worlds, the family's
    development draws, its held-out draws (or a mix)."""
    names = list(report["summary"])
    family = [n.startswith("family-") for n in names]
    splits = {e["split"] for m in report["summary"].values() for e in m.values()}
    if not any(family):
        return "named worlds"
    if all(family):
        return ("family, held-out draws" if splits == {"held-out"} else
                "family, development draws" if splits == {"development"} else "family draws")
    return "named worlds and family draws"


# ------------------------------------------------------------ the results page
#: The suite's experiments, in the order of the page.
SUITE_EXPERIMENTS = ("suite", "peers")

#: Each experiment's section title.
_TITLES = {"fourrooms": "Four rooms, fully observable",
           "fourrooms-partial": "Four rooms, 3x3 views",
           "rooms": "The rooms world", "rooms-alt": "The rooms world with other shapes",
           "continuous": "A continuous range sensor", "suite": "The world suite",
           "peers": "The peers on the world suite"}

#: The splits of the suite's worlds, in the order of the page.
_SPLITS = (("development", "development worlds"), ("held-out", "held-out worlds"))


def _num(value: float | None, digits: int = 3) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def _spread(values: Sequence[float | None]) -> dict[str, float] | None:
    """Median, min and max of the known values (for :func:`format_range`)."""
    known = [v for v in values if v is not None]
    if not known:
        return None
    return {"median": statistics.median(known), "min": min(known), "max": max(known)}


def _median(values: Sequence[float | None]) -> float | None:
    spread = _spread(values)
    return None if spread is None else spread["median"]


def _seeds(seeds: Sequence[int]) -> str:
    return ", ".join(map(str, seeds))


def _fourrooms(report: Mapping[str, Any]) -> list[str]:
    c, s, n = report["configuration"], report["summary"], report["counts"]
    return [f"A walk of {c['n_steps']:,} steps (seed {c['seed']}) observed by position: "
            f"{n['n_states']} states, {n['unique_transitions']} transitions; "
            f"{c['n_clusters']} spectral clusters in {c['n_components']} dimensions against "
            f"the rooms, scored {c['scored']}.",
            _markdown(["embedding / clustering", "ARI"],
                      [[f"`{k}`", _num(v)] for k, v in s["variants"].items()])]


def _fourrooms_partial(report: Mapping[str, Any]) -> list[str]:
    c, s, n = report["configuration"], report["summary"], report["counts"]
    events = n["events_per_level"]
    levels = [[str(i), str(lv["n_units"]), f"{events[i]:,}", _num(lv["ari"]), _num(lv["nmi"]),
               _num(lv["purity"]), _num(lv["accuracy"])]
              for i, lv in enumerate(report["metrics"]["hierarchy"]["levels"])]
    return [f"Trained on {c['n_steps']:,} steps (seed {c['seed']}), scored on a held-out walk "
            f"(seed {c['test_seed']}): {n['unique_observations']} distinct views, "
            f"{n['unique_transitions']} transitions. Flat spectral clustering of the views "
            f"({c['flat']['n_clusters']} clusters) against the rooms:",
            _markdown(["embedding", "ARI", "accuracy"],
                      [[f"`{k}`", _num(v), _num(s["flat_accuracy"][k])]
                       for k, v in s["flat_ari"].items()]),
            f"The hierarchy ({', '.join(map(str, c['hierarchy']['n_clusters']))} clusters), "
            f"per level (events: in the training walk):",
            _markdown(["level", "units", "events", "ARI", "NMI", "purity", "accuracy"], levels)]


def _level_rows(runs: Sequence[Mapping[str, Any]]) -> list[list[str]]:
    """One row a level (the context layer's last, when the model has one),
    medians over the runs (seeds)."""
    layered = runs[0]["params"].get("n_contexts") is not None
    depth = max(len(r["levels"]) for r in runs)
    rows = []
    for i in range(depth):
        found = [r["levels"][i] for r in runs if i < len(r["levels"])]
        events = _median([lv["n_events"] for lv in found])
        rows.append([
            "contexts" if layered and i == depth - 1 else str(i), str(found[0]["n_units"]),
            "n/a" if events is None else f"{events:,.0f}",
            format_range(_spread([lv["purity_informed"] for lv in found])),
            format_range(_spread([lv["accuracy_informed"] for lv in found])),
            _num(_median([(lv.get("bits") or {}).get("conditioned") for lv in found])),
        ])
    return rows


def _rooms(report: Mapping[str, Any]) -> list[str]:
    c, s = report["configuration"], report["summary"]
    configs = report["metrics"]["configs"]
    keys = ("top_accuracy_informed", "top_accuracy_inroom", "top_accuracy_informed_strict",
            "top_coverage_informed")
    summary = [[f"`{name}`", *(format_range(entry[k]) for k in keys),
                f"{_num(entry['top_bits_flat']['median'])} -> "
                f"{_num(entry['top_bits_conditioned']['median'])}"]
               for name, entry in s.items()]
    per_seed = [[f"`{name}`", str(r["train_seed"]), str(r["test_seed"]), str(r["n_observations"]),
                 str(r["n_transitions"]), str(r["n_rooms_train"]),
                 _num(r["top_accuracy_informed"]), _num(r["top_accuracy_inroom"]),
                 _num(r["top_coverage_informed"])]
                for name, cfg in configs.items() for r in cfg["runs"]]
    out = [f"Room types {', '.join(f'`{t}`' for t in c['object_sets'])}; "
           f"{len(c['seeds'])} training walks of {c['n_steps']:,} steps (seeds "
           f"{_seeds(c['seeds'])}), each model scored on a held-out walk of "
           f"{c['test_steps']:,} steps (seeds {_seeds(c['test_seeds'])}). The model's top row "
           f"(the context layer when it has one) against the room types, median [min, max] "
           f"over the seeds; bits per step of the next observation, flat -> given the top row:",
           _markdown(["configuration", "accuracy, informed steps", "accuracy, in-room steps",
                      "informed, uncovered as wrong", "coverage of informed steps",
                      "bits per step"], summary),
           "Per seed:",
           _markdown(["configuration", "seed", "test seed", "observations", "transitions",
                      "rooms", "accuracy, informed", "accuracy, in-room", "coverage"], per_seed)]
    for name, cfg in configs.items():
        flat = _median([(r["levels"][0].get("bits") or {}).get("flat") for r in cfg["runs"]])
        out += [f"Per level, `{name}` (medians over the seeds; events in the training walk; "
                f"bits per step given the level, flat: {_num(flat)}):",
                _markdown(["level", "units", "events", "purity, informed",
                           "accuracy, informed", "bits per step"], _level_rows(cfg["runs"]))]
    return out


def _continuous(report: Mapping[str, Any]) -> list[str]:
    c, s, runs = report["configuration"], report["summary"], report["metrics"]["runs"]
    return [f"{len(c['seeds'])} training walks of {c['n_steps']:,} steps (seeds "
            f"{_seeds(c['seeds'])}) through a codebook into the hierarchy, each scored on a "
            f"held-out walk of {c['test_steps']:,} steps (seeds {_seeds(c['test_seeds'])}): the "
            f"context found against the room types on in-room steps.",
            _markdown(["configuration", "accuracy", "coverage"],
                      [[f"`{k}`", format_range(v["accuracy"]), format_range(v["coverage"])]
                       for k, v in s.items()]),
            "Per seed:",
            _markdown(["configuration", "seed", "test seed", "accuracy", "coverage",
                       "codes used", "episodes (training / test)"],
                      [[f"`{r['configuration']}`", str(r["seed"]), str(r["test_seed"]),
                        _num(r["accuracy"]), _num(r["coverage"]), str(r["n_codes_used"]),
                        f"{r['n_train_episodes']} / {r['n_test_episodes']}"] for r in runs])]


def _found(run: Mapping[str, Any]) -> str:
    return f"{_num(run['accuracy'])} ({run['n_contexts_found']})"


def _suite(report: Mapping[str, Any]) -> list[str]:
    c, runs = report["configuration"], report["metrics"]["runs"]
    methods = list(dict.fromkeys(r["method"] for r in runs))
    out = [f"{c['n_steps']:,} training and {c['test_steps']:,} test steps per world and seed. "
           f"Accuracy on the informed steps of the test walk (n/a: a world without hidden "
           f"contexts) and, in parentheses, the number of contexts found; a reference "
           f"(`ceiling`) uses the labels."]
    for split, title in _SPLITS:
        chosen = [r for r in runs if r["split"] == split]
        if not chosen:
            continue
        worlds = list(dict.fromkeys(r["world"] for r in chosen))
        summary = [[w, str(e["contexts_true"]), f"`{m}`", format_range(e["accuracy"]),
                    f"{sum(k == e['contexts_true'] for k in e['contexts_found'])} of "
                    f"{len(e['contexts_found'])}", _num(e["bits_per_step"])]
                   for w in worlds for m, e in report["summary"][w].items()]
        by_run = {(r["world"], r["train_seed"], r["method"]): r for r in chosen}
        seeds = [[w, str(seed), str(test), str(true),
                  *(_found(by_run[w, seed, m]) if (w, seed, m) in by_run else "" for m in methods)]
                 for w, seed, test, true in dict.fromkeys(
                     (r["world"], r["train_seed"], r["test_seed"], r["n_contexts_true"])
                     for r in chosen)]
        out += [f"### {report['experiment']}: the {title}",
                _markdown(["world", "contexts", "method", "accuracy", "contexts right",
                           "bits per step"], summary),
                f"Per world and seed, {title}:",
                _markdown(["world", "seed", "test seed", "contexts",
                           *(f"`{m}`" for m in methods)], seeds)]
    efficiency = report["metrics"].get("sample_efficiency")
    if efficiency:
        lengths = list(dict.fromkeys(r["n_steps"] for r in efficiency))
        rows = [[f"{n:,}", str(len(group)), format_range(_spread([r["accuracy"] for r in group])),
                 f"{sum(r['n_contexts_found'] == r['n_contexts_true'] for r in group)} of "
                 f"{len(group)}"]
                for n in lengths for group in [[r for r in efficiency if r["n_steps"] == n]]]
        out += [f"### {report['experiment']}: sample efficiency",
                f"The defaults on the world `{efficiency[0]['world']}`, by training length:",
                _markdown(["training steps", "seeds", "accuracy", "contexts right"], rows)]
    return out


_SECTIONS = {"fourrooms": _fourrooms, "fourrooms-partial": _fourrooms_partial, "rooms": _rooms,
             "rooms-alt": _rooms, "continuous": _continuous, "suite": _suite, "peers": _suite}


def results_page(results: Path, suites: Sequence[Path] = (),
                 page: str = "docs/results-tables.md") -> str:
    """A docs page (Markdown) of every table the reports under ``results``
    give (``suites``: the suite's reports, each a section; default
    ``results/suite/report.json``), with at its top the command that writes
    it to ``page``.

    Raises
    ------
    FileFormatError
        When a report is not a report of ``reproduce``, or there is none.
    """
    reports = _reports(results, PAPER_EXPERIMENTS + SUITE_EXPERIMENTS)
    suite_reports = ([load_report(path) for path in suites] if suites else
                     [reports["suite"]] if "suite" in reports else [])
    reports.pop("suite", None)
    if not reports and not suite_reports:
        raise FileFormatError(f"{results}: no report.json of context-discovery reproduce "
                              f"(looked for {', '.join(PAPER_EXPERIMENTS + SUITE_EXPERIMENTS)})")
    command = shlex.join(["python", "-m", "context_discovery.reproduction.tables", str(results),
                          *(a for path in suites for a in ("--suite", str(path))),
                          "--page", page])
    blocks = ["# Results tables",
              "Every table on this page is generated from the `report.json` files of "
              "`context-discovery reproduce` (each section names the command that made its "
              "report), by", f"```bash\n{command}\n```",
              "Do not edit it by hand: run the command again. Timings are left out, so the page "
              "changes only when a number does.", "## Summary"]
    if any(name in reports for name in PAPER_EXPERIMENTS):
        blocks.append(paper_table(results))
    if suite_reports:
        blocks.append(target_table(suite_reports))
    for report in suite_reports:
        blocks.append(_suite_summary(report))
    for name in PAPER_EXPERIMENTS:
        if name in reports:
            report = reports[name]
            blocks += [f"## {_TITLES[name]} (`{name}`)", f"Made by `{report['command']}`.",
                       *_SECTIONS[name](report)]
    for report in suite_reports:
        blocks += [f"## {_TITLES['suite']}: {worlds_label(report)}",
                   f"Made by `{report['command']}`.", *_suite(report)]
    if "peers" in reports:
        blocks += [f"## {_TITLES['peers']} (`peers`)", f"Made by `{reports['peers']['command']}`.",
                   *_suite(reports["peers"])]
    return "\n\n".join(blocks) + "\n"


def _suite_summary(report: Mapping[str, Any]) -> str:
    """:func:`suite_table` with the reference and the splits when the report
    has them."""
    summary = report["summary"].values()
    has_reference = any("ceiling" in m for m in summary)
    splits = {e["split"] for m in summary for e in m.values()}
    return suite_table(report, reference="ceiling" if has_reference else None,
                       split=len(splits) > 1)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m context_discovery.reproduction.tables RESULTS_DIR [--suite
    REPORT] [--page PAGE]``."""
    parser = argparse.ArgumentParser(
        prog="python -m context_discovery.reproduction.tables",
        description="Markdown tables from the report.json files of context-discovery reproduce.")
    parser.add_argument("results", type=Path, help="the --out directory of reproduce")
    parser.add_argument("--suite", type=Path, action="append", default=[],
                        help="a suite's report.json, repeatable (default: "
                             "RESULTS/suite/report.json)")
    parser.add_argument("--page", default=None,
                        help="write a docs page of every table to this file (atomically) "
                             "instead of printing the summary tables")
    args = parser.parse_args(argv)
    try:
        if args.page is not None:
            text = results_page(args.results, args.suite, args.page)
            atomic_write(args.page, lambda fh: _write_text(fh, text))
            return 0
        print(paper_table(args.results))
        paths = args.suite or [p for p in [args.results / "suite" / "report.json"]
                               if p.is_file()]
        suites = [load_report(path) for path in paths]
        if suites:
            print()
            print(target_table(suites))
        for report in suites:
            print()
            print(_suite_summary(report))
    except (FileFormatError, OSError) as err:
        print(f"tables: error: {err}", file=sys.stderr)
        return 2
    return 0


def _write_text(fh: IO[bytes], text: str) -> None:
    fh.write(text.encode("utf-8"))


if __name__ == "__main__":
    sys.exit(main())
