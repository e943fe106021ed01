"""Detections <-> geometry_msgs/PointStamped: ``point.x, point.y`` where, ``point.z`` the value (SPEC §9)."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PointStamped
from std_msgs.msg import Header

from search_planner.belief import DetectionError
from search_planner.scenario import Scenario


def detection_msg(scenario: Scenario, row: int, col: int, value: float, stamp: Time | None = None) -> PointStamped:
    """A detection at the centre of cell ``(row, col)``."""
    x, y = scenario.cell_centre(row, col)
    return PointStamped(header=Header(frame_id=scenario.frame_id, stamp=stamp or Time()),
                        point=Point(x=x, y=y, z=float(value)))


def detection_cell(msg: PointStamped, scenario: Scenario) -> tuple[int, float]:
    """(flat cell index, value) of a detection; :class:`DetectionError` if it is in another frame,
    non-finite or outside the grid (outside lane cells included). The value is checked by the belief."""
    if msg.header.frame_id != scenario.frame_id:
        raise DetectionError(f"frame {msg.header.frame_id!r} is not the grid's frame {scenario.frame_id!r}")
    x, y, z = msg.point.x, msg.point.y, msg.point.z
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise DetectionError(f"non-finite point ({x}, {y}, {z})")
    col = math.floor((x - scenario.origin[0]) / scenario.resolution)
    row = math.floor((y - scenario.origin[1]) / scenario.resolution)
    if not (0 <= row < scenario.rows and 0 <= col < scenario.cols):
        raise DetectionError(f"({x:.3f}, {y:.3f}) is outside the grid (cell row {row}, col {col})")
    return row * scenario.cols + col, z
