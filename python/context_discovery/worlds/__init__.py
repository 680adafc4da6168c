"""The worlds: where observation sequences with known contexts come from.

* :mod:`.grids`: :class:`GridWorld` (any ASCII map) and :class:`FourRooms`;
* :mod:`.rooms`: :class:`RoomsWorld`, the paper's y-room / s-room world;
* :mod:`.sensors`: :class:`RangeSensorWorld`, its room visits seen by 8
  noisy range sensors (continuous observations);
* :mod:`.simulation`: :func:`simulate` (the random walk, Rust core) and
  :class:`Trajectory`;
* :mod:`.informed`: the informed steps of a walk (:func:`informed_mask`),
  the steps at which its context can be known, for the scores;
* :mod:`.suite`: the world suite (named worlds with a fixed seed split),
  :mod:`.family`: the world family, a generator of worlds whose held-out
  draws are the suite's held-out set, and :mod:`.sources`: what both need of
  a world, a labelled walk with its informed steps (imported on their own);
* :mod:`.envs`: the worlds as Gymnasium environments (needs ``gymnasium``;
  imported on its own: ``import context_discovery.worlds.envs``).
"""

from .grids import OBSERVATION_MODELS, FourRooms, GridWorld, neighborhood_codes, parse_shape
from .informed import informed_mask
from .rooms import DEFAULT_OBJECT_SETS, RoomsWorld
from .sensors import RangeSensorWorld, SensorEpisodes
from .simulation import Trajectory, World, simulate, simulate_many

__all__ = [
    "informed_mask",
    "DEFAULT_OBJECT_SETS",
    "OBSERVATION_MODELS",
    "FourRooms",
    "GridWorld",
    "RangeSensorWorld",
    "RoomsWorld",
    "SensorEpisodes",
    "Trajectory",
    "World",
    "neighborhood_codes",
    "parse_shape",
    "simulate",
    "simulate_many",
]
