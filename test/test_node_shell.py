"""What an engineer running the nodes meets (docs/ros.md "Parameters", "Starting and stopping",
"Triggers and the end of a mission"): --help without ROS, a ready line, no plan before a trigger, one "mission
complete" and no re-plans after it, a clean stop at any moment, and an empty recording refused."""

import json
import re
import subprocess
import time
from pathlib import Path

import pytest

from test.optional import need

need("rclpy")

from search_planner.nodes.parameters import TABLES  # noqa: E402
from test.processes import BIN, start, stop  # noqa: E402

EXECUTABLES = ("belief_server", "characterization_planner", "search_planner", "simulated_sensor", "bringup")


def cli(*argv, timeout=60):
    return subprocess.run([str(BIN / "search-planner"), *argv], capture_output=True, text=True, timeout=timeout)


def wait_log(path: Path, pattern: str, timeout: float = 30.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = path.read_text()
        if re.search(pattern, text):
            return text
        time.sleep(0.1)
    raise AssertionError(f"{pattern!r} not in the log after {timeout} s:\n{path.read_text()[-3000:]}")


@pytest.mark.parametrize("executable", EXECUTABLES)
def test_help_prints_the_parameter_table_without_starting_ros(executable):
    run = subprocess.run([str(BIN / executable), "--help"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    for name, param in TABLES[executable].items():
        line = next(line for line in run.stdout.splitlines() if line.strip().startswith(name + " "))
        assert "default" in line and (param.shown or repr(param.default)) in line
        assert param.description[:40] in run.stdout
    assert "[INFO]" not in run.stdout + run.stderr  # no node started


def test_planner_waits_for_a_trigger_then_completes_once(tmp_path):
    logs = {name: tmp_path / f"{name}.log" for name in ("belief_server", "search_planner", "simulated_sensor")}
    processes = [start(BIN / "belief_server", "scenario:=small", log=logs["belief_server"].open("w")),
                 start(BIN / "search_planner", "scenario:=small", "replan_on_update:=true",
                       log=logs["search_planner"].open("w")),
                 start(BIN / "simulated_sensor", "scenario:=small", "speed:=20.0",
                       log=logs["simulated_sensor"].open("w"))]
    try:
        for name, log in logs.items():
            text = wait_log(log, r"ready: scenario small \(3x4\)")
            assert re.search(r"ready: .*publishes .*/(belief/evidence|search/path|detections/search)", text), name
        time.sleep(2.0)  # beliefs arrive: with replan_on_update but no trigger, no plan
        status = json.loads(cli("status", "--json", "--wait", "1.5").stdout)
        assert status["nodes"] == {"belief_server": "active", "characterization_planner": "down",
                                   "search_planner": "active", "simulated_sensor": "active"}
        assert "search" not in status["paths"]
        assert "search/path search/proposed" not in logs["search_planner"].read_text()
        run = cli("trigger", "search")
        assert run.returncode == 0, run.stderr
        assert run.stdout.startswith("search/path search/proposed: after pass 0, at move 0")
        text = wait_log(logs["search_planner"], "mission complete", timeout=30)
        time.sleep(1.5)  # the last detections reach the belief server, its evidence the planner
        text = logs["search_planner"].read_text()
        assert text.count("mission complete") == 1
        assert "budget of 14 moves (0.070 km) spent" in text
        assert not re.search(r"budget left 0\b", text)  # no re-plan once the budget is spent
        # every plan's readable accuracy is logged with its log accuracy, which the topic carries
        last_log = float(re.findall(r"log accuracy (-?\d+\.\d+)", text)[-1])
        status = json.loads(cli("status", "--json", "--wait", "1.0").stdout)
        assert status["log_accuracy"] == pytest.approx(last_log, abs=5e-5)
        assert status["paths"]["search"]["waypoints"] >= 1
        refused = cli("trigger", "characterization", "--wait", "1")
        assert refused.returncode == 2 and "/characterization/plan: no such service" in refused.stderr
    finally:
        assert stop(processes) == [0, 0, 0]


def test_plan_on_start_plans_without_a_trigger(tmp_path):
    log = tmp_path / "planner.log"
    processes = [start(BIN / "belief_server", "scenario:=small"),
                 start(BIN / "search_planner", "scenario:=small", "replan_on_update:=true", "plan_on_start:=true",
                       log=log.open("w"))]
    try:
        wait_log(log, r"search/path search/proposed: after pass 0, at move 0", timeout=40)
    finally:
        assert stop(processes) == [0, 0]


@pytest.mark.parametrize("delay", [0.3, 0.9, 1.5, 2.2, 3.5])
def test_simulated_sensor_stops_cleanly_at_any_moment(delay):
    """Stopped while importing (before rclpy takes the signals), while starting or while flying:
    exit 0 and no traceback (the first ~0.1 s, the interpreter's own start-up, is out of reach)."""
    sensor = start(BIN / "simulated_sensor", "scenario:=paper", "speed:=50.0")
    time.sleep(delay)
    code = stop([sensor])[0]
    output = sensor.stdout.read()
    assert code == 0 and "Traceback" not in output, output


def test_record_with_nothing_to_record_exits_2(tmp_path):
    bag = tmp_path / "bag"
    run = cli("record", str(bag), "--duration", "1")
    assert run.returncode == 2
    assert "0 messages" in run.stderr and "no node publishes any of the mission topics" in run.stderr
    assert "Traceback" not in run.stderr and not bag.exists()
