"""Run an experiment and read its report.

``context-discovery reproduce fourrooms --quick`` (here called from Python
through :func:`context_discovery.cli.main`, the same function the command
runs) writes ``<out>/fourrooms/report.json`` and the figure. The report is
plain JSON: what ran and how to re-run it, the versions, the configuration,
the headline numbers (``summary``), every score (``metrics``) and the wall
times (``seconds``).
"""

import json
import tempfile
from pathlib import Path

from context_discovery import cli

with tempfile.TemporaryDirectory() as out:
    status = cli.main(["reproduce", "fourrooms", "--quick", "--out", out, "--quiet"])
    if status != 0:
        raise SystemExit(f"reproduce exited with status {status}")
    folder = Path(out) / "fourrooms"
    report = json.loads((folder / "report.json").read_text())

    print(f"experiment {report['experiment']} (quick: {report['quick']}), "
          f"package {report['package_version']}")
    print(f"re-run with: {report['command']}")
    summary = report["summary"]
    print(f"ARI of the 4 spectral clusters against the rooms: {summary['ari_states']:.3f}")
    for variant, ari in summary["variants"].items():
        print(f"  {variant}: ARI {ari:.3f}")
    for name, png in report["figures"].items():
        print(f"figure {name}: {png} ({(folder / png).stat().st_size} bytes)")
    print(f"total wall time {report['seconds']['total']:.2f} s")
