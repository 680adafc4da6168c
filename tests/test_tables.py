"""The README's tables are generated from report.json files
(:mod:`context_discovery.reproduction.tables`)."""

from __future__ import annotations

import json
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
    assert lines[2] == ("| paper | development | 2 | 0.990 [0.800, 0.995] | 0.997 [0.996, 0.998] "
                        "| 2 of 3 (2, 2, 3) |")
    assert lines[3] == "| iid | development | 1 | n/a | n/a | 3 of 3 (1, 1, 1) |"
    without = tables.suite_table({"experiment": "suite", "summary": summary}, split=False)
    assert without.splitlines()[0] == ("| world | contexts | defaults | ceiling "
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
