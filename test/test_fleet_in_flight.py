"""A fleet re-planned in flight on ROS (docs/fleets.md "Interfaces"): search_planner tracks every
vehicle on ``search/<name>/pose`` and re-plans each within its band while simulated_sensor flies
them all; and a fleet's planner refuses a ``state_file``."""

import bisect
import subprocess
import time
from collections import Counter

import numpy as np
import yaml

from test.optional import need

need("rclpy")

from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from msg_adapters.evidence import evidence_from_multiarray, evidence_to_multiarray  # noqa: E402
from msg_adapters.paths import measured_cells, pose_cell, pose_msg  # noqa: E402
from search_planner.model.belief import BeliefState  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.planners import SearchPlanner  # noqa: E402
from search_planner.planning.fleet_planner import plan_fleet  # noqa: E402
from search_planner.planning.lanes import EAST, LaneState  # noqa: E402
from search_planner.planning.path_tracking import resume_index  # noqa: E402
from search_planner.planning.planner import Planner  # noqa: E402
from test.processes import BIN, start, stop  # noqa: E402
from test.ros_helpers import Probe, unique_namespace, wait_for  # noqa: E402
from test.test_fleet_scenario import fleet  # noqa: E402
from test.test_mission_processes import Timeline, stamp_ns  # noqa: E402

# 6 x 4 cells, two vehicles from opposite corners: on the whole rectangle every move off a pass runs
# along an outside column, so a vehicle measures exactly at the grid cells it reports (the test reads
# its measurements off its poses). No recovery cell (test_fleet_nodes.py flies one): the plans stay on
# the whole rectangle's fastest optimiser.
DOC = fleet({"name": "alpha", "budget": 16, "start": {"row": 0, "side": "west"}},
            {"name": "bravo", "budget": 14, "start": {"row": 5, "side": "east"}})
DOC["grid"].update(rows=6, cols=4)
DOC["layout"] = ["A B A A", "B A A B", "A A B B", "B B A A", "A B B A", "B A A B"]
DOC["regions"] = {"A": [0.7, 0.3], "B": [0.2, 0.8]}
BUDGETS = {"alpha": 16, "bravo": 14}
STARTS = {"alpha": (0, -1), "bravo": (5, 4)}


def rows_of(cells, scenario) -> set[int]:
    return {r for r, c in cells if scenario.contains(r, c)}


def test_a_vehicle_that_completes_a_pass_is_replanned_within_its_band(ros, tmp_path):
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(DOC))
    scenario = load_scenario(path)
    node = ros.add(SearchPlanner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("replan_on_update", value=True)]))
    probe = ros.add(Probe(ros.context))
    paths = {name: probe.listen(Path, f"search/{name}/path") for name in BUDGETS}
    assert probe.call(Trigger, "search/plan").success
    wait_for(lambda: all(paths.values()), what="the fleet plan")
    first = [pose_cell(p, scenario) for p in paths["alpha"][0].poses]
    rows = rows_of(first, scenario)
    band = (min(rows), max(rows))
    assert first[:7] == [(0, -1), (0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 4)]  # row 0 first, then row 1
    for r, c in first[:5]:  # along row 0: no pass completed yet, nothing re-planned (no belief changes here)
        probe.publish(PoseStamped, "search/alpha/pose", pose_msg(scenario, r, c, 0.0))
    wait_for(lambda: node.fleet_vehicles["alpha"].flight.tracker.reached == 4, what="alpha's poses")
    assert len(paths["alpha"]) == 1 and node.fleet_vehicles["alpha"].passes == 0
    probe.publish(PoseStamped, "search/alpha/pose", pose_msg(scenario, 0, 4, 0.0))  # steps out east: pass 1 done
    wait_for(lambda: len(paths["alpha"]) == 2, what="alpha's path re-planned after its pass")
    # by hand: 5 moves used, on row 0's east outside cell after a pass over row 0, row 0 visited once; the
    # rows outside alpha's band at the visit cap, so that its rest stays in the band
    visits = np.zeros((6, 4), int)
    visits[0] = 1
    visits[[r for r in range(6) if not band[0] <= r <= band[1]]] = DOC["missions"]["search"]["max_visits"]
    state = LaneState(used=5, row=0, col=None, side=EAST, last_pass_row=0, visits=visits)
    expected = Planner(scenario).plan("search", "proposed", state=state)
    second = paths["alpha"][-1]
    assert pose_cell(second.poses[0], scenario) == (0, 4) and len(second.poses) == 1 + expected.cost
    assert measured_cells(second, scenario) == expected.measured and expected.cost <= BUDGETS["alpha"] - 5
    assert rows_of(expected.measured, scenario) <= set(range(band[0], band[1] + 1))
    assert node.fleet_vehicles["alpha"].passes == 1 and node.replans[-1].budget_left == BUDGETS["alpha"] - 5
    time.sleep(0.3)
    assert len(paths["bravo"]) == 1  # the other vehicle flies on undisturbed


def test_a_replan_keeps_to_the_band_where_the_rows_beyond_are_worth_more(ros, tmp_path):
    """Rows 1 and 2 of alpha's band already searched to the cap (evidence from elsewhere): re-planned on
    that evidence, alpha can only fly row 0 again, though bravo's rows would be worth more to it."""
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(DOC))
    scenario = load_scenario(path)
    cap = DOC["missions"]["search"]["max_visits"]
    node = ros.add(SearchPlanner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("replan_on_update", value=True)]))
    probe = ros.add(Probe(ros.context))
    paths = probe.listen(Path, "search/alpha/path")
    assert probe.call(Trigger, "search/plan").success
    wait_for(lambda: paths, what="the fleet plan")
    first = [pose_cell(p, scenario) for p in paths[0].poses]
    assert rows_of(first, scenario) == {0, 1, 2}  # alpha's band: rows 0..2
    for r, c in first[:5]:  # to (0, 3), heading east on its first pass
        probe.publish(PoseStamped, "search/alpha/pose", pose_msg(scenario, r, c, 0.0))
    wait_for(lambda: node.fleet_vehicles["alpha"].flight.tracker.reached == 4, what="alpha's poses")
    core = BeliefState(scenario)
    for r in (1, 2):
        for c in range(4):
            for _ in range(cap):
                core.apply("search", r * 4 + c, 0)
    probe.publish(Float64MultiArray, "belief/evidence", evidence_to_multiarray(scenario, core.evidence), latched=True)
    wait_for(lambda: len(paths) == 2, what="alpha's path re-planned on the evidence")
    # by hand: 4 moves used, at (0, 3) heading east, row 0's first 4 cells measured once, rows 1 and 2 at the
    # cap (the evidence), rows 3..5 at the cap (not alpha's band)
    visits = np.full((6, 4), cap)
    visits[0] = 1
    state = LaneState(used=4, row=0, col=3, side=EAST, last_pass_row=None, visits=visits)
    expected = Planner(scenario).plan("search", "proposed", state=state, evidence=core.evidence)
    second = paths[-1]
    assert pose_cell(second.poses[0], scenario) == (0, 3) and len(second.poses) == 1 + expected.cost
    assert measured_cells(second, scenario) == expected.measured
    assert rows_of(measured_cells(second, scenario), scenario) <= {0}
    visits[3:] = 0  # the same vehicle free to leave its band would fly to bravo's rows
    free = Planner(scenario).plan("search", "proposed", state=LaneState(4, 0, 3, EAST, None, visits),
                                  evidence=core.evidence)
    assert rows_of(free.measured, scenario) & {3, 4, 5}


def test_fleet_replanned_in_flight_by_separate_processes(ros, tmp_path):
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(DOC))
    scenario = load_scenario(path)
    cap = DOC["missions"]["search"]["max_visits"]
    kinds = tuple(f"search/{name}" for name in BUDGETS)
    ns = unique_namespace("fleet_in_flight")
    timeline = ros.add(Timeline(ros.context, ns, kinds))
    evidence = timeline.listen(Float64MultiArray, "belief/evidence")
    processes = [start(BIN / "belief_server", f"scenario:={path}", namespace=ns),
                 start(BIN / "simulated_sensor", f"scenario:={path}", "speed:=4.0", "seed:=5", namespace=ns)]
    try:
        wait_for(lambda: evidence and all(timeline.count_publishers(f"{k}/pose") for k in kinds)
                 and timeline.count_subscribers("detections/search") > 1, timeout=30, what="server and sensor")
        time.sleep(1.0)  # the sensor matches the timeline's subscriptions too
        # planned on request once the timeline hears the planner's paths: a plan at start could be
        # published before they match and then be replaced by a re-plan (paths are latched, depth 1)
        processes.append(start(BIN / "search_planner", f"scenario:={path}", "replan_on_update:=true",
                               namespace=ns))
        wait_for(lambda: all(timeline.count_publishers(f"{k}/path") for k in kinds), timeout=30,
                 what="the planner's paths")
        time.sleep(1.0)  # and the sensor's subscriptions match the planner too
        assert timeline.call(Trigger, "search/plan", timeout=30).success
        wait_for(lambda: timeline.last_pose and time.monotonic() - timeline.last_pose > 1.5, timeout=60,
                 what="the end of the fleet's mission (no move for 1.5 s)")
        # the bands: the fleet plan on the prior (nothing was measured before it), planned here
        expected = {v.name: v.band for v in plan_fleet(Planner(scenario), "proposed").fleet.vehicles}
        bands, flown_cells = {}, []
        for name, kind in zip(BUDGETS, kinds, strict=True):
            poses = [pose_cell(m, scenario) for m in timeline.of(f"{kind}/pose")]
            stamps = [stamp_ns(m) for m in timeline.of(f"{kind}/pose")]
            paths = timeline.of(f"{kind}/path")
            # flown from its start, one move per pose, within its budget
            assert poses[0] == STARTS[name]
            assert all(abs(r1 - r0) + abs(c1 - c0) == 1 for (r0, c0), (r1, c1) in zip(poses, poses[1:], strict=False))
            assert 1 <= len(poses) - 1 <= BUDGETS[name], name
            # its band: the rows its first path measures; everything it measured lies in it
            first = rows_of([pose_cell(p, scenario) for p in paths[0].poses], scenario)
            bands[name] = (min(first), max(first))
            assert bands[name] == expected[name], (name, bands[name], expected[name])
            assert rows_of(poses, scenario) <= set(range(bands[name][0], bands[name][1] + 1)), name
            flown_cells += [p for p in poses if scenario.contains(*p)]
            # each re-published path starts at a cell the vehicle had reached when it was published, agrees
            # with its moves since and fits the budget left there
            for index, msg in enumerate(paths[1:], start=1):
                cells = [pose_cell(p, scenario) for p in msg.poses]
                # before its first pose the vehicle is at its start (a re-plan on the belief can come
                # before it moves: one more path from the start)
                flown = poses[: bisect.bisect_left(stamps, stamp_ns(msg))] or [STARTS[name]]
                at = resume_index(flown, cells)
                assert at is not None, f"{kind} path {index} (from {cells[0]}) is not the way the vehicle flew"
                begin = len(flown) - 1 - at
                assert flown[begin] == cells[0] and begin + len(cells) - 1 <= BUDGETS[name], (kind, index)
            # a completed pass (a grid cell, then an outside cell, the flight going on) is followed by a re-plan
            ends = [t + 1 for t in range(len(poses) - 2)
                    if scenario.contains(*poses[t]) and not scenario.contains(*poses[t + 1])]
            if ends:
                assert any(stamp_ns(m) > stamps[ends[0]] for m in paths[1:]), f"{kind}: no re-plan after its pass"
        assert all(len(timeline.of(f"{k}/path")) >= 2 for k in kinds)  # both vehicles complete a pass here
        (a0, a1), (b0, b1) = bands.values()
        assert a1 < b0 or b1 < a0  # disjoint bands
        counts = Counter(flown_cells)
        assert max(counts.values()) <= cap
        # every measurement on the wire is one of those, and the belief server counted exactly them
        assert Counter(scenario.cell_of(m.point.x, m.point.y) for m in timeline.of("detections/search")) == counts
        expected = np.bincount([r * scenario.cols + c for r, c in flown_cells], minlength=scenario.n_cells)
        wait_for(lambda: np.array_equal(evidence_from_multiarray(evidence[-1], scenario).search_visits, expected),
                 what="the visit counts")
    finally:
        codes = stop(processes)
    assert codes == [0, 0, 0], [p.stdout.read() for p in processes]


def test_fleet_planner_refuses_a_state_file(tmp_path):
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(DOC))
    run = subprocess.run([str(BIN / "search_planner"), "--ros-args", "-p", f"scenario:={path}",
                          "-p", f"state_file:={tmp_path / 'state.npz'}"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2, run.stdout + run.stderr
    assert "state_file = " in run.stderr and "a fleet's flights are not persisted" in run.stderr
    assert not (tmp_path / "state.npz").exists()
