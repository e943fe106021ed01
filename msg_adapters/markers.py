"""A planned nav_msgs/Path as visualization_msgs/MarkerArray for RViz and Foxglove (docs/ros.md
"Markers"): the path, its passes and the cells it has still to measure, in the path's frame."""

from __future__ import annotations

import math

from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from search_planner.model.scenario import Scenario

from .paths import measured_cells, path_cells, yaw_quaternion

PATH, PASSES, CELLS = 0, 1, 2  # marker ids in each namespace: every re-plan replaces all three
COLOURS = {"search": ColorRGBA(r=0.95, g=0.45, b=0.1, a=1.0),
           "characterization": ColorRGBA(r=0.1, g=0.6, b=0.95, a=1.0)}
# a fleet's vehicles, in the scenario's order (docs/ros.md "Markers")
FLEET_COLOURS = (COLOURS["search"], ColorRGBA(r=0.2, g=0.75, b=0.3, a=1.0),
                 ColorRGBA(r=0.75, g=0.3, b=0.85, a=1.0), ColorRGBA(r=0.95, g=0.8, b=0.1, a=1.0),
                 ColorRGBA(r=0.9, g=0.25, b=0.45, a=1.0), ColorRGBA(r=0.35, g=0.85, b=0.85, a=1.0))


def pass_segments(cells: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """``(first, last)`` pose indices of every pass: a maximal run of moves along one row in one
    direction (moves along an outside column, the U-turns, join passes)."""
    segments, first, heading = [], None, 0
    for i in range(1, len(cells)):
        step = cells[i][1] - cells[i - 1][1] if cells[i][0] == cells[i - 1][0] else 0
        if first is not None and (step > 0) - (step < 0) != heading:
            segments.append((first, i - 1))
            first = None
        if step and first is None:
            first, heading = i - 1, (step > 0) - (step < 0)
    if first is not None:
        segments.append((first, len(cells) - 1))
    return segments


def _marker(path: Path, ns: str, marker_id: int, kind: int, width: float, colour: ColorRGBA) -> Marker:
    return Marker(header=path.header, ns=ns, id=marker_id, type=kind, action=Marker.ADD,
                  pose=Pose(orientation=Quaternion(w=1.0)), scale=Vector3(x=width, y=width, z=width), color=colour)


def path_markers(path: Path, scenario: Scenario, ns: str, colour: ColorRGBA | None = None) -> MarkerArray:
    """Three markers in namespace ``ns``, frame and stamp of ``path``: ``PATH``, a LINE_STRIP through
    the path's poses (its points are the poses' positions); ``PASSES``, a LINE_LIST with one segment
    per pass (``pass_segments``); ``CELLS``, a CUBE_LIST of the distinct grid cells the path
    measures, one cell wide, rotated with the grid. A path in another frame or off the lanes raises
    ``ValueError`` (``path_cells``). ``colour``: the path's (by default ``ns``'s in ``COLOURS``)."""
    if colour is None:
        colour = COLOURS.get(ns, ColorRGBA(r=0.9, g=0.9, b=0.9, a=1.0))
    res = scenario.resolution
    line = _marker(path, ns, PATH, Marker.LINE_STRIP, 0.15 * res, colour)
    line.points = [Point(x=p.pose.position.x, y=p.pose.position.y, z=p.pose.position.z) for p in path.poses]
    passes = _marker(path, ns, PASSES, Marker.LINE_LIST, 0.4 * res,
                     ColorRGBA(r=colour.r, g=colour.g, b=colour.b, a=0.45))
    passes.points = [line.points[i] for segment in pass_segments(path_cells(path, scenario)) for i in segment]
    cubes = _marker(path, ns, CELLS, Marker.CUBE_LIST, res, ColorRGBA(r=colour.r, g=colour.g, b=colour.b, a=0.25))
    cubes.scale.z = 0.05 * res
    # the cubes' frame: the grid's (origin, rotation), so each cube is a cell, sides along the grid
    cubes.pose = Pose(position=Point(x=float(scenario.origin[0]), y=float(scenario.origin[1])),
                      orientation=yaw_quaternion(math.radians(scenario.rotation)))
    cubes.points = [Point(x=(c + 0.5) * res, y=(r + 0.5) * res, z=0.0)
                    for r, c in dict.fromkeys(measured_cells(path, scenario))]
    return MarkerArray(markers=[line, passes, cubes])
