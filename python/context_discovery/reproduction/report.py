"""The report of one experiment of ``context-discovery reproduce``: the
schema of ``<out>/<experiment>/report.json``.

A report has ``experiment``, ``command``, ``quick``, ``seed``,
``package_version``, ``versions``, ``environment``, ``configuration``,
``counts``, ``summary``, ``metrics`` (the experiment's ``to_json()``),
``figures`` (name -> PNG file in the same directory) and ``seconds``
(``experiment``, ``stages``, ``figures``, ``total``).
"""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass
from typing import Any

import numpy as np

from .experiments import StageSeconds

__all__ = ["PROG", "Report", "ReportSeconds", "versions", "environment"]

#: The command, as a report's ``command`` names it.
PROG = "context-discovery"


def versions() -> dict[str, str]:
    """Versions of context-discovery, Python and the libraries behind the numbers."""
    import matplotlib
    import scipy
    import sklearn

    from .._native import __version__

    return {
        "context-discovery": str(__version__), "python": platform.python_version(),
        "numpy": np.__version__, "scipy": scipy.__version__,
        "scikit-learn": sklearn.__version__, "matplotlib": matplotlib.__version__,
    }


def environment() -> dict[str, Any]:
    """Where the numbers were measured: ``platform``, ``machine``, ``cpu_count``."""
    return {"platform": platform.platform(), "machine": platform.machine(),
            "cpu_count": os.cpu_count()}


@dataclass
class ReportSeconds:
    """Wall time: the experiment, its stages (summed over runs), the figures,
    and everything (set by
    :func:`~context_discovery.reproduction.reproduce.reproduce`)."""

    experiment: float
    stages: StageSeconds
    figures: float
    total: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"experiment": self.experiment, "stages": self.stages.to_json(),
                "figures": self.figures, "total": self.total}


@dataclass
class Report:
    """One experiment's ``report.json``."""

    experiment: str
    quick: bool
    seed: int
    configuration: dict[str, Any]
    counts: dict[str, Any]
    summary: dict[str, Any]
    metrics: dict[str, Any]
    figures: dict[str, str]
    seconds: ReportSeconds
    headline: str
    #: More arguments of the command (the suite's ``--methods`` and ``--worlds``).
    arguments: tuple[str, ...] = ()

    @property
    def command(self) -> str:
        """The command that re-runs the experiment."""
        return " ".join([PROG, "reproduce", self.experiment] + (["--quick"] if self.quick else [])
                        + ([f"--seed {self.seed}"] if self.seed else []) + list(self.arguments))

    def to_json(self) -> dict[str, Any]:
        found = versions()
        return {
            "experiment": self.experiment, "command": self.command, "quick": self.quick,
            "seed": self.seed, "package_version": found["context-discovery"],
            "versions": found, "environment": environment(),
            "configuration": self.configuration, "counts": self.counts,
            "summary": self.summary, "metrics": self.metrics, "figures": self.figures,
            "seconds": self.seconds.to_json(),
        }
