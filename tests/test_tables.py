"""The README's tables are generated from report.json files
(:mod:`context_discovery.reproduction.tables`)."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from context_discovery.errors import FileFormatError
from context_discovery.reproduction import tables


@pytest.fixture(scope="module")
def one_report(quick_results: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A results directory with the report of ``fourrooms-partial`` only (of
    the session's ``reproduce --quick``, conftest.py)."""
    out = tmp_path_factory.mktemp("one")
    shutil.copytree(quick_results / "fourrooms-partial", out / "fourrooms-partial")
    return out


def test_the_paper_table_quotes_the_reports(one_report: Path) -> None:
    report = json.loads((one_report / "fourrooms-partial" / "report.json").read_text())
    table = tables.paper_table(one_report)
    flat = f"{report['summary']['flat_ari']['njw']:.3f}"
    top = f"{report['summary']['hierarchy_top_ari']:.3f}"
    assert f"| {flat} |" in table and f"| {top} / " in table
    # experiments that were not run are left out, not invented
    assert "rooms world" not in table


def test_the_suite_table_has_a_row_a_world_and_counts_contexts_right() -> None:
    summary = {
        "paper": {"defaults": {"split": "development", "contexts_true": 2,
                               "contexts_found": [2, 2, 3],
                               "accuracy": {"median": 0.99, "min": 0.8, "max": 0.995}},
                  "ceiling": {"split": "development", "contexts_true": 2,
                              "contexts_found": [2, 2, 2],
                              "accuracy": {"median": 0.997, "min": 0.996, "max": 0.998}}},
        "iid": {"defaults": {"split": "development", "contexts_true": 1,
                             "contexts_found": [1, 1, 1],
                             "accuracy": {"median": None, "min": None, "max": None}}},
    }
    table = tables.suite_table({"experiment": "suite", "summary": summary})
    lines = table.splitlines()
    assert len(lines) == 4
    # the minimum 0.800 is more than 0.08 under the ceiling's median 0.997
    assert lines[2] == ("| paper | development | 2 | 0.990 [0.800, 0.995] | 0.997 [0.996, 0.998] "
                        "| no | 2 of 3 (2, 2, 3) |")
    assert lines[3] == "| iid | development | 1 | n/a | n/a | yes | 3 of 3 (1, 1, 1) |"
    without = tables.suite_table({"experiment": "suite", "summary": summary}, split=False)
    assert without.splitlines()[0] == ("| world | contexts | defaults | ceiling | target "
                                       "| contexts right (found) |")


def test_a_file_that_is_not_a_report_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "report.json"
    path.write_text('{"something": 1}')
    with pytest.raises(FileFormatError, match="not a report"):
        tables.load_report(path)
    path.write_text("not json")
    with pytest.raises(FileFormatError, match="not a readable report.json"):
        tables.load_report(path)
    assert tables.main([str(tmp_path), "--suite", str(path)]) == 2


# ------------------------------------------------------------ the results page
def _run(name: str, world: str, split: str, seed: int, accuracy: float | None, found: int,
         true: int, n_steps: int = 1000) -> dict:
    return {"world": world, "split": split, "method": name, "train_seed": seed,
            "test_seed": seed + 1000, "n_steps": n_steps, "test_steps": 500,
            "accuracy": accuracy, "n_contexts_true": true, "n_contexts_found": found,
            "bits_per_step": 0.5, "seconds_fit": 1.25, "n_levels": 3, "reference": False}


def _suite_report() -> dict:
    runs = [_run(m, w, split, seed, acc, found, 2)
            for w, split in (("paper", "development"), ("family-10000", "held-out"))
            for seed, acc, found in ((0, 0.9, 2), (1, 0.8, 3))
            for m in ("defaults", "paper")]
    summary: dict = {}
    for r in runs:
        entry = summary.setdefault(r["world"], {}).setdefault(r["method"], {
            "split": r["split"], "contexts_true": 2, "contexts_found": [],
            "accuracy": {"median": 0.85, "min": 0.8, "max": 0.9}, "bits_per_step": 0.5})
        entry["contexts_found"].append(r["n_contexts_found"])
    efficiency = [_run("defaults", "paper", "development", s, a, 2, 2, n)
                  for n, a in ((1000, 0.6), (4000, 0.95)) for s in (0, 1)]
    return {"experiment": "suite", "command": "context-discovery reproduce suite --quick",
            "configuration": {"n_steps": 1000, "test_steps": 500,
                              "methods": ["defaults", "paper"]},
            "summary": summary, "metrics": {"runs": runs, "sample_efficiency": efficiency}}


def test_the_page_has_every_experiment_and_the_command_that_writes_it(
        quick_results: Path, tmp_path: Path) -> None:
    page = tmp_path / "results-tables.md"
    assert tables.main([str(quick_results), "--page", str(page)]) == 0
    text = page.read_text()
    assert text.startswith("# Results tables\n")
    assert (f"```bash\npython -m context_discovery.reproduction.tables {quick_results} "
            f"--page {page}\n```") in text
    for name in tables.PAPER_EXPERIMENTS:
        assert f"Made by `context-discovery reproduce {name} --quick`." in text
    # quoted from the reports, as they are
    partial = json.loads((quick_results / "fourrooms-partial" / "report.json").read_text())
    top = partial["metrics"]["hierarchy"]["levels"][-1]
    assert f"| {top['n_units']} | " in text and f"| {top['ari']:.3f} | {top['nmi']:.3f} |" in text
    rooms = json.loads((quick_results / "rooms" / "report.json").read_text())
    for run in rooms["metrics"]["configs"]["default"]["runs"]:
        assert (f"| `default` | {run['train_seed']} | {run['test_seed']} | "
                f"{run['n_observations']} |") in text
    # no dates, no commit hashes, no timings: the same reports give the same page
    assert not re.search(r"\b20\d\d-\d\d-\d\d\b|\b(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}\b|seconds",
                         text)
    assert tables.main([str(quick_results), "--page", str(page)]) == 0
    assert page.read_text() == text


def test_the_page_shows_the_suite_per_world_seed_and_method_by_split(tmp_path: Path) -> None:
    (tmp_path / "results").mkdir()
    suite = tmp_path / "suite.json"
    suite.write_text(json.dumps(_suite_report()))
    text = tables.results_page(tmp_path / "results", [suite], "page.md")
    assert "--suite" in text and "## The world suite: named worlds and family draws" in text
    development = text.index("### suite: the development worlds")
    held_out = text.index("### suite: the held-out worlds")
    assert development < text.index("| paper | 1 | 1001 | 2 | 0.800 (3) | 0.800 (3) |") < held_out
    assert held_out < text.index("| family-10000 | 0 | 1000 | 2 | 0.900 (2) | 0.900 (2) |")
    assert "| paper | 2 | `defaults` | 0.850 [0.800, 0.900] | 1 of 2 | 0.500 |" in text
    assert "| 4,000 | 2 | 0.950 [0.950, 0.950] | 2 of 2 |" in text
    # the suite's summary table too, with the splits apart
    assert "| world | split | contexts | defaults |" in text
    # and how many worlds meet the targets (no ceiling here: the contexts decide)
    assert "| named worlds and family draws | 2 | 0 of 2 | 2 of 4 (50%) |" in text


def test_the_targets_are_the_ceiling_minus_two_and_eight_points() -> None:
    ceiling = {"accuracy": {"median": 0.99, "min": 0.98, "max": 1.0}}

    def entry(median: float, low: float) -> dict:
        return {"accuracy": {"median": median, "min": low, "max": 1.0}, "contexts_true": 2,
                "contexts_found": [2, 3]}

    assert tables.meets_target(entry(0.97, 0.91), ceiling)
    assert not tables.meets_target(entry(0.969, 0.95), ceiling)  # median 0.021 below
    assert not tables.meets_target(entry(0.99, 0.909), ceiling)  # min 0.081 below
    # without a ceiling (no informed step): every seed must find the contexts
    none = {"accuracy": None, "contexts_true": 1, "contexts_found": [1, 1]}
    assert tables.meets_target(none, None)
    assert not tables.meets_target({**none, "contexts_found": [1, 2]}, None)


def test_a_page_is_not_written_from_nothing_or_into_nowhere(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    page = tmp_path / "page.md"
    page.write_text("the old page\n")
    assert tables.main([str(tmp_path), "--page", str(page)]) == 2
    assert "no report.json of context-discovery reproduce" in capsys.readouterr().err
    assert page.read_text() == "the old page\n"  # left as it was
    (tmp_path / "fourrooms").mkdir()
    (tmp_path / "fourrooms" / "report.json").write_text("{")
    assert tables.main([str(tmp_path), "--page", str(page)]) == 2
    assert "not a readable report.json" in capsys.readouterr().err
    assert page.read_text() == "the old page\n"
    suite = tmp_path / "suite.json"
    suite.write_text(json.dumps(_suite_report()))
    missing = tmp_path / "no-such-dir" / "page.md"
    assert tables.main([str(tmp_path / "none"), "--suite", str(suite), "--page",
                        str(missing)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tables: error: ") and "does not exist" in err
    assert err.count("\n") == 1 and not missing.parent.exists()
