"""Planners that survive a restart (docs/reliability.md "Planner state files"), with real
processes: a planner SIGKILLed mid-mission and restarted on its state file resumes where the
vehicle is, with the budget left, and a file it cannot use stops it (exit 2, the file untouched)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time

import pytest

from test.optional import need

need("rclpy")

from geometry_msgs.msg import PoseStamped  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from msg_adapters.paths import pose_cell  # noqa: E402
from search_planner.io.planner_state import PlannerState, read_planner_state, write_planner_state  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.common import POSE_QOS  # noqa: E402
from search_planner.nodes.flight_store import path_cells_of  # noqa: E402
from test.processes import BIN, sigkill, start, stop  # noqa: E402
from test.ros_helpers import Probe, unique_namespace, wait_for  # noqa: E402

SMALL = load_scenario("small")
PLAN_LINE = re.compile(r"/path \w+/\w[\w-]*: after pass (\d+), at move (\d+) \(cell \((-?\d+), (-?\d+)\)\), "
                       r"budget left (\d+), .*cost (\d+)")
SPEED = 2.0  # moves a second
KILL_AT = 3  # moves flown when the planner is killed
DOWN = 2  # moves the vehicle flies on while no planner runs


def plans(log: str) -> list[tuple[int, tuple[int, int], int, int]]:
    """(moves flown, start cell, budget left, cost) of every plan a planner logged."""
    return [(int(m[2]), (int(m[3]), int(m[4])), int(m[5]), int(m[6])) for m in PLAN_LINE.finditer(log)]


@pytest.mark.parametrize(("vehicle", "executable"), [("search", "search_planner"),
                                                     ("characterization", "characterization_planner")])
def test_planner_killed_mid_mission_resumes_from_its_state_file(ros, tmp_path, vehicle, executable):
    mission = SMALL.mission(vehicle)
    cap = min(mission.max_visits, mission.budget)
    state_file = tmp_path / "planner.npz"
    ns = unique_namespace("restart")
    probe = ros.add(Probe(ros.context, namespace=ns))
    poses: list[PoseStamped] = []
    last_pose = [0.0]  # time.monotonic() of the latest

    def on_pose(msg: PoseStamped) -> None:
        poses.append(msg)
        last_pose[0] = time.monotonic()

    probe.create_subscription(PoseStamped, f"{vehicle}/pose", on_pose, POSE_QOS)
    beliefs = probe.listen(Float64MultiArray, "belief/evidence")
    logs = [open(tmp_path / f"{name}.log", "w+") for name in ("server", "sensor", "first", "second")]
    planner_args = ("scenario:=small", "replan_on_update:=true", "plan_on_start:=true", f"state_file:={state_file}")
    processes = [start(BIN / "belief_server", "scenario:=small", log=logs[0], namespace=ns),
                 start(BIN / "simulated_sensor", "scenario:=small", f"speed:={SPEED}", "seed:=4", log=logs[1],
                       namespace=ns)]
    try:
        wait_for(lambda: beliefs and probe.count_publishers(f"{vehicle}/pose")
                 and probe.count_subscribers(f"detections/{'search' if vehicle == 'search' else 'environment'}") > 0,
                 timeout=30, what="server and sensor")
        time.sleep(1.0)  # the sensor matches the probe's pose subscription
        first = start(BIN / executable, *planner_args, log=logs[2], namespace=ns)
        processes.append(first)
        wait_for(lambda: len(poses) > KILL_AT, timeout=60, what=f"{KILL_AT} moves")
        sigkill(first)
        killed_at = len(poses) - 1
        saved = read_planner_state(state_file, SMALL, vehicle)  # SIGKILL leaves a complete file
        assert saved.flight is not None
        wait_for(lambda: len(poses) > killed_at + DOWN, timeout=30, what="the vehicle flying on")
        # the vehicle waits while the planner starts again (however long a loaded machine takes)
        os.kill(processes[1].pid, signal.SIGSTOP)
        paused_at = len(poses) - 1
        second = start(BIN / executable, *planner_args, log=logs[3], namespace=ns)
        processes.append(second)
        wait_for(lambda: "resumed from" in (tmp_path / "second.log").read_text(), timeout=60,
                 what="the restarted planner")
        time.sleep(1.0)  # it matches the sensor and the server
        os.kill(processes[1].pid, signal.SIGCONT)
        wait_for(lambda: plans((tmp_path / "second.log").read_text()), timeout=60,
                 what="a plan of the restarted planner")
        wait_for(lambda: time.monotonic() - last_pose[0] > 3.0, timeout=90,
                 what="the end of the mission (no move for 3 s)")
    finally:
        os.kill(processes[1].pid, signal.SIGCONT)
        codes = stop(processes)
    texts = []
    for log in logs:
        log.seek(0)
        texts.append(log.read())
        log.close()
    assert codes[:2] == [0, 0] and codes[3] == 0, texts
    flown = [pose_cell(m, SMALL) for m in poses]
    # the killed planner's file: the vehicle had flown its path up to the saved waypoint
    at = saved.flight
    base = at.result.lanes.state.used if at.result.lanes.state else 0
    assert base + at.reached <= killed_at and flown[base + at.reached] == path_cells_of(at.result, SMALL)[at.reached]
    # the whole flight: from the mission start, one move at a time, within the budget and the visit cap
    assert flown[0] == (mission.start_row, -1)
    assert all(abs(r1 - r0) + abs(c1 - c0) == 1 for (r0, c0), (r1, c1) in zip(flown, flown[1:], strict=False))
    assert len(flown) - 1 <= mission.budget
    measured = [c for c in flown[1:] if SMALL.contains(*c)]
    assert max(measured.count(c) for c in set(measured)) <= cap
    # the restarted planner resumed (not from the mission start) and planned from where the vehicle was:
    # a plan "at move k" starts at the cell the vehicle reached with its k-th move, with budget - k left,
    # so no move is counted twice or missed
    assert f"resumed from {state_file}" in texts[3], texts[3]
    resumed = plans(texts[3])
    assert resumed, texts[3]
    for used, cell, left, _cost in resumed:
        assert used > paused_at and flown[used] == cell and left == mission.budget - used, (used, cell, flown)
    # and the vehicle flew the last of them to its end
    used, _, _, cost = resumed[-1]
    assert len(flown) - 1 == used + cost
    assert plans(texts[2])[0][0] == 0  # the first planner had started at the mission start


def test_planner_refuses_a_file_it_cannot_use(tmp_path):
    garbage, other = tmp_path / "garbage.npz", tmp_path / "characterization.npz"
    garbage.write_bytes(b"not a state file")
    write_planner_state(other, SMALL, PlannerState("characterization"))
    for path, reason in ((garbage, "unreadable or truncated"),
                         (other, "written for the characterization vehicle, this planner plans the search vehicle")):
        before = path.read_bytes()
        run = subprocess.run([str(BIN / "search_planner"), "--ros-args", "-p", "scenario:=small", "-p",
                              f"state_file:={path}", "-r", f"__ns:={unique_namespace('refuse')}"],
                             capture_output=True, text=True, timeout=60)
        lines = run.stderr.strip().splitlines()
        assert run.returncode == 2 and len(lines) == 1 and "Traceback" not in run.stderr + run.stdout, run.stderr
        assert lines[0].startswith(f"error: state file {path}: ") and reason in lines[0], lines[0]
        assert path.read_bytes() == before
