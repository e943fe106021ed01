"""Belief views -> nav_msgs/OccupancyGrid (``round(100 p)``, row-major, MapMetaData from the scenario)."""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose
from nav_msgs.msg import MapMetaData, OccupancyGrid
from std_msgs.msg import Header

from msg_adapters.paths import yaw_quaternion
from search_planner.model.scenario import Scenario


def map_metadata(scenario: Scenario, stamp: Time | None = None) -> MapMetaData:
    """The grid's metadata: ``origin`` is the grid origin with the rotation as its yaw (docs/survey-areas.md)."""
    origin = Pose(position=Point(x=scenario.origin[0], y=scenario.origin[1], z=0.0),
                  orientation=yaw_quaternion(math.radians(scenario.rotation)))
    return MapMetaData(map_load_time=stamp or Time(), resolution=float(scenario.resolution),
                       width=scenario.cols, height=scenario.rows, origin=origin)


def probability_grid(scenario: Scenario, probability: np.ndarray, stamp: Time | None = None) -> OccupancyGrid:
    """An OccupancyGrid of per-cell probabilities ``[K]`` or ``[rows, cols]``: ``round(100 p)``."""
    p = np.asarray(probability, dtype=float).reshape(-1)
    if p.size != scenario.n_cells:
        raise ValueError(f"{p.size} values for {scenario.n_cells} cells")
    grid = OccupancyGrid(header=Header(frame_id=scenario.frame_id, stamp=stamp or Time()),
                         info=map_metadata(scenario, stamp))
    grid.data = np.clip(np.rint(100.0 * p), 0, 100).astype(np.int8).tolist()
    return grid


def grid_probability(grid: OccupancyGrid) -> np.ndarray:
    """``[rows, cols]`` probabilities (``value / 100``; ``-1`` unknown becomes NaN)."""
    data = np.asarray(grid.data, dtype=float).reshape(grid.info.height, grid.info.width)
    return np.where(data < 0, np.nan, data / 100.0)
