"""The simulated sensor on a rotated survey area (docs/planning.md "Which poses measure"): it
measures only along passes, not on a re-routed edge step or the recovery route over survey cells."""

import dataclasses

import numpy as np

from test.optional import need

need("rclpy")

from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from msg_adapters.paths import measured_cells, waypoints_to_path  # noqa: E402
from search_planner.model.lane_geometry import LaneGeometry  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.simulated_sensor import SimulatedSensor  # noqa: E402
from search_planner.planning.lanes import LanePlan, Pass  # noqa: E402
from search_planner.planning.planner import Planner  # noqa: E402
from test.ros_helpers import Probe, wait_for  # noqa: E402


def area_scenario():
    """``small`` (3 x 4) rotated 30 degrees on runs 0..1, 0..3, 0..3 with (0, 3) blocked: the east
    step from row 0 to row 1 is re-routed across to (1, 2) and along row 1; recovery at (2, -1)."""
    base = load_scenario("small")
    survey = np.ones((3, 4), bool)
    survey[0, 2:] = False
    blocked = np.zeros((3, 6), bool)
    blocked[0, 4] = True
    missions = {name: dataclasses.replace(m, end=(2, -1)) for name, m in base.missions.items()}
    return dataclasses.replace(base, rotation=30.0, lanes=LaneGeometry.from_masks(survey, blocked),
                               missions=missions)


def test_the_sensor_measures_only_along_passes(ros):
    scenario = area_scenario()
    lanes = Planner(scenario).lanes("search")
    plan = LanePlan((Pass(0, 2), Pass(1, 4), Pass(2, 2)))
    positions = lanes.positions(plan)
    # by hand: row 0 east, the re-routed step (1, 2), (1, 3), (1, 4), row 1 west, exit, step to
    # (2, -1), 2 cells of row 2, home over (2, 0) to (2, -1)
    assert positions == [(0, 0), (0, 1), (0, 2), (1, 2), (1, 3), (1, 4), (1, 3), (1, 2), (1, 1), (1, 0), (1, -1),
                         (2, -1), (2, 0), (2, 1), (2, 0), (2, -1)]
    measured = [(0, 0), (0, 1), (1, 3), (1, 2), (1, 1), (1, 0), (2, 0), (2, 1)]
    assert lanes.measured(plan) == measured
    path = waypoints_to_path(lanes.waypoints(plan, scenario), scenario.frame_id)
    assert measured_cells(path, scenario, end=(2, -1)) == measured

    sensor = ros.add(SimulatedSensor(context=ros.context, parameter_overrides=[Parameter("scenario", value="small")]))
    sensor.scenario = scenario  # the same grid and truth, on the area (no scenario file for it yet)
    probe = ros.add(Probe(ros.context))
    search = probe.listen(PointStamped, "detections/search", latched=False)
    probe.publish(type(path), "search/path", path, latched=True)  # latched, as the planners publish paths
    wait_for(lambda: len(search) >= len(measured), what=f"{len(measured)} search detections")
    cells = [scenario.cell_of(m.point.x, m.point.y) for m in search]
    assert cells == measured  # none on the re-routed step over (1, 2), (1, 3) or on the way home
    assert sensor.vehicles["search"].measured == measured
