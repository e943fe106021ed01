"""ROS on a fleet (docs/fleets.md "Interfaces"): search_planner publishes every vehicle's path on
search/<name>/path, and simulated_sensor flies all of them, each measurement on detections/search."""

import re
import subprocess
from collections import Counter

import numpy as np
import yaml

from test.optional import need

need("rclpy")

from geometry_msgs.msg import PointStamped  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from msg_adapters.markers import PATH  # noqa: E402
from msg_adapters.paths import measured_cells  # noqa: E402
from search_planner.io.bags import replay_bag  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.planners import SearchPlanner  # noqa: E402
from search_planner.nodes.simulated_sensor import SimulatedSensor  # noqa: E402
from test.processes import BIN  # noqa: E402
from test.ros_helpers import Probe, wait_for  # noqa: E402
from test.test_bags import last_message  # noqa: E402
from test.test_fleet_cli import DOC  # noqa: E402


def test_fleet_paths_published_and_flown(ros, tmp_path):
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(DOC))
    scenario = load_scenario(path)
    overrides = [Parameter("scenario", value=str(path))]
    sensor = ros.add(SimulatedSensor(context=ros.context, parameter_overrides=overrides))
    planner = ros.add(SearchPlanner(context=ros.context, parameter_overrides=overrides))
    probe = ros.add(Probe(ros.context))
    names = [name for name, _ in scenario.fleet]
    for name in names:
        probe.listen(Path, f"search/{name}/path")
        probe.listen(MarkerArray, f"search/{name}/markers")
    detections = probe.listen(PointStamped, "detections/search", latched=False)
    answer = probe.call(Trigger, "search/plan")
    assert answer.success, answer.message
    wait_for(lambda: all(probe.received[f"search/{n}/path"] for n in names), what="every vehicle's path")
    fleet = planner.last.fleet
    measured = []
    for v in fleet.vehicles:
        msg = probe.received[f"search/{v.name}/path"][-1]
        assert len(msg.poses) == 1 + v.lanes.cost(v.plan) and msg.header.frame_id == "map"
        assert measured_cells(msg, scenario, end=v.lanes.end) == v.lanes.measured(v.plan)
        measured += v.lanes.measured(v.plan)
        # its markers (docs/ros.md "Markers"): the strip through the path's poses, in its namespace
        wait_for(lambda v=v: probe.received[f"search/{v.name}/markers"], what=f"{v.name}'s markers")
        line = probe.received[f"search/{v.name}/markers"][-1].markers[PATH]
        assert line.ns == f"search/{v.name}" and line.header.frame_id == msg.header.frame_id
        assert [(p.x, p.y, p.z) for p in line.points] == [
            (p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in msg.poses]
    strips = [probe.received[f"search/{n}/markers"][-1].markers[PATH] for n in names]
    colours = {(s.color.r, s.color.g, s.color.b) for s in strips}
    assert len(colours) == len(names)  # one colour per vehicle
    assert any(v.band is not None for v in fleet.vehicles[1:])  # more than the first vehicle flies
    wait_for(lambda: len(detections) == len(measured), what=f"{len(measured)} search detections")
    assert Counter(scenario.cell_of(m.point.x, m.point.y) for m in detections) == Counter(measured)
    assert all(sensor.vehicles[f"search/{n}"].finished for n in names if f"search/{n}" in sensor.vehicles)


def test_bringup_flies_a_fleet(tmp_path):
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(DOC))
    figure = tmp_path / "mission.png"
    bag = tmp_path / "bag"
    # 4 moves a second: north has 3 moves left after its first pass, so its re-plan has 0.75 s to come
    # (at 50 a second, 60 ms: under load the vehicle finished first and no re-plan was due; one CI run)
    run = subprocess.run([str(BIN / "bringup"), "--ros-args", "-p", f"scenario:={path}", "-p", "speed:=4.0",
                          "-p", f"figure:={figure}", "-p", f"record:={bag}"], capture_output=True, text=True,
                         timeout=300)
    log = run.stdout + run.stderr
    assert run.returncode == 0, log
    found = re.search(r"detections applied (\d+), dropped (\d+)", log)
    assert found is not None, log
    applied, dropped = (int(v) for v in found.groups())
    characterization = int(re.search(r"belief updated with (\d+) environment detections", log).group(1))
    search = int(re.search(r"belief updated with the search vehicle's (\d+) measurements", log).group(1))
    assert dropped == 0 and applied == characterization + search and "search: fleet plan" in log
    flown = [int(n) for n in re.findall(r"search/\w+/path: (?:band rows \d+\.\.\d+|no band), (\d+) moves", log)]
    assert len(flown) == 3  # every vehicle's path planned
    # the summary's open-loop plan is the whole fleet's: every vehicle's moves
    assert re.search(rf"open-loop plan: cost {sum(flown)}, ", log), log
    assert search <= sum(v["budget"] for v in DOC["missions"]["search"]["vehicles"])  # at most one a move
    # re-planned after its passes (replan: pass, the default): north, given two rows, completes a pass on
    # one before it flies the other
    assert re.search(r"search: re-plan search/north/path search/proposed: after pass 1", log), log
    assert figure.is_file() and figure.stat().st_size > 10_000
    # the recorded mission replays to the same belief, bit for bit (every vehicle's detections)
    replayed = replay_bag(bag)
    scenario = load_scenario(path)
    live_objects = np.asarray(last_message(bag, "belief/objects").data).reshape(scenario.n_cells, -1)
    assert np.array_equal(replayed.state.objects().reshape(scenario.n_cells, -1), live_objects)
    live_env = np.asarray(last_message(bag, "belief/environment").data).reshape(scenario.n_cells, -1)
    assert np.array_equal(replayed.state.environment(), live_env)
    assert replayed.state.counters.applied == applied
