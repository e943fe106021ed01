"""All four nodes as separate processes complete a mission; the colcon-installed executables start."""

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from test.optional import need

need("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from msg_adapters.arrays import from_multiarray  # noqa: E402
from msg_adapters.detections import detection_cell  # noqa: E402
from msg_adapters.paths import measured_cells  # noqa: E402
from search_planner.model.belief import BeliefState  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.planning.planner import Planner  # noqa: E402
from test.processes import BIN, start, stop  # noqa: E402
from test.ros_helpers import Probe, wait_for  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NODES = ("belief_server", "characterization_planner", "search_planner", "simulated_sensor")


def applied(probe: Probe) -> int:
    msgs = probe.received["diagnostics"]
    return int({kv.key: kv.value for kv in msgs[-1].status[0].values}["applied"]) if msgs else -1


def test_four_processes_fly_a_mission(ros):
    scenario = load_scenario("small")
    processes = [start(BIN / name, "scenario:=small") for name in NODES]
    try:
        probe = ros.add(Probe(ros.context))
        probe.listen(DiagnosticArray, "diagnostics", latched=False)
        beliefs = probe.listen(Float64MultiArray, "belief/objects")
        env_beliefs = probe.listen(Float64MultiArray, "belief/environment")
        paths = probe.listen(PathMsg, "characterization/path")
        search_paths = probe.listen(PathMsg, "search/path")
        heard = {k: probe.listen(PointStamped, f"detections/{k}", latched=False) for k in ("environment", "search")}
        wait_for(lambda: beliefs, timeout=20, what="the prior from belief_server")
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


def test_bad_parameter_stops_a_node_with_the_reason():
    run = subprocess.run([str(BIN / "search_planner"), "--ros-args", "-p", "scenario:=small", "-p", "mode:=upside"],
                         capture_output=True, text=True, timeout=30)
    assert run.returncode == 2 and "mode = 'upside'" in run.stderr and "Traceback" not in run.stderr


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
    node = start(prefix / "lib" / "search_planner" / "belief_server", "scenario:=small")
    try:
        probe = ros.add(Probe(ros.context))
        beliefs = probe.listen(Float64MultiArray, "belief/objects")
        wait_for(lambda: beliefs, timeout=20, what="the colcon-installed belief_server's prior")
    finally:
        assert stop([node]) == [0]
