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
from msg_adapters.evidence import evidence_from_multiarray, evidence_to_multiarray  # noqa: E402
from msg_adapters.grids import grid_probability, probability_grid  # noqa: E402
from msg_adapters.paths import (  # noqa: E402
    measured_cells,
    path_cells,
    pose_cell,
    pose_msg,
    quaternion_yaw,
    waypoints_to_path,
)
from search_planner.model.belief import BeliefState, DetectionError  # noqa: E402
from search_planner.model.cell_evidence import CellEvidence  # noqa: E402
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


def test_evidence_round_trip_with_counts_and_impossible_evidence():
    state = BeliefState(SMALL)
    for kind, cell, value in [("search", 2, 1), ("search", 2, 0), ("environment", 2, 1), ("search", 11, 3),
                              ("environment", 5, 0), ("environment", 5, 0)]:
        state.apply(kind, cell, value)
    state.evidence.log_lik_z[7, 1, 0] = -np.inf  # impossible evidence travels as -inf
    msg = evidence_to_multiarray(SMALL, state.evidence)
    # 3 x 4 cells, m = 2 environments, X = 2 object counts: 2*2 + 2 + 2 = 8 statistics per cell
    assert [(d.label, d.size) for d in msg.layout.dim] == [("rows", 3), ("cols", 4), ("statistics", 8)]
    evidence = evidence_from_multiarray(msg, SMALL)
    np.testing.assert_array_equal(evidence.log_lik_z, state.evidence.log_lik_z)
    np.testing.assert_array_equal(evidence.log_lik_y, state.evidence.log_lik_y)
    expected = np.zeros((12, 2), int)
    expected[2] = (2, 1)  # two z, one y
    expected[11] = (1, 0)
    expected[5] = (0, 2)
    np.testing.assert_array_equal(evidence.search_visits, expected[:, 0])
    np.testing.assert_array_equal(evidence.environment_visits, expected[:, 1])
    np.testing.assert_allclose(evidence.object_belief(SMALL)[:7], state.objects()[:7])
    # one cell's statistics by hand: log P(z=1|x,w) + log P(z=0|x,w) for x = 0, 1 (D, F of mud/sand)
    d, f = np.array([0.6, 0.9]), np.array([0.3, 0.1])
    z1 = np.stack([(1 - f) * f, d * (1 - f) + (1 - d) * (1 - f) * f], axis=1)  # P(z=1 | x, w) [w, x]
    z0 = np.stack([1 - f, (1 - d) * (1 - f)], axis=1)
    np.testing.assert_allclose(evidence.log_lik_z[2], np.log(z1 * z0))


@pytest.mark.parametrize("change, reason", [
    (lambda a: a.__setitem__((0, 0, 0), np.nan), "not NaN"),
    (lambda a: a.__setitem__((0, 0, 1), 0.5), "<= 0"),
    (lambda a: a.__setitem__((0, 0, 6), -1.0), "non-negative integers"),
    (lambda a: a.__setitem__((1, 2, 7), 1.5), "non-negative integers"),
])
def test_evidence_rejections(change, reason):
    tensor = from_multiarray(evidence_to_multiarray(SMALL, CellEvidence.empty(SMALL))).copy()
    change(tensor)
    with pytest.raises(ValueError, match=reason):
        evidence_from_multiarray(to_multiarray(tensor, ("rows", "cols", "statistics")), SMALL)
    with pytest.raises(ValueError, match="shape"):
        evidence_from_multiarray(to_multiarray(tensor[:, :, :7], ("rows", "cols", "statistics")), SMALL)


def test_pose_round_trip():
    msg = pose_msg(SMALL, 1, -1, math.pi / 2)
    assert (msg.pose.position.x, msg.pose.position.y) == (-2.5, 7.5)  # west lane cell of row 1
    assert quaternion_yaw(msg.pose.orientation) == pytest.approx(math.pi / 2)
    assert pose_cell(msg, SMALL) == (1, -1)
    msg.header.frame_id = "odom"
    with pytest.raises(ValueError, match="frame"):
        pose_cell(msg, SMALL)
