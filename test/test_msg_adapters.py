"""msg_adapters: every conversion round-trips; detections are validated per docs/ros.md."""

import math

import numpy as np
import pytest

from test.optional import need

need("rclpy")

from geometry_msgs.msg import PointStamped  # noqa: E402

from msg_adapters.arrays import from_multiarray, to_multiarray  # noqa: E402
from msg_adapters.detections import detection_cell, detection_msg  # noqa: E402
from msg_adapters.diagnostics import counters_status  # noqa: E402
from msg_adapters.grids import grid_probability, probability_grid  # noqa: E402
from msg_adapters.paths import measured_cells, path_cells, quaternion_yaw, waypoints_to_path  # noqa: E402
from search_planner.model.belief import DetectionError  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.planning.lanes import LanePlan, LanesModel, Pass  # noqa: E402

SMALL = load_scenario("small")  # 3 x 4, resolution 5, origin (0, 0)


def test_multiarray_round_trip_and_layout():
    tensor = np.random.default_rng(0).random((3, 4, 2))
    msg = to_multiarray(tensor, ("rows", "cols", "environments"))
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [
        ("rows", 3, 24), ("cols", 4, 8), ("environments", 2, 2)]  # REP: stride = product of sizes below
    assert msg.layout.data_offset == 0
    np.testing.assert_array_equal(from_multiarray(msg), tensor)
    msg.layout.dim[1].stride = 7
    with pytest.raises(ValueError, match="row-major"):
        from_multiarray(msg)


def test_occupancy_grid_view():
    p = np.linspace(0, 1, 12)
    grid = probability_grid(SMALL, p)
    assert (grid.info.width, grid.info.height) == (4, 3) and grid.info.resolution == pytest.approx(5.0)
    assert grid.header.frame_id == "map"
    assert list(grid.data) == [round(100 * v) for v in p]
    np.testing.assert_allclose(grid_probability(grid).ravel(), np.round(100 * p) / 100)


def test_path_round_trip_with_headings():
    lanes = LanesModel(3, 4, 0, 0, 100, 2)
    plan = LanePlan((Pass(0, 4), Pass(1, 2)))
    waypoints = lanes.waypoints(plan, SMALL)
    path = waypoints_to_path(waypoints, "map")
    assert len(path.poses) == 1 + len(lanes.positions(plan))
    cells = path_cells(path, SMALL)
    assert cells == [(0, -1), *lanes.positions(plan)]
    assert measured_cells(path, SMALL) == lanes.measured(plan)
    yaws = [quaternion_yaw(p.pose.orientation) for p in path.poses]
    np.testing.assert_allclose(yaws, [w[2] for w in waypoints], atol=1e-12)
    # west -> east along row 0: yaw 0; the exit then the move up: +pi/2; back east -> west: pi
    assert yaws[1] == pytest.approx(0.0) and yaws[6] == pytest.approx(math.pi / 2)
    assert abs(yaws[-1]) == pytest.approx(math.pi)


def test_detection_round_trip():
    msg = detection_msg(SMALL, 2, 3, 4)
    assert (msg.point.x, msg.point.y) == pytest.approx(SMALL.cell_centre(2, 3))
    assert detection_cell(msg, SMALL) == (2 * 4 + 3, 4.0)


def _point(x, y, z, frame="map"):
    msg = PointStamped()
    msg.header.frame_id = frame
    msg.point.x, msg.point.y, msg.point.z = x, y, z
    return msg


@pytest.mark.parametrize(("msg", "reason"), [
    (_point(2.5, 2.5, 1, frame="odom"), "frame"),
    (_point(float("nan"), 2.5, 1), "non-finite"),
    (_point(2.5, 2.5, float("inf")), "non-finite"),
    (_point(-2.5, 2.5, 1), "outside the grid"),  # the west lane cell (col -1)
    (_point(22.5, 2.5, 1), "outside the grid"),  # the east lane cell (col = cols)
    (_point(2.5, 17.5, 1), "outside the grid"),
])
def test_detection_rejections(msg, reason):
    with pytest.raises(DetectionError, match=reason):
        detection_cell(msg, SMALL)


def test_diagnostics():
    array = counters_status("belief_server", {"applied": 3, "dropped": 1}, warn=True)
    status = array.status[0]
    assert status.name == "belief_server" and status.level == status.WARN
    assert {kv.key: kv.value for kv in status.values} == {"applied": "3", "dropped": "1"}
