"""Targets (issue 5), with the nodes in their own processes:

- belief_server sustains >= 2,000 detections/s while publishing after each batch; baseline: the
  core's BeliefState.apply alone (no ROS), measured in the same run;
- from a belief change to the new Path published <= 100 ms on the paper scenario
  (search_planner, replan_on_update); baseline: the plan computation alone;
- in flight (issue 9): from a pose that completes a pass, or an evidence change mid-mission, to the
  re-planned Path published (search_planner, replan_on_update, the bench flying the vehicle along
  every new path): median <= 100 ms on paper over several missions; baseline: the core re-plan from
  the same kind of mid-mission state alone.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 101)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(ROOT / "config" / "fastdds_fast_discovery.xml"))

import rclpy  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped, PoseStamped  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from msg_adapters.arrays import to_multiarray  # noqa: E402
from msg_adapters.detections import detection_msg  # noqa: E402
from msg_adapters.evidence import evidence_to_multiarray  # noqa: E402
from msg_adapters.paths import path_cells, pose_msg  # noqa: E402
from search_planner.model.belief import BeliefState  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.common import DETECTION_QOS, LATCHED_QOS, POSE_QOS, RCLError, wait_until  # noqa: E402
from search_planner.planning.planner import Planner  # noqa: E402

from .timing import table  # noqa: E402

BIN = Path(sys.executable).parent


class Bench(Node):
    def __init__(self) -> None:
        super().__init__("bench")
        self.applied = 0
        self.paths: list[float] = []
        self.path_msgs: list[PathMsg] = []
        self.pub = self.create_publisher(PointStamped, "detections/search", DETECTION_QOS)
        self.pub_belief = self.create_publisher(Float64MultiArray, "belief/environment", LATCHED_QOS)
        self.pub_evidence = self.create_publisher(Float64MultiArray, "belief/evidence", LATCHED_QOS)
        self.pub_pose = self.create_publisher(PoseStamped, "search/pose", POSE_QOS)
        self.create_subscription(DiagnosticArray, "diagnostics", self._on_diag, 10)
        self.create_subscription(PathMsg, "search/path", self._on_path, LATCHED_QOS)

    def _on_path(self, msg: PathMsg) -> None:
        self.path_msgs.append(msg)
        self.paths.append(time.perf_counter())

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            for kv in status.values:
                if kv.key == "applied":
                    self.applied = int(kv.value)


def _start(name: str, *params: str) -> subprocess.Popen:
    args = [str(BIN / name), "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _stop(process: subprocess.Popen) -> None:
    process.send_signal(signal.SIGINT)
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()


def throughput(bench: Bench, scenario, rate: float | None, count: int) -> tuple[float, int, float]:
    """(detections/s applied, applied, seconds): publish ``count`` detections at ``rate`` (None: flat out)."""
    start_applied = bench.applied
    rng = np.random.default_rng(0)
    cells = rng.integers(0, scenario.n_cells, count)
    t0 = time.time_ns()  # a distinct stamp per detection: belief_server applies each identity once
    msgs = [detection_msg(scenario, int(c) // scenario.cols, int(c) % scenario.cols, int(rng.integers(0, 3)),
                          Time(sec=(t0 + i) // 10**9, nanosec=(t0 + i) % 10**9)) for i, c in enumerate(cells)]
    start = time.perf_counter()
    for i, msg in enumerate(msgs):
        if rate:
            target = start + i / rate
            while time.perf_counter() < target:
                pass
        try:
            bench.pub.publish(msg)
        except RCLError:  # the reliable writer's history is full: the reader is behind
            pass
    wait_until(lambda: bench.applied - start_applied >= count, 10.0)
    seconds = time.perf_counter() - start
    done = bench.applied - start_applied
    return done / seconds, done, seconds


def _await_path(bench: Bench, seen: int, start: float) -> float | None:
    """Seconds from ``start`` to the path after the first ``seen``, or None if none comes in 5 s."""
    if not wait_until(lambda: len(bench.paths) > seen, 5.0, poll=0.0005):
        return None
    return bench.paths[seen] - start


def fly_missions(bench: Bench, scenario, missions: int) -> tuple[list[float], list[float], int]:
    """Fly ``missions`` missions along every new search path, one search planner process each;
    (pass-completion latencies, evidence-change latencies, timeouts)."""
    on_pass, on_evidence, lost = [], [], 0
    rng = np.random.default_rng(2)
    for _ in range(missions):
        planner = _start("search_planner", "scenario:=paper", "replan_on_update:=true", "plan_on_start:=true")
        try:
            wait_until(lambda: bench.count_subscribers("belief/evidence") > 0
                       and bench.count_subscribers("search/pose") > 0, 20)
            time.sleep(1.0)
            core = BeliefState(scenario)
            seen = len(bench.paths)
            bench.pub_evidence.publish(evidence_to_multiarray(scenario, core.evidence))
            if _await_path(bench, seen, time.perf_counter()) is None:
                lost += 1
                continue
            cells, index, measured = path_cells(bench.path_msgs[-1], scenario), 0, 0
            while index < len(cells) - 1:
                index += 1
                row, col = cells[index]
                seen, start = len(bench.paths), time.perf_counter()
                bench.pub_pose.publish(pose_msg(scenario, row, col, 0.0))
                completes = scenario.contains(*cells[index - 1]) and not scenario.contains(row, col)
                if completes:  # the planner re-plans at the end of a pass
                    latency = _await_path(bench, seen, start)
                elif scenario.contains(row, col):
                    measured += 1
                    if measured % 2:
                        time.sleep(0.002)
                        continue
                    core.apply("search", row * scenario.cols + col, int(rng.integers(0, 3)))
                    seen, start = len(bench.paths), time.perf_counter()
                    bench.pub_evidence.publish(evidence_to_multiarray(scenario, core.evidence))
                    latency = _await_path(bench, seen, start)
                else:
                    time.sleep(0.002)
                    continue
                if latency is None:
                    lost += 1
                    break
                (on_pass if completes else on_evidence).append(latency)
                cells, index = path_cells(bench.path_msgs[seen], scenario), 0  # it starts at the pose
                time.sleep(0.01)
        finally:
            _stop(planner)
    return on_pass, on_evidence, lost


def core_replans(scenario) -> list[float]:
    """Seconds of the core re-plan (state + evidence) from every move of the open-loop path."""
    planner = Planner(scenario)
    first = planner.plan("search", "proposed")
    core = BeliefState(scenario)
    times = []
    for moves, (row, col) in enumerate(first.positions, start=1):
        if scenario.contains(row, col):
            core.apply("search", row * scenario.cols + col, moves % 3)
        start = time.perf_counter()
        state = planner.state_on_path(first, moves, core.evidence)
        planner.plan("search", "proposed", state=state, evidence=core.evidence)
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    scenario = load_scenario("paper")
    rclpy.init()
    bench = Bench()
    executor = SingleThreadedExecutor()
    executor.add_node(bench)
    threading.Thread(target=executor.spin, daemon=True).start()
    rows = []
    server = _start("belief_server", "scenario:=paper")
    try:
        wait_until(lambda: bench.count_publishers("diagnostics") > 0
                   and bench.count_subscribers("detections/search") > 0, 20)
        time.sleep(1.0)
        core = BeliefState(scenario)
        start = time.perf_counter()
        for i in range(5000):
            core.apply("search", i % scenario.n_cells, i % 3)
        core_rate = 5000 / (time.perf_counter() - start)
        for label, rate, count in (("2,500/s for 4 s", 2500.0, 10_000), ("5,000/s for 2 s", 5000.0, 10_000),
                                   ("10,000/s for 1 s", 10000.0, 10_000)):
            per_s, done, seconds = throughput(bench, scenario, rate, count)
            rows.append([f"belief_server, {label}", f"{per_s:,.0f} det/s", f"{done:,}/{count:,} applied",
                         f"core alone {core_rate:,.0f} det/s ({core_rate / per_s:.0f}x)", ">= 2,000 det/s",
                         ("yes" if per_s >= 2000 and done == count else "NO") if rate == 2500.0 else
                         ("no loss" if done == count else "overloaded")])
            time.sleep(0.5)
    finally:
        _stop(server)
    planner = _start("search_planner", "scenario:=paper", "replan_on_update:=true", "plan_on_start:=true")
    try:
        wait_until(lambda: bench.count_subscribers("belief/environment") > 0, 20)
        time.sleep(1.0)
        rng = np.random.default_rng(1)
        latencies, computing = [], []
        reference = Planner(scenario)
        for _ in range(20):
            belief = rng.dirichlet(np.ones(scenario.n_env), scenario.n_cells)
            seen = len(bench.paths)
            start = time.perf_counter()
            bench.pub_belief.publish(to_multiarray(belief.reshape(scenario.rows, scenario.cols, -1),
                                                   ("rows", "cols", "environments")))
            if wait_until(lambda seen=seen: len(bench.paths) > seen, 5.0):
                latencies.append(bench.paths[-1] - start)
            t = time.perf_counter()
            reference.plan("search", "proposed", env_belief=belief)
            computing.append(time.perf_counter() - t)
            time.sleep(0.05)
        med, worst, plan_ms = np.median(latencies) * 1e3, np.max(latencies) * 1e3, np.median(computing) * 1e3
        rows.append(["belief change -> new search/path (paper)", f"median {med:.1f} ms, max {worst:.1f} ms",
                     f"{len(latencies)}/20 paths", f"plan alone {plan_ms:.1f} ms ({med / plan_ms:.1f}x)",
                     "<= 100 ms", "yes" if worst <= 100 and len(latencies) == 20 else "NO"])
    finally:
        _stop(planner)
    try:
        on_pass, on_evidence, lost = fly_missions(bench, scenario, missions=3)
        alone = np.median(core_replans(scenario)) * 1e3
        for label, values in (("in flight: pass completed (pose) -> re-planned search/path", on_pass),
                              ("in flight: evidence change -> re-planned search/path", on_evidence)):
            med, worst = np.median(values) * 1e3, np.max(values) * 1e3
            rows.append([f"{label} (paper)", f"median {med:.1f} ms, max {worst:.1f} ms",
                         f"{len(values)} re-plans, {lost} lost", f"core re-plan alone {alone:.1f} ms "
                         f"({med / alone:.1f}x)", "median <= 100 ms", "yes" if med <= 100 and not lost else "NO"])
    finally:
        executor.shutdown()
        bench.destroy_node()
        rclpy.try_shutdown()
    print(table("benchmark: ROS 2 nodes (issue 5)", ["case", "measured", "delivered", "baseline", "target", "met"],
                rows))
