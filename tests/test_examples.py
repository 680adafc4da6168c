"""The scripts in examples/ run, each in a fresh interpreter, in seconds, and
print what they found."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

#: script -> a regex one line of its output must match.
EXPECTED = {
    "fit_your_own_sequences.py": r"^context accuracy on the held-out episode: \d\.\d{3}",
    "custom_map_with_rooms.py": r"^level 2: 2 units, purity \d\.\d{3}",
    "gymnasium_loop.py": r"^contexts found: \d+; accuracy against the four rooms \d\.\d{3}",
    "read_a_report.py": r"^ARI of the 4 spectral clusters against the rooms: \d\.\d{3}",
    "context_aware_policy.py": r"^context in the policy's input: predict vs the true room, "
                               r"accuracy \d\.\d{3}; [\d,]+ wrapped steps/s$",
}


def test_every_example_is_run() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXPECTED)


@pytest.mark.parametrize("script", sorted(EXPECTED))
def test_example_runs(script: str, tmp_path: Path) -> None:
    if script in ("gymnasium_loop.py", "context_aware_policy.py"):
        pytest.importorskip("gymnasium")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / script)], cwd=tmp_path, env=env,
        capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert any(re.match(EXPECTED[script], line)
               for line in done.stdout.splitlines()), done.stdout
