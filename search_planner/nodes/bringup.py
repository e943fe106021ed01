"""bringup: the four nodes in one process, flying a whole simulated mission in closed loop.

separate mode: the characterization vehicle flies its path, then the search vehicle flies its
path planned on the updated belief. combined mode: one vehicle yielding z and y. The vehicles fly
at ``speed`` cells per second; with ``replan: pass`` each vehicle's rest of mission is re-planned
in flight after every completed pass, from where it is, on everything measured so far, and every
re-plan is logged (vehicle, pass, budget left, ms, anticipated accuracy). At the end a summary
compares the open-loop plan with the flown path and the anticipated accuracy with the actual one
(docs/evaluation.md definitions), and a PNG shows both paths and the beliefs.

    bringup --ros-args -p scenario:=paper -p mode:=separate -p speed:=20.0 -p figure:=out/mission.png
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.client import Client
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from search_planner.evaluation.monte_carlo import ACCURACY_FLOOR
from search_planner.io.writable import check_writable
from search_planner.model.units import moves_text
from search_planner.planning.planner import PlanResult

from .belief_server import BeliefServer
from .common import (
    STARTUP_ERRORS,
    ManagedNode,
    RCLError,
    ValidatedNode,
    at_least,
    init_ros,
    make_executor,
    one_of,
    wait_until,
)
from .parameters import BRINGUP, help_text, wants_help
from .planners import CharacterizationPlanner, PlannerNode, SearchPlanner
from .simulated_sensor import SimulatedSensor


@dataclass
class MissionSummary:
    mode: str
    characterization_cells: int
    search_cells: int  # measurements of the flown search path
    applied: int
    dropped: int
    open_loop_cost: int  # the search vehicle's first plan (a fleet's: every vehicle's)
    open_loop_cells: int
    flown_moves: int
    replans: int  # search plans after the first
    changed: int  # measurements of the flown path the open-loop plan would not have made
    planned_accuracy: float  # exp(objective) of the open-loop search path
    anticipated_log: float  # sum over searched cells of log max_x P(x | z, y)
    actual_log: float  # sum over searched cells of log max_x P(x | z, e)
    prior_log: float
    seconds: float
    flown_length: str = ""  # the flown moves in km (and hours with vehicle.speed)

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
            f"  search vehicle, open-loop plan: cost {self.open_loop_cost}, {self.open_loop_cells} measurements; "
            f"flown: {self.flown_length or f'{self.flown_moves} moves'}, {self.search_cells} measurements, "
            f"{self.replans} re-plans in flight, "
            f"{self.changed} measurements not in the open-loop plan",
            f"  open-loop planned anticipated accuracy (prod_i A_i or C_i):    {self.planned_accuracy:.3e}",
            f"  anticipated, sum log max_x P(x|z,y) over searched cells:        {self.anticipated_log:.4f}",
            f"  actual,      sum log max_x P(x|z,e) with the true environment:   {self.actual_log:.4f}",
            f"  error in search performance |anticipated - actual|:               {self.error:.4f}",
            f"  actual search performance (vs prior certainty):                   {self.performance:.4f}",
        ]


class Mission(ValidatedNode):
    """Drives the mission through the planners' services and the belief server's diagnostics."""

    executable, parameters = "bringup", BRINGUP

    def __init__(self) -> None:
        super().__init__("bringup")
        self.declare("mode", validator=one_of("separate", "combined"))
        self.declare("figure")
        self.declare("timeout", validator=at_least(1.0))
        self.declare("speed", validator=at_least(0.0))
        self.declare("replan", validator=one_of("pass", "never"))
        self.declare("record")
        self.declare("storage", validator=one_of("mcap", "sqlite3"))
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

    def call(self, client: Client, request: Any) -> Any:
        """The response of a service (the node spins on another thread); TimeoutError if none comes."""
        if not client.wait_for_service(timeout_sec=self.param("timeout")):
            raise TimeoutError(f"{client.srv_name} is not available")
        future = client.call_async(request)
        deadline = time.monotonic() + self.param("timeout")
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f"{client.srv_name} did not answer")
            time.sleep(0.005)
        return future.result()

    def manage(self, nodes: Sequence[ManagedNode], transition: int) -> None:
        """Take each node in turn through ``transition`` with its ``change_state`` service, as a
        lifecycle manager does; the reason a node gives (e.g. a bad scenario) if one fails."""
        for node in nodes:
            client = self.create_client(ChangeState, f"{node.get_name()}/change_state")
            try:
                if not self.call(client, ChangeState.Request(transition=Transition(id=transition))).success:
                    failure, node.failure = node.failure, None
                    raise failure or RuntimeError(f"{node.get_name()}: transition {transition} failed")
            finally:
                self.destroy_client(client)

    def trigger(self, prefix: str) -> str:
        result = self.call(self.clients_[prefix], Trigger.Request())
        if not result.success:
            raise RuntimeError(f"{prefix}/plan failed: {result.message}")
        return result.message


def _wait(condition, timeout: float, what: str) -> None:
    if not wait_until(condition, timeout):
        raise TimeoutError(what)


def fly_vehicle(mission: Mission, planner: PlannerNode, sensor: SimulatedSensor) -> PlanResult:
    """Plan one vehicle's mission and fly it, re-planning after every completed pass when asked;
    returns the open-loop (first) plan."""
    log, prefix, timeout = mission.get_logger(), planner.prefix, mission.param("timeout")
    log.info(f"{prefix}: open-loop plan {mission.trigger(prefix)}")
    open_loop, passes = planner.last, planner.passes
    deadline = idle = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if mission.param("replan") == "pass" and planner.passes > passes:
            passes = planner.passes
            log.info(f"{prefix}: re-plan {mission.trigger(prefix)}")
            continue
        if not sensor.finished(prefix):
            idle = time.monotonic()
        elif planner.flight.tracker.finished:
            return open_loop
        elif time.monotonic() - idle > 2.0:  # the vehicle did not take up the last path
            log.warning(f"{prefix}: the vehicle stopped at the end of a path it was not given last")
            return open_loop
        time.sleep(0.005)
    raise TimeoutError(f"the {prefix} vehicle did not finish its mission in {timeout} s")


def fly_fleet(mission: Mission, planner: SearchPlanner, sensor: SimulatedSensor) -> PlanResult:
    """Plan a fleet and fly every vehicle's path to its end, each vehicle re-planned within its band
    after every pass it completes when asked (docs/fleets.md "Interfaces"); the fleet plan."""
    log, timeout = mission.get_logger(), mission.param("timeout")
    log.info(f"search: fleet plan {mission.trigger('search')}")
    vehicles = list(planner.fleet_vehicles.values())
    passes = {v.name: v.passes for v in vehicles}
    deadline = idle = time.monotonic() + timeout
    progress = None
    while time.monotonic() < deadline:
        done = [v.name for v in vehicles if v.passes > passes[v.name]]
        if mission.param("replan") == "pass" and done:
            passes.update({v.name: v.passes for v in vehicles})
            for line in planner.replan_vehicles(done):
                log.info(f"search: re-plan {line}")
            continue
        # idle: every vehicle at the end of its path, and the planner heard no pose for 2 s (it may lag)
        now = [(id(v.flight), v.flight.tracker.reached) for v in vehicles]
        if now != progress or not all(sensor.finished(f"search/{v.name}") for v in vehicles):
            progress, idle = now, time.monotonic()
        elif all(v.flight.tracker.finished for v in vehicles):
            return planner.last
        elif time.monotonic() - idle > 2.0:  # a vehicle did not take up its last path
            log.warning("search: a fleet vehicle stopped at the end of a path it was not given last")
            return planner.last
        time.sleep(0.005)
    raise TimeoutError(f"the fleet did not finish its mission in {timeout} s")


def measured_trajectory(scenario, measured: list[tuple[int, int]]) -> np.ndarray:
    """Flat indices of the cells a vehicle measured (the simulated sensor's record: only moves along a
    pass measure, docs/planning.md "Which poses measure"), in order."""
    return np.array([r * scenario.cols + c for r, c in measured], dtype=np.int64)


def fly_mission(mission: Mission, server: BeliefServer, characterization: CharacterizationPlanner,
                search: SearchPlanner, sensor: SimulatedSensor) -> tuple[MissionSummary, dict[str, PlanResult]]:
    """Run the mission (the nodes spin on executors in other threads); the summary and the open-loop plans."""
    log = mission.get_logger()
    start = time.perf_counter()
    mode = mission.param("mode")
    s = server.scenario
    _wait(lambda: mission.applied == 0 and mission.count_publishers("diagnostics") > 0, mission.param("timeout"),
          "belief_server is not up")
    open_loop: dict[str, PlanResult] = {}
    char_cells = 0
    if mode == "separate":
        open_loop["characterization"] = fly_vehicle(mission, characterization, sensor)
        char_cells = measured_trajectory(s, sensor.vehicles["characterization"].measured).size
        mission.wait_applied(char_cells)
        log.info(f"characterization done: belief updated with {char_cells} environment detections")
        target = server.state.environment()
        _wait(lambda: np.allclose(search.belief, target), mission.param("timeout"),
              "search_planner did not receive the updated belief")
    replans_before = len(search.replans)
    if search.pub_fleet and mode == "separate":  # a fleet (docs/fleets.md): every vehicle's track
        open_loop["search"] = result = fly_fleet(mission, search, sensor)
        flights = [sensor.vehicles[f"search/{v.name}"] for v in result.fleet.vehicles]
        trajectory = flights[0].trajectory[:1] + [cell for f in flights for cell in f.trajectory[1:]]
        cells = measured_trajectory(s, [cell for f in flights for cell in f.measured])
    else:
        open_loop["search"] = result = fly_vehicle(mission, search, sensor)
        trajectory = sensor.vehicles["search"].trajectory
        cells = measured_trajectory(s, sensor.vehicles["search"].measured)
    mission.wait_applied(char_cells + cells.size * (2 if mode == "combined" else 1))
    log.info(f"search done: belief updated with the search vehicle's {cells.size} measurements")
    with server.lock:
        objects = server.state.objects()
        post, _ = server.state.evidence.object_posteriors(s)
        counters = server.state.counters
    parts = result.fleet.vehicles if getattr(result, "fleet", None) else [result]  # a fleet: all its vehicles
    open_cost = sum(p.lanes.cost(p.plan) for p in parts)
    open_cells = sum(len(p.lanes.measured(p.plan)) for p in parts)
    flown_counts = np.bincount(cells, minlength=s.n_cells)
    searched = flown_counts > 0
    changed = int(np.maximum(flown_counts - result.visit_counts().ravel(), 0).sum())
    actual = post[np.arange(s.n_cells), sensor.truth.environment].max(axis=-1)
    summary = MissionSummary(
        mode=mode, characterization_cells=char_cells, search_cells=cells.size, applied=counters.applied,
        dropped=counters.dropped, open_loop_cost=open_cost, open_loop_cells=open_cells,
        flown_moves=len(trajectory) - 1, flown_length=moves_text(s, len(trajectory) - 1),
        replans=len(search.replans) - replans_before - 1, changed=changed,
        planned_accuracy=float(np.exp(result.objective)),
        anticipated_log=float(np.log(np.maximum(objects.max(axis=-1)[searched], ACCURACY_FLOOR)).sum()),
        actual_log=float(np.log(np.maximum(actual[searched], ACCURACY_FLOOR)).sum()),
        prior_log=float(searched.sum() * np.log(np.max(s.object_prior))), seconds=time.perf_counter() - start)
    return summary, open_loop


def _writable(name: str, value: str, suffix: str = "") -> Path | None:
    """Where the parameter ``name`` says to write (with ``suffix`` if it has none), checked before
    the mission flies: its folder is created and must take a file; a ValueError naming it if not."""
    if not value:
        return None
    path = Path(value)
    path = path.with_suffix(suffix) if suffix and not path.suffix else path
    try:
        check_writable(path.parent)
    except OSError as exc:
        raise ValueError(f"{name} = {value!r}: cannot write there ({exc.strerror or exc})") from None
    return path


def _spin(node: Node, threads: int, executors: list[Executor], spinning: list[threading.Thread]) -> None:
    """Spin ``node`` on an executor of its own, in a thread."""
    executor = make_executor(threads)
    executor.add_node(node)
    executors.append(executor)
    spinning.append(threading.Thread(target=_spin_until_stopped, args=(executor,), name=f"{node.get_name()}_spin",
                                     daemon=True))
    spinning[-1].start()


def _spin_until_stopped(executor: Executor) -> None:
    """``executor.spin()`` that ends quietly when a signal shuts ROS down (docs/reliability.md "Signals at
    start-up"): the executor then raises ExternalShutdownException, or RCLError between two waits."""
    try:
        executor.spin()
    except (ExternalShutdownException, RCLError):
        if rclpy.ok():
            raise


def main(args: Sequence[str] | None = None) -> int:
    if wants_help(args):
        print(help_text("bringup"))
        return 0
    if not init_ros(args):
        return 2
    nodes, executors, threads = [], [], []
    started = False
    try:
        mission = Mission()
        figure = _writable("figure", mission.param("figure"), ".png")
        _writable("record", mission.param("record"))
        mode = mission.param("mode")
        overrides = [Parameter("mode", value=mode)]
        manual = [Parameter("autostart", value=False)]  # bringup drives them (docs/ros.md "Managed nodes")
        on_start = [Parameter("plan_on_start", value=True)]  # bringup triggers them itself
        server = BeliefServer(parameter_overrides=manual)
        characterization = CharacterizationPlanner(parameter_overrides=manual + on_start)
        search = SearchPlanner(parameter_overrides=overrides + manual + on_start)
        sensor = SimulatedSensor(parameter_overrides=overrides + manual +
                                 [Parameter("speed", value=mission.param("speed"))])
        managed = [server, characterization, search, sensor]
        nodes = [mission, *managed]
        for node, count in zip(nodes, (1, 1, 2, 2, 1), strict=True):  # one executor per node
            _spin(node, count, executors, threads)
        mission.manage(managed, Transition.TRANSITION_CONFIGURE)
        recorder = None
        if mission.param("record"):
            from search_planner.model.scenario import scenario_text

            from .recorder import BagRecorder

            text = scenario_text(server.get_parameter("scenario").value)
            recorder = BagRecorder(mission.param("record"), mission.param("storage"), text, mode)
            nodes.append(recorder)
            _spin(recorder, 1, executors, threads)
            _wait(lambda: all(recorder.count_publishers(t) for t in ("detections/search", "belief/objects")),
                  mission.param("timeout"), "the recorder did not discover the mission topics")
        started = True
        mission.manage(managed, Transition.TRANSITION_ACTIVATE)  # in order: the vehicles fly last
        summary, open_loop = fly_mission(mission, server, characterization, search, sensor)
        if recorder:
            expected = summary.characterization_cells + summary.search_cells * (2 if mode == "combined" else 1)
            _wait(lambda: sum(n for t, n in recorder.counts.items() if "detections" in t) >= expected,
                  mission.param("timeout"), "the recorder missed detections")
            time.sleep(0.2)  # the last belief publication
            counts = recorder.close()
            mission.get_logger().info(f"bag {mission.param('record')}: {sum(counts.values())} messages")
        for line in summary.lines():
            mission.get_logger().info(line)
        if figure:
            from search_planner.evaluation.figures import plot_mission

            flown = {kind: vehicle.trajectory for kind, vehicle in sensor.vehicles.items()}
            path = plot_mission(server.scenario, server.state.environment(), server.state.objects(),
                                sensor.truth.environment, open_loop, figure, flown=flown)
            mission.get_logger().info(f"figure: {path}")
        return 0
    except STARTUP_ERRORS + (TimeoutError, RuntimeError) as exc:
        if not rclpy.ok():  # a stop signal shut ROS down while a node was being made or called: stopped
            return 0
        if isinstance(exc, (TimeoutError, RuntimeError)) and not isinstance(exc, STARTUP_ERRORS):
            print(f"bringup: error: {exc}")
            return 1
        if started:  # the mission failed on the way
            print(f"bringup: error: {exc}")
            return 1
        print(f"bringup: error: {exc}", file=sys.stderr)  # it could not start: the reason, exit 2
        return 2
    except KeyboardInterrupt:
        return 0  # stopped (SIGINT/SIGTERM), as the nodes are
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
