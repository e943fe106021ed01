"""Plans <-> nav_msgs/Path: the start pose then one pose per position, at cell centres, with headings."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav_msgs.msg import Path
from std_msgs.msg import Header

from search_planner.model.scenario import Scenario
from search_planner.planning.path_decoding import measured_along


def yaw_quaternion(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def quaternion_yaw(q: Quaternion) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def waypoints_to_path(waypoints: list[tuple[float, float, float]], frame_id: str, stamp: Time | None = None) -> Path:
    """``(x, y, yaw)`` waypoints (the start first) as a Path in ``frame_id``."""
    header = Header(frame_id=frame_id, stamp=stamp or Time())
    poses = [PoseStamped(header=header, pose=Pose(position=Point(x=x, y=y, z=0.0), orientation=yaw_quaternion(yaw)))
             for x, y, yaw in waypoints]
    return Path(header=header, poses=poses)


def path_cells(path: Path, scenario: Scenario) -> list[tuple[int, int]]:
    """Cell ``(row, col)`` of every pose (outside lane cells give col -1 or cols), start included;
    ``ValueError`` naming what is wrong for a path in another frame, or with a pose that is not
    finite or not on the grid and its outside lane cells."""
    if path.header.frame_id != scenario.frame_id:
        raise ValueError(f"path in frame {path.header.frame_id!r}, not the grid's frame {scenario.frame_id!r}")
    cells = []
    for i, pose in enumerate(path.poses):
        cell = _point_cell(pose.pose.position, scenario, f"pose {i}")
        if not scenario.on_lanes(*cell):
            raise ValueError(f"pose {i} at cell {cell} is off the grid and its outside lane cells")
        cells.append(cell)
    return cells


def measured_cells(path: Path, scenario: Scenario, end: tuple[int, int] | None = None,
                   after_pass: bool | None = None) -> list[tuple[int, int]]:
    """The cells the path measures, in order: its poses decoded into passes with the motion model
    (docs/planning.md "Which poses measure"; ``end``: the vehicle's recovery cell, by default each
    mission's in turn; ``after_pass``: whether it starts where the vehicle has just ended a pass, by
    default either). A path no reading of which follows the lanes measures at every pose after the
    start on a survey cell (on the whole rectangle: inside the grid)."""
    cells = path_cells(path, scenario)
    ends = [end] if end is not None else list(dict.fromkeys(m.end for m in scenario.missions.values()))
    for candidate in dict.fromkeys([*ends, None]):
        measured = measured_along(scenario.geometry, cells, candidate, after_pass)
        if measured is not None:
            return measured
    survey = scenario.geometry.survey
    return [(r, c) for r, c in scenario.measured_cells([(p.pose.position.x, p.pose.position.y) for p in path.poses])
            if survey[r, c]]


def pose_msg(scenario: Scenario, row: int, col: int, yaw: float, stamp: Time | None = None) -> PoseStamped:
    """The pose of a vehicle at the centre of cell ``(row, col)`` (outside lane cells too), heading ``yaw``."""
    x, y = scenario.cell_centre(row, col)
    return PoseStamped(header=Header(frame_id=scenario.frame_id, stamp=stamp or Time()),
                       pose=Pose(position=Point(x=x, y=y, z=0.0), orientation=yaw_quaternion(yaw)))


def pose_cell(msg: PoseStamped, scenario: Scenario) -> tuple[int, int]:
    """Cell ``(row, col)`` of a pose (outside lane cells give col -1 or cols); ``ValueError`` if it is
    in another frame or not finite."""
    if msg.header.frame_id != scenario.frame_id:
        raise ValueError(f"pose in frame {msg.header.frame_id!r}, not the grid's frame {scenario.frame_id!r}")
    return _point_cell(msg.pose.position, scenario, "pose")


def _point_cell(p: Point, scenario: Scenario, what: str) -> tuple[int, int]:
    """The cell of a map-frame point; ``ValueError`` naming ``what`` if it is not finite or too far
    out for a cell index."""
    if not (math.isfinite(p.x) and math.isfinite(p.y)):
        raise ValueError(f"{what} ({p.x}, {p.y}) is not finite")
    try:
        return scenario.cell_of(p.x, p.y)
    except OverflowError:  # finite, but too far out for a cell index
        raise ValueError(f"{what} ({p.x}, {p.y}) is far off the grid") from None
