"""context-discovery: unsupervised discovery of hidden contexts from
observation sequences with a hierarchical transition model (Hemion 2016).

>>> import context_discovery as cd
>>> traj = cd.simulate(cd.FourRooms(), 1000, seed=0)
>>> traj.observations.shape
(1000,)

The package has three parts:

* :mod:`context_discovery.learning`: the library (counting, spectral,
  hierarchy, metrics, the model file);
* :mod:`context_discovery.worlds`: grids, the rooms world, the simulation
  and the Gymnasium environments;
* :mod:`context_discovery.reproduction`: the paper's experiments, figures and
  the ``reproduce`` runner;

plus :mod:`context_discovery.errors` (the exception classes) and
:mod:`context_discovery.cli` (the command line). The library's modules are
reachable from here too (``cd.counting``, ``cd.spectral``, ``cd.metrics``,
``cd.hierarchy``, ``cd.model_file``), as are ``cd.simulation`` and
``cd.experiments``; those that pull in scikit-learn or
matplotlib load on first use, so ``import context_discovery`` stays fast.
"""

from importlib import import_module as _import_module
from typing import Any as _Any

from . import errors, worlds
from ._native import __version__
from .learning import counting
from .learning.chunks import Chunks
from .worlds import (
    FourRooms,
    GridWorld,
    RoomsWorld,
    Trajectory,
    simulate,
    simulate_many,
    simulation,
)

__all__ = [
    "__version__",
    "simulate",
    "simulate_many",
    "Trajectory",
    "GridWorld",
    "FourRooms",
    "RoomsWorld",
    "HierarchicalTransitionModel",
    "Chunks",
    "errors",
    "worlds",
    "learning",
    "reproduction",
    "counting",
    "spectral",
    "hierarchy",
    "metrics",
    "model_file",
    "simulation",
    "experiments",
]

#: Names loaded on first use -> the module that holds them.
_LAZY: dict[str, str] = {
    "learning": ".learning",
    "reproduction": ".reproduction",
    "spectral": ".learning.spectral",
    "hierarchy": ".learning.hierarchy",
    "metrics": ".learning.metrics",
    "model_file": ".learning.model_file",
    "experiments": ".reproduction.experiments",
    "cli": ".cli",
}


def __getattr__(name: str) -> _Any:
    if name in _LAZY:
        return _import_module(_LAZY[name], __name__)
    if name == "HierarchicalTransitionModel":
        return _import_module(".learning.hierarchy", __name__).HierarchicalTransitionModel
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(__all__) | {"cli"})
