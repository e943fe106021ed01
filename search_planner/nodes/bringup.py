"""bringup: the four nodes in one process, flying a whole simulated mission.

separate mode: characterization path -> environment detections -> belief update -> search path
re-planned on the updated belief -> search detections -> final belief. combined mode: one
vehicle's path, yielding z and y. Progress goes to the log; at the end a summary compares the
anticipated accuracy with the actual one (docs/evaluation.md definitions) and a PNG shows beliefs and paths.

    bringup --ros-args -p scenario:=paper -p mode:=separate -p figure:=out/mission.png
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from search_planner.evaluation.monte_carlo import ACCURACY_FLOOR

from .belief_server import BeliefServer
from .common import ValidatedNode, at_least, make_executor, one_of, wait_until
from .planners import CharacterizationPlanner, SearchPlanner
from .simulated_sensor import SimulatedSensor


@dataclass
class MissionSummary:
    mode: str
    characterization_cells: int
    search_cells: int
    applied: int
    dropped: int
    planned_accuracy: float  # exp(objective) of the search path
    anticipated_log: float  # sum over searched cells of log max_x P(x | z, y)
    actual_log: float  # sum over searched cells of log max_x P(x | z, e)
    prior_log: float
    seconds: float

    @property
    def error(self) -> float:
        return abs(self.anticipated_log - self.actual_log)

    @property
    def performance(self) -> float:
        return self.actual_log - self.prior_log

    def lines(self) -> list[str]:
        return [
            f"mission summary ({self.mode} mode, {self.seconds:.1f} s)",
            f"  measured cells: characterization {self.characterization_cells}, search {self.search_cells}; "
            f"detections applied {self.applied}, dropped {self.dropped}",
            f"  planned anticipated accuracy (prod_i A_i or C_i over the path): {self.planned_accuracy:.3e}",
            f"  anticipated, sum log max_x P(x|z,y) over searched cells:        {self.anticipated_log:.4f}",
            f"  actual,      sum log max_x P(x|z,e) with the true environment:   {self.actual_log:.4f}",
            f"  error in search performance |anticipated - actual|:               {self.error:.4f}",
            f"  actual search performance (vs prior certainty):                   {self.performance:.4f}",
        ]


class Mission(ValidatedNode):
    """Drives the mission through the planners' services and the belief server's diagnostics."""

    def __init__(self) -> None:
        super().__init__("bringup")
        self.declare("mode", "separate", "separate (characterization then search vehicle) or combined",
                     one_of("separate", "combined"))
        self.declare("figure", "out/mission.png", "where to write the PNG of beliefs and paths; empty: none")
        self.declare("timeout", 120.0, "seconds to wait for each step", at_least(1.0), low=1.0, high=1e5)
        self.declare("record", "", "record the mission's topics to this rosbag2 folder; empty: no bag")
        self.declare("storage", "mcap", "bag storage format: mcap or sqlite3", one_of("mcap", "sqlite3"))
        self.applied = self.dropped = 0
        self._changed = threading.Condition()
        self.create_subscription(DiagnosticArray, "diagnostics", self._on_diagnostics, 10)
        self.clients_ = {p: self.create_client(Trigger, f"{p}/plan") for p in ("characterization", "search")}

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if "applied" in values:
                with self._changed:
                    self.applied, self.dropped = int(values["applied"]), int(values["dropped"])
                    self._changed.notify_all()

    def wait_applied(self, count: int) -> None:
        deadline = time.monotonic() + self.param("timeout")
        with self._changed:
            while self.applied + self.dropped < count:
                if not self._changed.wait(timeout=max(0.0, deadline - time.monotonic())):
                    raise TimeoutError(f"only {self.applied + self.dropped} of {count} detections arrived")

    def trigger(self, prefix: str) -> str:
        client = self.clients_[prefix]
        if not client.wait_for_service(timeout_sec=self.param("timeout")):
            raise TimeoutError(f"{prefix}/plan is not available")
        future = client.call_async(Trigger.Request())
        deadline = time.monotonic() + self.param("timeout")
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f"{prefix}/plan did not answer")
            time.sleep(0.005)
        result = future.result()
        if not result.success:
            raise RuntimeError(f"{prefix}/plan failed: {result.message}")
        return result.message


def _wait(condition, timeout: float, what: str) -> None:
    if not wait_until(condition, timeout):
        raise TimeoutError(what)


def fly_mission(mission: Mission, server: BeliefServer, characterization: CharacterizationPlanner,
                search: SearchPlanner, sensor: SimulatedSensor) -> MissionSummary:
    """Run the mission; the nodes spin on an executor in another thread."""
    log = mission.get_logger()
    start = time.perf_counter()
    mode = mission.param("mode")
    s = server.scenario
    _wait(lambda: mission.applied == 0 and mission.count_publishers("diagnostics") > 0, mission.param("timeout"),
          "belief_server is not up")
    char_cells = 0
    expected = 0
    if mode == "separate":
        log.info(f"1/4 characterization path: {mission.trigger('characterization')}")
        char_cells = len(characterization.last.measured)
        expected += char_cells
        mission.wait_applied(expected)
        log.info(f"2/4 belief updated with {char_cells} environment detections")
        target = server.state.environment()
        _wait(lambda: np.allclose(search.belief, target), mission.param("timeout"),
              "search_planner did not receive the updated belief")
    log.info(f"3/4 search path on the updated belief: {mission.trigger('search')}")
    result = search.last
    search_cells = len(result.measured)
    expected += search_cells * (2 if mode == "combined" else 1)
    mission.wait_applied(expected)
    log.info(f"4/4 belief updated with the search vehicle's {search_cells} measurements")
    with server.lock:
        objects = server.state.objects()
        post, _ = server.state.evidence.object_posteriors(s)
        counters = server.state.counters
    searched = result.visit_counts().ravel() > 0
    actual = post[np.arange(s.n_cells), sensor.truth.environment].max(axis=-1)
    return MissionSummary(
        mode=mode, characterization_cells=char_cells, search_cells=search_cells, applied=counters.applied,
        dropped=counters.dropped, planned_accuracy=float(np.exp(result.objective)),
        anticipated_log=float(np.log(np.maximum(objects.max(axis=-1)[searched], ACCURACY_FLOOR)).sum()),
        actual_log=float(np.log(np.maximum(actual[searched], ACCURACY_FLOOR)).sum()),
        prior_log=float(searched.sum() * np.log(np.max(s.object_prior))), seconds=time.perf_counter() - start)


def main(args: Sequence[str] | None = None) -> int:
    rclpy.init(args=args)
    nodes, executors, threads = [], [], []
    try:
        mission = Mission()
        mode = mission.param("mode")
        overrides = [Parameter("mode", value=mode)]
        server = BeliefServer()
        characterization = CharacterizationPlanner()
        search = SearchPlanner(parameter_overrides=overrides)
        sensor = SimulatedSensor(parameter_overrides=overrides)
        nodes = [mission, server, characterization, search, sensor]
        recorder = None
        if mission.param("record"):
            from search_planner.model.scenario import scenario_text

            from .recorder import BagRecorder

            text = scenario_text(server.get_parameter("scenario").value)
            recorder = BagRecorder(mission.param("record"), mission.param("storage"), text, mode)
            nodes.append(recorder)
        for node, count in zip(nodes, (1, 1, 2, 2, 1, 1), strict=False):  # one executor per node
            executor = make_executor(count)
            executor.add_node(node)
            executors.append(executor)
            threads.append(threading.Thread(target=executor.spin, name=f"{node.get_name()}_spin", daemon=True))
            threads[-1].start()
        if recorder:
            _wait(lambda: all(recorder.count_publishers(t) for t in ("detections/search", "belief/objects")),
                  mission.param("timeout"), "the recorder did not discover the mission topics")
        summary = fly_mission(mission, server, characterization, search, sensor)
        if recorder:
            expected = summary.characterization_cells + summary.search_cells * (2 if mode == "combined" else 1)
            _wait(lambda: sum(n for t, n in recorder.counts.items() if "detections" in t) >= expected,
                  mission.param("timeout"), "the recorder missed detections")
            time.sleep(0.2)  # the last belief publication
            counts = recorder.close()
            mission.get_logger().info(f"bag {mission.param('record')}: {sum(counts.values())} messages")
        for line in summary.lines():
            mission.get_logger().info(line)
        figure = mission.param("figure")
        if figure:
            from search_planner.evaluation.figures import plot_mission

            paths = {"characterization": characterization.last} if characterization.last else {}
            paths["search"] = search.last
            path = plot_mission(server.scenario, server.state.environment(), server.state.objects(),
                                sensor.truth.environment, paths, figure)
            mission.get_logger().info(f"figure: {path}")
        return 0
    except (TimeoutError, RuntimeError, ValueError) as exc:
        print(f"bringup: error: {exc}")
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        for executor in executors:
            executor.shutdown(timeout_sec=2.0)
        for thread in threads:
            thread.join(timeout=2.0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
