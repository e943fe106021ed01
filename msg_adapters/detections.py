"""Detections <-> geometry_msgs/PointStamped: ``point.x, point.y`` where, ``point.z`` the value (docs/ros.md)."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PointStamped
from std_msgs.msg import Header

from search_planner.model.belief import locate_detection
from search_planner.model.scenario import Scenario


def detection_msg(scenario: Scenario, row: int, col: int, value: float, stamp: Time | None = None) -> PointStamped:
    """A detection at the centre of cell ``(row, col)``."""
    x, y = scenario.cell_centre(row, col)
    return PointStamped(header=Header(frame_id=scenario.frame_id, stamp=stamp or Time()),
                        point=Point(x=x, y=y, z=float(value)))


def detection_cell(msg: PointStamped, scenario: Scenario) -> tuple[int, float]:
    """(flat cell index, value) of a detection; :class:`DetectionError` if it is in another frame,
    non-finite or outside the grid (outside lane cells included). The value is checked by the belief."""
    return locate_detection(scenario, msg.header.frame_id, msg.point.x, msg.point.y, msg.point.z)
