"""context-discovery: unsupervised discovery of hidden contexts from
observation sequences with a hierarchical transition model (Hemion 2016).

>>> import context_discovery as cd
>>> traj = cd.simulate(cd.FourRooms(), 1000, seed=0)
>>> traj.observations.shape
(1000,)

The submodules (``worlds``, ``simulation``, ``counting``, ``reference``,
``spectral``, ``hierarchy``, ``metrics``, ``experiments``, ``plots``, ``cli``,
``envs``) are reachable as attributes; the heavier ones are imported on first
use.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from . import counting, simulation, worlds
from ._native import __version__
from .simulation import Trajectory, simulate
from .worlds import FourRooms, GridWorld, RoomsWorld

if TYPE_CHECKING:
    from . import experiments, hierarchy, metrics, plots, reference, spectral
    from .hierarchy import HierarchicalTransitionModel

__all__ = [
    "__version__",
    "simulate",
    "Trajectory",
    "GridWorld",
    "FourRooms",
    "RoomsWorld",
    "HierarchicalTransitionModel",
    "counting",
    "simulation",
    "worlds",
    "reference",
    "spectral",
    "hierarchy",
    "metrics",
    "experiments",
    "plots",
]

_LAZY_MODULES = {"reference", "spectral", "hierarchy", "metrics", "experiments", "plots", "cli",
                 "envs", "persistence"}


def __getattr__(name: str) -> Any:
    # Submodules that pull in scikit-learn or matplotlib load on first use, so
    # `import context_discovery` stays fast.
    if name in _LAZY_MODULES:
        return importlib.import_module(f".{name}", __name__)
    if name == "HierarchicalTransitionModel":
        return importlib.import_module(".hierarchy", __name__).HierarchicalTransitionModel
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | _LAZY_MODULES | {"HierarchicalTransitionModel"})
