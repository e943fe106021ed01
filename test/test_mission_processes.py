"""All four nodes as separate processes complete a mission, open loop and re-planned in flight; the
colcon-installed executables start."""

import bisect
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from test.optional import need

need("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped, PoseStamped  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from msg_adapters.arrays import from_multiarray  # noqa: E402
from msg_adapters.detections import detection_cell  # noqa: E402
from msg_adapters.evidence import evidence_from_multiarray  # noqa: E402
from msg_adapters.paths import measured_cells, pose_cell  # noqa: E402
from search_planner.model.belief import BeliefState  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.common import DETECTION_QOS, POSE_QOS  # noqa: E402
from search_planner.planning.path_tracking import resume_index  # noqa: E402
from search_planner.planning.planner import Planner  # noqa: E402
from test.processes import BIN, start, stop  # noqa: E402
from test.ros_helpers import PROBE_LATCHED_QOS, Probe, unique_namespace, wait_for  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NODES = ("belief_server", "characterization_planner", "search_planner", "simulated_sensor")


def applied(probe: Probe) -> int:
    """belief_server's latest ``applied`` count (the planners publish on ``diagnostics`` too)."""
    for msg in reversed(probe.received["diagnostics"]):
        values = {kv.key: kv.value for kv in msg.status[0].values}
        if msg.status[0].name == "belief_server" and "applied" in values:
            return int(values["applied"])
    return -1


def test_four_processes_fly_a_mission(ros):
    scenario = load_scenario("small")
    ns = unique_namespace("four")  # no other test's nodes on these topics
    processes = [start(BIN / name, "scenario:=small", namespace=ns) for name in NODES]
    try:
        probe = ros.add(Probe(ros.context, namespace=ns))
        probe.listen(DiagnosticArray, "diagnostics", latched=False)
        beliefs = probe.listen(Float64MultiArray, "belief/objects")
        env_beliefs = probe.listen(Float64MultiArray, "belief/environment")
        paths = probe.listen(PathMsg, "characterization/path")
        search_paths = probe.listen(PathMsg, "search/path")
        heard = {k: probe.listen(PointStamped, f"detections/{k}", latched=False) for k in ("environment", "search")}
        wait_for(lambda: beliefs, timeout=20, what="the prior from belief_server")
        # detections sent before the server matches them are lost: wait for the whole graph (the probe
        # subscribes the detections itself, so the server makes it two)
        wait_for(lambda: all(probe.count_publishers(t) and probe.count_subscribers(t) > 1
                             for t in ("detections/environment", "detections/search"))
                 and probe.count_subscribers("belief/evidence") == 2, timeout=30, what="every process in the graph")
        time.sleep(1.0)  # let every process discover every other
        assert probe.call(Trigger, "characterization/plan", timeout=20).success
        wait_for(lambda: paths, what="the characterization path")
        n_char = len(measured_cells(paths[-1], scenario))
        wait_for(lambda: applied(probe) == n_char, what=f"{n_char} environment detections applied")
        time.sleep(0.5)  # the search planner receives the updated belief
        assert probe.call(Trigger, "search/plan", timeout=20).success
        wait_for(lambda: search_paths, what="the search path")
        n_search = len(measured_cells(search_paths[-1], scenario))
        wait_for(lambda: applied(probe) == n_char + n_search, what="all detections applied")
        wait_for(lambda: len(heard["search"]) == n_search, what="the search detections")
        # the published belief is the core's Bayes update of exactly the detections on the wire
        core = BeliefState(scenario)
        for kind in ("environment", "search"):
            for msg in heard[kind]:
                core.apply(kind, *detection_cell(msg, scenario))
        wait_for(lambda: np.allclose(from_multiarray(beliefs[-1]).reshape(-1, scenario.max_count + 1),
                                     core.objects(), atol=1e-12), what="the final belief")
        # the search path was re-planned on the belief after characterization
        after_char = BeliefState(scenario)
        for msg in heard["environment"]:
            after_char.apply("environment", *detection_cell(msg, scenario))
        expected = Planner(scenario).plan("search", "proposed", env_belief=after_char.environment())
        assert measured_cells(search_paths[-1], scenario) == expected.measured
        np.testing.assert_allclose(from_multiarray(env_beliefs[-1]).reshape(-1, 2), core.environment(), atol=1e-12)
    finally:
        codes = stop(processes)
    assert codes == [0, 0, 0, 0], [p.stdout.read() for p in processes]


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class Timeline(Probe):
    """Records the poses and paths of ``vehicles`` (``search``, or a fleet's ``search/<name>``) and
    the search detections, and when the latest pose arrived."""

    def __init__(self, context, namespace: str, vehicles: tuple[str, ...] = ("search",)) -> None:
        super().__init__(context, "timeline", namespace)
        self.events: list[tuple[str, object]] = []
        self.last_pose = 0.0  # time.monotonic() of the latest pose
        self._lock = threading.Lock()
        # every path kept: a latched subscription of depth 1 keeps only the newest of those that queue
        # while this process stalls (the re-plan after a pass replaced the first plan in one CI run)
        topics = [(f"{v}/{what}", msg_type, qos) for v in vehicles
                  for what, msg_type, qos in (("pose", PoseStamped, POSE_QOS), ("path", PathMsg, PROBE_LATCHED_QOS))]
        for topic, msg_type, qos in [*topics, ("detections/search", PointStamped, DETECTION_QOS)]:
            self.create_subscription(msg_type, topic, lambda m, t=topic: self._record(t, m), qos)

    def _record(self, topic: str, msg) -> None:
        with self._lock:
            self.events.append((topic, msg))
            if topic.endswith("/pose"):
                self.last_pose = time.monotonic()

    def of(self, topic: str) -> list:
        with self._lock:
            return [m for t, m in self.events if t == topic]


def test_mission_replanned_in_flight_by_separate_processes(ros):
    """search_planner (replan_on_update) re-plans while simulated_sensor flies at 3 moves/s.

    Each path is checked against the poses *published before it* (header stamps: one clock on one
    machine), not against the poses this test had received when the path arrived. The test used to
    take its arrival order for the planner's view, and failed now and then in suite runs ("path 26
    (from (2, 0)) is not the way the vehicle flew from there"). Cause, from recordings of every
    message: when the test process stalls (a long GC pause of the suite's big process; reproduced
    by holding its GIL for 1.2-1.3 s, which failed 2 of 2 runs with the same message), poses and a
    path queue up, and rclpy's executor drains them one message per subscription per wait, so the
    path is recorded after only the first of the poses published before it (their stamps are
    earlier). simulated_sensor took up every path in all 37 recorded runs (none refused): the
    planner was right, the test misread the delivery order (docs/reliability.md "Test suite
    reliability").
    """
    scenario = load_scenario("small")
    budget, cap = scenario.mission("search").budget, scenario.mission("search").max_visits
    ns = unique_namespace("in_flight")
    timeline = ros.add(Timeline(ros.context, ns))
    beliefs = timeline.listen(Float64MultiArray, "belief/objects")
    evidence = timeline.listen(Float64MultiArray, "belief/evidence")
    processes = [start(BIN / "belief_server", "scenario:=small", namespace=ns),
                 start(BIN / "simulated_sensor", "scenario:=small", "speed:=3.0", "seed:=4", namespace=ns)]
    try:
        wait_for(lambda: beliefs and timeline.count_publishers("search/pose") and timeline.count_publishers(
            "detections/search") and timeline.count_subscribers("detections/search") > 1, timeout=30,
                 what="server and sensor")
        time.sleep(1.0)  # the sensor matches the timeline's subscriptions too
        processes.append(start(BIN / "search_planner", "scenario:=small", "replan_on_update:=true",
                               "plan_on_start:=true", namespace=ns))

        wait_for(lambda: timeline.last_pose and time.monotonic() - timeline.last_pose > 1.5, timeout=60,
                 what="the end of the mission (no move for 1.5 s)")
        poses = [pose_cell(m, scenario) for m in timeline.of("search/pose")]
        # flown: from the mission start, one move per pose, within the budget and the visit cap
        assert poses[0] == (0, -1)
        assert all(abs(r1 - r0) + abs(c1 - c0) == 1 for (r0, c0), (r1, c1) in zip(poses, poses[1:], strict=False))
        assert 1 <= len(poses) - 1 <= budget
        measured = [p for p in poses[1:] if scenario.contains(*p)]
        assert max(measured.count(c) for c in set(measured)) <= cap
        # re-published mid-mission: each new path starts at a pose the vehicle published before the path was
        # published (the latest its planner had heard), agrees with every move the vehicle made from there until
        # then (so the vehicle can take it up) and starts no earlier in the flight than the path before it
        pose_stamps = [stamp_ns(m) for m in timeline.of("search/pose")]
        assert pose_stamps == sorted(pose_stamps)  # one publisher: delivered in order
        mid_mission, last_start = 0, 0
        for index, msg in enumerate(timeline.of("search/path")):
            cells = [pose_cell(p, scenario) for p in msg.poses]
            flown = poses[: bisect.bisect_left(pose_stamps, stamp_ns(msg))]  # the poses published before it
            if not flown:  # the first path: the vehicle reports its start once it has one
                assert cells[0] == poses[0], f"path {index} does not start at the mission start"
                continue
            at = resume_index(flown, cells)
            assert at is not None, f"path {index} (from {cells[0]}) is not the way the vehicle flew from there"
            begin = len(flown) - 1 - at  # where in the flight the path starts
            assert flown[begin] == cells[0] and begin >= last_start, f"path {index} starts behind the last one"
            last_start = begin
            mid_mission += len(flown) < len(poses)
        assert mid_mission >= 2
        # the final belief is the core's posterior of exactly the detections on the wire
        heard = timeline.of("detections/search")
        assert [scenario.cell_of(m.point.x, m.point.y) for m in heard] == measured
        core = BeliefState(scenario)
        for msg in heard:
            core.apply("search", *detection_cell(msg, scenario))
        wait_for(lambda: np.allclose(from_multiarray(beliefs[-1]).reshape(-1, scenario.max_count + 1),
                                     core.objects(), atol=1e-12), what="the final belief")
        wait_for(lambda: np.array_equal(evidence_from_multiarray(evidence[-1], scenario).search_visits,
                                        np.bincount([r * scenario.cols + c for r, c in measured],
                                                    minlength=scenario.n_cells)), what="the visit counts")
    finally:
        codes = stop(processes)
    assert codes == [0, 0, 0], [p.stdout.read() for p in processes]


@pytest.mark.parametrize(("executable", "ros_args", "named"), [
    ("search_planner", ["-p", "mode:=upside"], "mode = 'upside'"),
    ("belief_server", ["-p", "scenario:=nope"], "'nope': no such file"),
    ("belief_server", ["-p", "publish_period:=0.0"], "publish_period out of range"),
    ("belief_server", ["-p", "dedup_window:=0"], "dedup_window out of range"),
    ("belief_server", ["-p", "state_file:="], "cannot start with these ROS arguments"),  # write "state_file:=''"
    ("characterization_planner", ["-p", "scenario:=nope"], "'nope': no such file"),
    ("simulated_sensor", ["-p", "speed:=5"], "expecting type 'DOUBLE'"),  # an integer for a float parameter
    ("simulated_sensor", ["--params-file", "/nonexistent.yaml"], "cannot start with these ROS arguments"),
    ("bringup", ["-p", "timeout:=0.5"], "timeout out of range"),
    ("bringup", ["-p", "scenario:=nope"], "'nope': no such file"),
    ("bringup", ["-p", "figure:=/proc/x.png"], "figure = '/proc/x.png': cannot write there"),  # before flying
    ("bringup", ["-p", "record:=/proc/bag"], "record = '/proc/bag': cannot write there"),
])
def test_bad_parameter_stops_a_node_with_the_reason(executable, ros_args, named):
    """Every executable refuses a bad start-up value with exit 2 and the reason, never a traceback
    (belief_server used to fail in its clean-up, bringup on range and type errors, and every
    executable on ROS arguments rcl cannot parse)."""
    run = subprocess.run([str(BIN / executable), "--ros-args", *ros_args], capture_output=True, text=True,
                         timeout=30)
    assert run.returncode == 2, run.stderr
    assert named in run.stderr and "Traceback" not in run.stderr + run.stdout


COLCON_OPTIONAL = os.environ.get("SEARCH_PLANNER_REQUIRE_ROS") != "1"


@pytest.mark.skipif(shutil.which("colcon", path=str(BIN)) is None and COLCON_OPTIONAL, reason="colcon is not installed")
def test_colcon_build_installs_runnable_executables(ros, tmp_path):
    source = tmp_path / "src" / "search_planner"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".venv", ".git", "build", "install", "log", "out",
                                                                  "*.egg-info", "__pycache__", ".*_cache"))
    build = subprocess.run([str(BIN / "colcon"), "build", "--base-paths", "src"], cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    prefix = tmp_path / "install" / "search_planner"
    for name in (*NODES, "bringup"):
        assert (prefix / "lib" / "search_planner" / name).is_file()
    share = prefix / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "search_planner").is_file()
    assert (share / "search_planner" / "package.xml").is_file()
    assert (share / "search_planner" / "config" / "paper.yaml").is_file()
    assert (share / "search_planner" / "launch" / "search_planner.launch.py").is_file()
    lookup = subprocess.run([sys.executable, "-c", "from ament_index_python.packages import "
                             "get_package_share_directory as g; print(g('search_planner'))"],
                            capture_output=True, text=True, env={**os.environ, "AMENT_PREFIX_PATH": str(prefix)})
    assert lookup.stdout.strip() == str(share / "search_planner")
    ns = unique_namespace("colcon")
    node = start(prefix / "lib" / "search_planner" / "belief_server", "scenario:=small", namespace=ns)
    try:
        probe = ros.add(Probe(ros.context, namespace=ns))
        beliefs = probe.listen(Float64MultiArray, "belief/objects")
        wait_for(lambda: beliefs, timeout=20, what="the colcon-installed belief_server's prior")
    finally:
        assert stop([node]) == [0]


def test_bringup_flies_a_closed_loop_mission(tmp_path):
    figure = tmp_path / "mission.png"
    # 3 moves/s: the characterization vehicle's re-plan after its first pass has 1 s (3 moves) to arrive
    # before the vehicle has finished (at 10 moves/s it had 0.3 s; see test_replay_missions.SPEEDS)
    run = subprocess.run([str(BIN / "bringup"), "--ros-args", "-p", "scenario:=small", "-p", "speed:=3.0",
                          "-p", f"figure:={figure}", "-r", f"__ns:={unique_namespace('bringup')}"],
                         capture_output=True, text=True, timeout=180)
    log = run.stdout + run.stderr
    assert run.returncode == 0, log
    scenario = load_scenario("small")
    for vehicle, prefix in (("characterization", "characterization"), ("search", "search")):
        budget = scenario.mission(vehicle).budget
        replans = [tuple(int(v) for v in m) for m in re.findall(
            rf"\.bringup\]: {prefix}: re-plan {prefix}/path {vehicle}/proposed: after pass (\d+), at move (\d+) "
            rf"\(cell \((-?\d+), (-?\d+)\)\), budget left (\d+)", log)]
        assert replans, f"no {vehicle} re-plan in the log"
        for index, (passes, used, _row, col, left) in enumerate(replans, start=1):
            assert passes == index and left == budget - used  # one re-plan per completed pass
            # on the lanes: the outside cell that ends the pass, or, when the vehicle flew on while the
            # re-plan was computed, a cell of the next pass (re-plans start from the latest pose reached)
            assert -1 <= col <= scenario.cols
        assert [u for _, u, *_ in replans] == sorted({u for _, u, *_ in replans})  # later and later
    assert "mission summary" in log and "re-plans in flight" in log and figure.is_file()
