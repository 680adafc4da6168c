"""Fixtures shared by several test modules."""

from __future__ import annotations

from pathlib import Path

import pytest

from context_discovery.cli import main


@pytest.fixture(scope="session")
def quick_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The output directory of one ``context-discovery reproduce --quick``
    (every experiment), made once for the session."""
    out = tmp_path_factory.mktemp("results")
    assert main(["reproduce", "--quick", "--out", str(out), "--quiet"]) == 0
    return out
