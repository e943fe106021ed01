"""The nodes in-process with real rclpy: beliefs equal the core's Bayes updates, malformed detections
are dropped and counted, late joiners get the latest belief and path, the state file survives a
restart, parameters are validated when set."""

import math
import time

import numpy as np
import pytest

from test.optional import need

need("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PointStamped, PoseStamped  # noqa: E402
from nav_msgs.msg import OccupancyGrid, Path  # noqa: E402
from nav_msgs.srv import GetMap  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from msg_adapters.arrays import from_multiarray, to_multiarray  # noqa: E402
from msg_adapters.detections import detection_msg  # noqa: E402
from msg_adapters.evidence import evidence_to_multiarray  # noqa: E402
from msg_adapters.paths import measured_cells, pose_msg, waypoints_to_path  # noqa: E402
from search_planner.model.belief import BeliefState  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.belief_server import BeliefServer  # noqa: E402
from search_planner.nodes.planners import CharacterizationPlanner, SearchPlanner  # noqa: E402
from search_planner.nodes.simulated_sensor import SimulatedSensor  # noqa: E402
from search_planner.planning.lanes import EAST, LaneState  # noqa: E402
from search_planner.planning.planner import Planner  # noqa: E402
from test.ros_helpers import Probe, wait_for  # noqa: E402

SMALL = load_scenario("small")
SCENARIO = [Parameter("scenario", value="small")]


def counters(probe):
    msgs = probe.received["diagnostics"]
    if not msgs:
        return None
    values = {kv.key: int(kv.value) for kv in msgs[-1].status[0].values}
    return values["applied"], values["dropped"]


def start_server(ros, **params):
    overrides = SCENARIO + [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(BeliefServer(context=ros.context, parameter_overrides=overrides))


def listening_probe(ros, name="probe"):
    probe = ros.add(Probe(ros.context, name))
    probe.listen(Float64MultiArray, "belief/environment")
    probe.listen(Float64MultiArray, "belief/objects")
    probe.listen(OccupancyGrid, "belief/object_certainty")
    probe.listen(DiagnosticArray, "diagnostics", latched=False)
    return probe


def test_belief_server_applies_detections_like_the_core(ros):
    start_server(ros)
    probe = listening_probe(ros)
    wait_for(lambda: probe.received["belief/objects"] and probe.received["belief/environment"], what="the prior")
    np.testing.assert_allclose(from_multiarray(probe.received["belief/environment"][-1]).reshape(-1, 2),
                               SMALL.env_prior)
    detections = [("search", 0, 2, 1), ("environment", 0, 2, 1), ("search", 1, 1, 0), ("search", 0, 2, 3),
                  ("environment", 2, 3, 0)]
    core = BeliefState(SMALL)
    for kind, r, c, v in detections:
        probe.publish(PointStamped, f"detections/{kind}", detection_msg(SMALL, r, c, v))
        core.apply(kind, r * SMALL.cols + c, v)
    wait_for(lambda: counters(probe) == (5, 0), what="5 applied detections")
    wait_for(lambda: np.allclose(from_multiarray(probe.received["belief/objects"][-1]).reshape(-1, 2),
                                 core.objects(), atol=1e-12), what="the updated belief")
    np.testing.assert_allclose(from_multiarray(probe.received["belief/environment"][-1]).reshape(-1, 2),
                               core.environment(), atol=1e-12)
    certainty = probe.received["belief/object_certainty"][-1]
    assert list(certainty.data) == [round(100 * p) for p in core.object_certainty()]
    served = probe.call(GetMap, "belief/get_object_certainty").map
    assert list(served.data) == list(certainty.data) and served.info.width == SMALL.cols


def test_malformed_detections_are_dropped_and_counted(ros):
    start_server(ros)
    probe = listening_probe(ros)
    wait_for(lambda: probe.received["belief/objects"], what="the prior")
    prior = from_multiarray(probe.received["belief/objects"][-1]).copy()
    bad = []
    for frame, x, y, z, kind in [("odom", 2.5, 2.5, 1, "search"),  # another frame
                                 ("map", float("nan"), 2.5, 1, "search"),  # non-finite
                                 ("map", -2.5, 2.5, 1, "search"),  # west lane cell: outside the grid
                                 ("map", 22.5, 2.5, 1, "environment"),  # east lane cell
                                 ("map", 2.5, 99.0, 1, "search"),  # outside the grid
                                 ("map", 2.5, 2.5, 1.5, "search"),  # non-integral count
                                 ("map", 2.5, 2.5, -1, "search"),  # negative count
                                 ("map", 2.5, 2.5, 2, "environment"),  # environment index out of range (m = 2)
                                 ("map", 2.5, 2.5, 0.5, "environment")]:  # non-integral index
        msg = PointStamped()
        msg.header.frame_id = frame
        msg.point.x, msg.point.y, msg.point.z = x, y, float(z)
        bad.append((kind, msg))
    for kind, msg in bad:
        probe.publish(PointStamped, f"detections/{kind}", msg)
    wait_for(lambda: counters(probe) == (0, len(bad)), what="9 dropped detections")
    np.testing.assert_array_equal(from_multiarray(probe.received["belief/objects"][-1]), prior)
    # the node still works after them
    probe.publish(PointStamped, "detections/search", detection_msg(SMALL, 0, 0, 1))
    wait_for(lambda: counters(probe) == (1, len(bad)), what="a good detection after the bad ones")
    assert probe.received["diagnostics"][-1].status[0].level == DiagnosticStatus.WARN  # some were dropped


def test_late_joiner_gets_latest_belief_and_reset(ros):
    start_server(ros)
    probe = listening_probe(ros)
    wait_for(lambda: probe.received["belief/objects"], what="the prior")
    probe.publish(PointStamped, "detections/search", detection_msg(SMALL, 1, 2, 2))
    wait_for(lambda: counters(probe) == (1, 0) and len(probe.received["belief/objects"]) >= 2,
             what="one applied detection")  # topics are not ordered with each other: wait for both
    latest = from_multiarray(probe.received["belief/objects"][-1])
    late = listening_probe(ros, "late")
    wait_for(lambda: late.received["belief/objects"], what="the latched belief")
    np.testing.assert_array_equal(from_multiarray(late.received["belief/objects"][-1]), latest)
    assert len(late.received["belief/objects"]) == 1
    assert probe.call(Trigger, "belief/reset").success
    wait_for(lambda: counters(probe) == (0, 0), what="the reset")
    np.testing.assert_allclose(from_multiarray(probe.received["belief/objects"][-1]).reshape(-1, 2),
                               np.tile(SMALL.object_prior, (12, 1)))


def test_state_file_survives_a_restart(ros, tmp_path):
    state = tmp_path / "belief.npz"
    server = start_server(ros, state_file=str(state))
    probe = listening_probe(ros)
    core = BeliefState(SMALL)
    for r, c, v in [(0, 0, 1), (2, 3, 0), (1, 1, 2)]:
        probe.publish(PointStamped, "detections/search", detection_msg(SMALL, r, c, v))
        core.apply("search", r * SMALL.cols + c, v)
    probe.publish(PointStamped, "detections/environment", detection_msg(SMALL, 2, 3, 1))
    core.apply("environment", 2 * SMALL.cols + 3, 1)
    wait_for(lambda: counters(probe) == (4, 0), what="4 applied detections")
    wait_for(lambda: np.allclose(from_multiarray(probe.received["belief/objects"][-1]).reshape(-1, 2),
                                 core.objects(), atol=1e-12), what="the updated belief")
    wait_for(lambda: state.exists(), what="the state file")
    before = from_multiarray(probe.received["belief/objects"][-1]).copy()
    ros.remove(server)
    restarted = start_server(ros, state_file=str(state))
    assert (restarted.state.counters.applied, restarted.state.counters.dropped) == (4, 0)
    after = listening_probe(ros, "after")
    wait_for(lambda: after.received["belief/objects"], what="the restored belief")
    np.testing.assert_array_equal(from_multiarray(after.received["belief/objects"][-1]), before)


def test_search_planner_path_accuracy_and_late_joiner(ros):
    planner = ros.add(SearchPlanner(context=ros.context, parameter_overrides=SCENARIO))
    probe = ros.add(Probe(ros.context))
    probe.listen(Path, "search/path")
    probe.listen(Float64, "search/anticipated_accuracy")
    answer = probe.call(Trigger, "search/plan")
    assert answer.success and "search/proposed" in answer.message
    wait_for(lambda: probe.received["search/path"] and probe.received["search/anticipated_accuracy"], what="path")
    expected = Planner(SMALL).plan("search", "proposed")
    path = probe.received["search/path"][-1]
    assert path.header.frame_id == "map" and len(path.poses) == 1 + expected.cost
    assert measured_cells(path, SMALL) == expected.measured
    assert probe.received["search/anticipated_accuracy"][-1].data == pytest.approx(math.exp(expected.objective))
    late = ros.add(Probe(ros.context, "late"))
    late.listen(Path, "search/path")
    wait_for(lambda: late.received["search/path"], what="the latched path")
    assert len(late.received["search/path"][-1].poses) == len(path.poses)
    del planner


def test_replan_on_update_follows_the_belief(ros):
    ros.add(CharacterizationPlanner(context=ros.context,
                                    parameter_overrides=SCENARIO + [Parameter("replan_on_update", value=True),
                                                                    Parameter("plan_on_start", value=True),
                                                                    Parameter("method", value="entropy")]))
    probe = ros.add(Probe(ros.context))
    paths = probe.listen(Path, "characterization/path")
    belief = np.array(SMALL.env_prior)
    belief[:4] = [[0.5, 0.5]] * 4  # make row 0 the most uncertain
    probe.publish(Float64MultiArray, "belief/environment", to_multiarray(belief.reshape(3, 4, 2), ("r", "c", "m")),
                  latched=True)
    wait_for(lambda: paths, what="a path re-planned on the new belief")
    expected = Planner(SMALL).plan("characterization", "entropy", env_belief=belief)
    assert measured_cells(paths[-1], SMALL) == expected.measured


def test_parameters_are_validated_when_set(ros):
    node = ros.add(SearchPlanner(context=ros.context, parameter_overrides=SCENARIO))
    result = node.set_parameters([Parameter("method", value="entropy")])[0]
    assert not result.successful and "not defined for the search vehicle" in result.reason
    result = node.set_parameters([Parameter("mode", value="sideways")])[0]
    assert not result.successful and "mode = 'sideways'" in result.reason
    assert node.set_parameters([Parameter("mode", value="combined")])[0].successful
    assert node.set_parameters([Parameter("method", value="entropy")])[0].successful  # defined in combined mode
    assert not node.set_parameters([Parameter("scenario", value="paper")])[0].successful  # read-only
    sensor = ros.add(SimulatedSensor(context=ros.context, parameter_overrides=SCENARIO))
    assert "rate" in [d.name for d in sensor.describe_parameters(["rate"])]
    assert sensor.describe_parameters(["rate"])[0].description


def test_simulated_sensor_flies_a_path_once(ros):
    sensor = ros.add(SimulatedSensor(context=ros.context, parameter_overrides=SCENARIO))
    probe = ros.add(Probe(ros.context))
    env = probe.listen(PointStamped, "detections/environment", latched=False)
    search = probe.listen(PointStamped, "detections/search", latched=False)
    truth = probe.listen(OccupancyGrid, "ground_truth/environment")
    planner = ros.add(CharacterizationPlanner(context=ros.context, parameter_overrides=SCENARIO))
    wait_for(lambda: truth, what="ground truth")
    assert list(truth[-1].data) == sensor.truth.environment.tolist()
    probe.call(Trigger, "characterization/plan")
    n = len(planner.last.measured)
    wait_for(lambda: len(env) == n, what=f"{n} environment detections")
    assert not search
    assert all(0 <= m.point.z < 2 and m.point.z == int(m.point.z) for m in env)
    assert sensor.paths_flown == 1


def test_names_are_relative_so_namespaces_work(ros):
    ros.add(BeliefServer(context=ros.context, namespace="auv2", parameter_overrides=SCENARIO))
    inside = ros.add(Probe(ros.context, "inside", namespace="auv2"))
    outside = ros.add(Probe(ros.context, "outside"))
    got_inside = inside.listen(Float64MultiArray, "belief/objects")
    got_outside = outside.listen(Float64MultiArray, "belief/objects")
    wait_for(lambda: got_inside, what="/auv2/belief/objects")
    assert inside.call(Trigger, "belief/reset").success  # /auv2/belief/reset
    assert not got_outside and not outside.count_publishers("/belief/objects")
    assert inside.count_publishers("/auv2/belief/objects") == 1


def test_simulated_sensor_flies_at_speed_and_switches_paths(ros):
    sensor = ros.add(SimulatedSensor(context=ros.context,
                                     parameter_overrides=SCENARIO + [Parameter("speed", value=5.0)]))
    probe = ros.add(Probe(ros.context))
    poses = probe.listen(PoseStamped, "search/pose", latched=False)
    search = probe.listen(PointStamped, "detections/search", latched=False)
    plan = Planner(SMALL).plan("search", "proposed")
    path = waypoints_to_path(plan.lanes.waypoints(plan.plan, SMALL), "map")
    cells = [SMALL.cell_of(p.pose.position.x, p.pose.position.y) for p in path.poses]
    wait_for(lambda: sensor.count_subscribers("search/pose") and sensor.count_subscribers("detections/search"),
             what="discovery")
    probe.publish(Path, "search/path", path, latched=True)
    wait_for(lambda: len(poses) >= 4, what="the vehicle's first moves")  # at waypoint 3 (5 moves/s)
    # a new path from where the vehicle is, 2 more moves: taken up there
    shorter = Path(header=path.header, poses=path.poses[3:6])
    shorter.header.stamp.sec = 1
    probe.publish(Path, "search/path", shorter, latched=True)
    wait_for(lambda: sensor.finished("search") and len(poses) == 6, what="the end of the shorter path")
    elsewhere = Path(header=path.header, poses=path.poses[7:])  # starts where the vehicle never was
    elsewhere.header.stamp.sec = 2
    probe.publish(Path, "search/path", elsewhere, latched=True)
    wait_for(lambda: sensor.paths_refused == 1, what="the refusal")
    flown = [SMALL.cell_of(p.pose.position.x, p.pose.position.y) for p in poses]
    assert flown == cells[:6]  # the start, then one pose per move
    measured = [c for c in cells[1:6] if SMALL.contains(*c)]
    wait_for(lambda: len(search) == len(measured), what="a detection per measured cell")
    assert [SMALL.cell_of(m.point.x, m.point.y) for m in search] == measured
    assert sensor.vehicles["search"].moves == 5 and sensor.paths_flown == 2


def test_planner_replans_from_the_vehicle_pose_on_the_whole_belief(ros):
    node = ros.add(SearchPlanner(context=ros.context, parameter_overrides=SCENARIO))
    probe = ros.add(Probe(ros.context))
    paths = probe.listen(Path, "search/path")
    assert probe.call(Trigger, "search/plan").success
    wait_for(lambda: paths, what="the open-loop path")
    first = [SMALL.cell_of(p.pose.position.x, p.pose.position.y) for p in paths[-1].poses]
    assert first[:4] == [(0, -1), (0, 0), (0, 1), (0, 2)]  # the open-loop plan starts along row 0
    # the vehicle has flown 3 moves, measuring (0,0), (0,1), (0,2) with z = 1, 0, 2
    core = BeliefState(SMALL)
    for col, z in ((0, 1), (1, 0), (2, 2)):
        core.apply("search", col, z)
    probe.publish(Float64MultiArray, "belief/evidence", evidence_to_multiarray(SMALL, core.evidence), latched=True)
    for r, c in first[:4]:
        probe.publish(PoseStamped, "search/pose", pose_msg(SMALL, r, c, 0.0))
    wait_for(lambda: node.flight.tracker.reached == 3 and node.evidence is not None, what="the poses and evidence")
    assert probe.call(Trigger, "search/plan").success
    wait_for(lambda: len(paths) == 2, what="the re-planned path")
    # expected: the continuation from cell (0, 2) heading east after 3 moves, written out by hand
    visits = np.zeros((3, 4), int)
    visits[0, :3] = 1
    state = LaneState(used=3, row=0, col=2, side=EAST, visits=visits)
    expected = Planner(SMALL).plan("search", "proposed", state=state, evidence=core.evidence)
    second = [SMALL.cell_of(p.pose.position.x, p.pose.position.y) for p in paths[-1].poses]
    assert second[0] == (0, 2) and len(second) == 1 + expected.cost and expected.cost <= 14 - 3
    assert measured_cells(paths[-1], SMALL) == expected.measured
    # a pose off the rest of the path is counted and changes nothing
    probe.publish(PoseStamped, "search/pose", pose_msg(SMALL, 2, 3, 0.0))
    wait_for(lambda: node.ignored["poses_off_path"] == 1, what="the off-path pose")
    assert node.flight.tracker.reached == 0
    # at the end of the path with the budget spent (docs/ros.md "Triggers and the end of a mission"):
    # the mission is complete, a trigger plans nothing and the last path stays
    for r, c in second:
        probe.publish(PoseStamped, "search/pose", pose_msg(SMALL, r, c, 0.0))
    wait_for(lambda: node.flight.tracker.finished, what="the end of the path")
    assert node.budget_left() == 0
    answer = probe.call(Trigger, "search/plan")
    assert answer.success and answer.message == "search: mission complete, the budget is spent"
    time.sleep(0.3)
    assert len(paths) == 2 and len(node.replans) == 2


def test_planner_ignores_and_counts_malformed_evidence_and_poses(ros):
    node = ros.add(SearchPlanner(context=ros.context, parameter_overrides=SCENARIO))
    probe = ros.add(Probe(ros.context))
    paths = probe.listen(Path, "search/path")
    wrong = to_multiarray(np.zeros((3, 4, 7)), ("rows", "cols", "statistics"))  # 8 statistics per cell expected
    probe.publish(Float64MultiArray, "belief/evidence", wrong, latched=True)
    pose = pose_msg(SMALL, 0, 0, 0.0)
    pose.header.frame_id = "odom"
    probe.publish(PoseStamped, "search/pose", pose)
    wait_for(lambda: node.ignored["evidence_ignored"] == 1 and node.ignored["poses_ignored"] == 1, what="both counted")
    assert node.evidence is None and node.pose_cell is None
    assert probe.call(Trigger, "search/plan").success  # still plans, from the mission start on the prior
    wait_for(lambda: paths, what="the path")
    assert measured_cells(paths[-1], SMALL) == Planner(SMALL).plan("search", "proposed").measured


def test_replan_on_update_replans_when_a_pass_is_completed(ros):
    node = ros.add(SearchPlanner(context=ros.context,
                                 parameter_overrides=SCENARIO + [Parameter("replan_on_update", value=True)]))
    probe = ros.add(Probe(ros.context))
    paths = probe.listen(Path, "search/path")
    assert probe.call(Trigger, "search/plan").success
    wait_for(lambda: paths, what="the open-loop path")
    for r, c in [(0, -1), (0, 0), (0, 1), (0, 2), (0, 3)]:  # along row 0: no pass completed yet
        probe.publish(PoseStamped, "search/pose", pose_msg(SMALL, r, c, 0.0))
    wait_for(lambda: node.flight.tracker.reached == 4, what="the poses")
    assert len(paths) == 1 and node.passes == 0
    probe.publish(PoseStamped, "search/pose", pose_msg(SMALL, 0, 4, 0.0))  # steps out east: pass 1 done
    wait_for(lambda: len(paths) == 2, what="the path re-planned after the pass")
    # expected by hand: 5 moves used, on the east outside cell of row 0 after a pass over row 0
    visits = np.zeros((3, 4), int)
    visits[0] = 1
    state = LaneState(used=5, row=0, col=None, side=EAST, last_pass_row=0, visits=visits)
    expected = Planner(SMALL).plan("search", "proposed", state=state)
    assert SMALL.cell_of(paths[-1].poses[0].pose.position.x, paths[-1].poses[0].pose.position.y) == (0, 4)
    assert len(paths[-1].poses) == 1 + expected.cost and measured_cells(paths[-1], SMALL) == expected.measured
    assert node.passes == 1 and node.replans[-1].budget_left == 14 - 5


def test_simulated_sensor_refuses_a_malformed_path_and_keeps_flying(ros):
    """A path with a NaN, an infinite or an off-lane pose, or in another frame, is refused with a
    counter (it used to stop the node); the path it was flying stays, and a good path is taken up."""
    sensor = ros.add(SimulatedSensor(context=ros.context, parameter_overrides=SCENARIO))
    plan = Planner(SMALL).plan("search", "proposed")
    good = waypoints_to_path(plan.lanes.waypoints(plan.plan, SMALL), "map")
    bad = []
    for i, (x, y) in enumerate([(math.nan, 2.5), (math.inf, 2.5), (-50.0, 2.5)]):
        path = waypoints_to_path(plan.lanes.waypoints(plan.plan, SMALL), "map")
        path.header.stamp.sec = i + 1  # distinct paths
        path.poses[3].pose.position.x, path.poses[3].pose.position.y = x, y
        bad.append(path)
    other = waypoints_to_path(plan.lanes.waypoints(plan.plan, SMALL), "odom")
    other.header.stamp.sec = 9
    for path in [*bad, other]:
        sensor._on_path("search", path)
    assert sensor.paths_refused == 4 and "search" not in sensor.vehicles
    sensor._on_path("search", good)
    assert sensor.paths_flown == 1 and sensor.vehicles["search"].finished
