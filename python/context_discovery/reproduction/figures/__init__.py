"""The paper's figures, made from your own runs.

Every function takes data (trajectories, fitted models, experiment results)
and an output path, writes one PNG and returns its path. Figures are drawn on
:class:`matplotlib.figure.Figure` objects with the Agg canvas, without pyplot,
so no global backend is changed and nothing opens a window. Output is
deterministic: no randomness is drawn here, and the PNG carries no
``Software`` or date metadata, so equal inputs give byte-identical files (for
one matplotlib version). Files are written atomically (a temporary file
renamed into place).

* :func:`fourrooms_figure`: paper Figs. 1 and 2, the four-room map, the
  transition probability matrix of the states (``"position"`` walk) or of the
  observations (``"neighborhood"`` walk), and the spectral embedding as
  pairwise 2-D projections of its coordinates, coloured by room.
* :func:`test_rooms_figure`: the test rooms (paper Fig. 3, one per type),
  with their walled-up door.
* :func:`unit_heatmaps`: paper Figs. 4-5, for chosen units at each level,
  where the robot is while the unit is active; one panel per test room.
* :func:`trajectory_heatmaps`: the same for any trajectory (panels per
  context in the rooms world).
* :func:`level_metrics_figure`: per-level context accuracy and bits per step,
  the paper's settings beside the defaults.
* :func:`sample_efficiency_figure`: accuracy against training length.
"""

from .canvas import CONTEXT_COLOURS
from .efficiency import sample_efficiency_figure
from .embedding import coordinate_pairs, fourrooms_figure
from .heatmaps import (
    occupancy,
    panel_notes,
    select_units,
    test_room_door,
    test_room_heatmaps,
    test_rooms_figure,
    trajectory_heatmaps,
    unit_heatmaps,
)
from .levels import level_metrics_figure

__all__ = [
    "sample_efficiency_figure",
    "CONTEXT_COLOURS",
    "fourrooms_figure",
    "test_rooms_figure",
    "unit_heatmaps",
    "test_room_heatmaps",
    "trajectory_heatmaps",
    "level_metrics_figure",
    "select_units",
    "occupancy",
    "panel_notes",
    "coordinate_pairs",
    "test_room_door",
]
