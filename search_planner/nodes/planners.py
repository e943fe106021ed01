"""characterization_planner and search_planner: re-plan the rest of a mission in flight (docs/ros.md).

Each takes in the whole belief (``belief/evidence``: every cell's measurements so far; or, from a
source that publishes no evidence, ``belief/environment``) and its vehicle's pose
(``<prefix>/pose``), and publishes its path (nav_msgs/Path, transient-local). A plan starts from
the vehicle's state on the last published path (the latest waypoint it has reached, the moves it
has flown), or at the mission start before any pose. Plans are made on the trigger service, and,
with ``replan_on_update``, whenever the belief changes or the vehicle completes a pass. Planning
runs on its own thread, so beliefs and poses keep arriving while a plan is computed.

On a fleet (docs/fleets.md "Interfaces") search_planner plans the whole fleet first (bands
included) and publishes every vehicle's path on ``search/<name>/path``; from then on it tracks each
vehicle on its own path from ``search/<name>/pose`` and re-plans a vehicle by the same rules, from
its own state, within its band of that first plan, on everything every vehicle has measured.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from msg_adapters.beliefs import environment_belief_from_multiarray
from msg_adapters.diagnostics import counters_status
from msg_adapters.evidence import evidence_from_multiarray
from msg_adapters.markers import FLEET_COLOURS, path_markers
from msg_adapters.paths import pose_cell, waypoints_to_path
from search_planner.io.belief_file import StateFileError
from search_planner.model.cell_evidence import CellEvidence
from search_planner.planning.flight_state import mission_start, past_visits, replan_point
from search_planner.planning.lanes import LaneState, PlanError
from search_planner.planning.path_tracking import PathTracker, path_measures
from search_planner.planning.planner import METHODS_OF, MethodError, Planner, PlanResult, load_kernels

from .common import LATCHED_QOS, POSE_QOS, ManagedNode, Throttle, at_least, one_of, run
from .flight_store import FlightStore, path_cells_of
from .parameters import CHARACTERIZATION_PLANNER, SEARCH_PLANNER


@dataclass
class Flight:
    """A published path and how far the vehicle has flown it."""

    result: PlanResult
    tracker: PathTracker


@dataclass(frozen=True)
class Replan:
    """One published plan, as logged: where it starts and what it expects."""

    vehicle: str
    method: str
    passes: int  # passes the vehicle had completed when the plan was made
    used: int  # moves flown before the plan
    budget_left: int
    cost: int
    objective: float
    milliseconds: float
    start: tuple[int, int]  # the cell the new path starts at

    def line(self, prefix: str) -> str:
        value = (f"anticipated log accuracy {self.objective:.4f}" if prefix == "search"
                 else f"objective {self.objective:.4f}")
        return (f"{prefix}/path {self.vehicle}/{self.method}: after pass {self.passes}, at move {self.used} "
                f"(cell {self.start}), budget left {self.budget_left}, {self.milliseconds:.1f} ms, {value}, "
                f"cost {self.cost}")


@dataclass
class FleetVehicle:
    """A fleet vehicle as search_planner knows it (docs/fleets.md "Interfaces"): the band it
    re-plans within (None: none, never re-planned) and its flights, kept as the node keeps its own
    vehicle's (``flight``, ``previous``, ``passes``, ``last``)."""

    name: str
    band: tuple[int, int] | None
    flight: Flight
    previous: Flight | None = None
    passes: int = 0
    last: PlanResult | None = None

    @property
    def prefix(self) -> str:
        return f"search/{self.name}"

    def complete(self) -> bool:
        """Its budget is spent at its latest known position."""
        return self.flight.result.lanes.remaining - self.flight.tracker.reached <= 0


REPLAN_TRIES = 3  # plans made for one request when the vehicle keeps moving past them


class PlannerNode(ManagedNode):
    """Shared shell: belief and pose in, path out, plan on trigger or on update."""

    prefix = ""
    _missed = False  # a re-plan asked for while inactive: made on activation

    def __init__(self, name: str, **kwargs) -> None:
        super().__init__(name, **kwargs)

    def _configure(self) -> None:
        name = self.get_name()
        self.scenario = self.declare_scenario()
        self.planner = Planner(self.scenario)
        # before any input arrives: the first plan answers as fast as the next ones
        load_kernels(characterization=self.prefix == "characterization", area=not self.scenario.geometry.is_full,
                     fleet=self.prefix == "search" and bool(self.scenario.fleet))
        self._declare_own()
        self.declare("method", validator=self._check_method)
        self.declare("replan_on_update")
        self.declare("plan_on_start")
        self.triggered = False  # a first plan was asked for (see may_replan)
        self._complete_logged = False
        self.belief = np.array(self.scenario.env_prior)
        self.evidence: CellEvidence | None = None  # from belief/evidence; None: only belief/environment
        self.last: PlanResult | None = None
        self.flight: Flight | None = None  # the last published path
        self.previous: Flight | None = None  # the one before: the vehicle may not have taken the last yet
        self.passes = 0  # passes the vehicle has completed
        # malformed inputs ignored (docs/reliability.md "Diagnostics"), reported on diagnostics once there
        # is one (nothing is published while all is well: belief_server's status stays the only one)
        self.ignored = {"beliefs_ignored": 0, "evidence_ignored": 0, "poses_ignored": 0, "poses_off_path": 0}
        self._report_due = False
        self._warning_due = Throttle(1.0)  # one warning a second per counter
        self.replans: list[Replan] = []
        self._lock = threading.Lock()  # belief, evidence, flights
        self._planning = threading.Lock()  # one plan at a time
        self._replan = threading.Event()
        self._closing = False
        self._store = FlightStore(self, Flight)  # state_file: restores the flight of a planner restarted mid-mission
        self.pub_path = self.create_publisher(Path, f"{self.prefix}/path", LATCHED_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, f"{self.prefix}/markers", LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.create_timer(1.0, self._report, callback_group=MutuallyExclusiveCallbackGroup())
        self._inputs = inputs = MutuallyExclusiveCallbackGroup()  # beliefs and poses, one at a time
        self.create_subscription(Float64MultiArray, "belief/environment", self._on_belief, LATCHED_QOS,
                                 callback_group=inputs)
        self.create_subscription(Float64MultiArray, "belief/evidence", self._on_evidence, LATCHED_QOS,
                                 callback_group=inputs)
        self.create_subscription(PoseStamped, f"{self.prefix}/pose", self._on_pose, POSE_QOS, callback_group=inputs)
        self.create_service(Trigger, f"{self.prefix}/plan", self._on_trigger,
                            callback_group=MutuallyExclusiveCallbackGroup())
        # re-planning on update runs on its own thread: beliefs keep arriving while it plans
        self._worker = threading.Thread(target=self._replan_loop, name=f"{name}_replan", daemon=True)
        self._worker.start()
        self.triggered = self._store.restored  # a resumed mission counts as triggered (see may_replan)

    # ------------------------------------------------------------------ per vehicle

    def _declare_own(self) -> None: ...

    def vehicle(self) -> str:
        raise NotImplementedError

    def _check_method(self, method: str) -> str | None:
        allowed = METHODS_OF[self.vehicle()]
        return None if method in allowed else f"not defined for the {self.vehicle()} vehicle ({', '.join(allowed)})"

    def _options(self) -> dict:
        """Extra keyword arguments of Planner.plan for this vehicle."""
        return {}

    def _publish_extra(self, result: PlanResult) -> None: ...

    # ------------------------------------------------------------------ callbacks

    @property
    def pose_cell(self) -> tuple[int, int] | None:
        """The vehicle's cell as far as this planner knows (its progress on the path it flies), or
        None before the first path."""
        with self._lock:
            flight = self.flight
        return None if flight is None else flight.tracker.cells[flight.tracker.reached]

    def _warn(self, what: str, counter: str) -> None:
        """One more on ``counter`` (diagnostics) and a warning, at most one a second per counter; the
        last good path stays."""
        self.ignored[counter] += 1
        self._report_due = True
        if self._warning_due(counter):
            self.get_logger().warning(f"{what} ({self.ignored[counter]} {counter.replace('_', ' ')} so far)")

    def _report(self) -> None:
        if self._report_due:
            self._report_due = False
            counts = dict(self.ignored)
            self.pub_diag.publish(counters_status(self.get_name(), counts, stamp=self.get_clock().now().to_msg(),
                                                  message=", ".join(f"{v} {k}" for k, v in counts.items()),
                                                  warn=any(counts.values())))

    def _on_belief(self, msg: Float64MultiArray) -> None:
        try:
            belief = environment_belief_from_multiarray(msg, self.scenario)
        except ValueError as exc:
            self._warn(f"belief/environment ignored: {exc}", "beliefs_ignored")
            return
        with self._lock:
            if self.evidence is not None:
                return  # belief/evidence holds this and more
            self.belief = belief
        self._updated()

    def _on_evidence(self, msg: Float64MultiArray) -> None:
        try:
            evidence = evidence_from_multiarray(msg, self.scenario)
        except ValueError as exc:
            self._warn(f"belief/evidence ignored: {exc}", "evidence_ignored")
            return
        belief = evidence.environment_belief(self.scenario)
        with self._lock:
            self.evidence, self.belief = evidence, belief
        self._updated()

    def _on_pose(self, msg: PoseStamped) -> None:
        if self._track(self, self.prefix, msg) and self.may_replan():
            self._replan.set()

    def _track(self, holder, prefix: str, msg: PoseStamped) -> bool:
        """Move the progress of the vehicle flying ``holder``'s paths (this node's own vehicle, or a
        fleet vehicle: anything with ``flight``, ``previous`` and ``passes``) on to its pose ``msg``
        heard on ``{prefix}/pose``; whether a re-plan is due (it completed a pass, went back to the
        path before, or placed a resumed flight)."""
        try:
            cell = pose_cell(msg, self.scenario)
        except ValueError as exc:
            self._warn(f"{prefix}/pose ignored: {exc}", "poses_ignored")
            return False
        if not self.scenario.on_lanes(*cell):  # with or without a path: the last known progress is kept
            self._warn(f"{prefix}/pose at cell {cell} is off the grid and its outside lane cells: kept the "
                       "last known progress", "poses_off_path")
            return False
        replan = False
        with self._lock:
            if holder.flight is None:  # no path to place it on: the first plan starts at the mission start
                return False
            completed = holder.flight.tracker.advance(cell)
            if completed is None and holder.previous:
                completed = holder.previous.tracker.advance(cell)
                if completed is not None:  # the vehicle is still on the path before the last one
                    holder.flight, holder.previous, replan = holder.previous, None, True
            if completed is None:  # neither the pose nor anything else of it is taken
                self._warn(f"{prefix}/pose at cell {cell} is not on the rest of the last path: kept the last "
                           "known progress", "poses_off_path")
            elif completed:
                holder.passes += completed
                replan = True
            if completed is not None:
                replan |= self._store.placed()  # the first pose after a resume: re-plan from there
                self._store.save()
        return replan

    def _updated(self) -> None:
        if self.may_replan() and not self._store.waiting:
            self._replan.set()

    def may_replan(self) -> bool:
        """Whether an update (a new belief, a completed pass) may make a plan unasked: the one rule
        (docs/ros.md "Triggers and the end of a mission"). Only with ``replan_on_update``, only once the planner
        counts as triggered (``{prefix}/plan`` was called, ``plan_on_start`` is set, or it resumed a
        mission from its state file: set ``triggered``), and never once the budget is spent."""
        if self.mission_complete():
            return False
        return self.param("replan_on_update") and (self.triggered or self.param("plan_on_start"))

    def budget_left(self) -> int | None:
        """Moves left at the vehicle's latest known position on its path; None before any path."""
        with self._lock:
            flight = self.flight
        if flight is None:
            return None
        lanes = flight.result.lanes
        return lanes.remaining - flight.tracker.reached

    def mission_complete(self) -> bool:
        """The budget is spent: no more plans (logged once, in moves, km and hours)."""
        left = self.budget_left()
        if left is None or left > 0:
            return False
        if not self._complete_logged:
            self._complete_logged = True
            from search_planner.model.units import moves_text

            budget = self.planner.lanes(self.vehicle()).budget
            self.get_logger().info(f"{self.prefix}: mission complete, budget of {moves_text(self.scenario, budget)} "
                                   "spent: no more re-plans")
        return True

    def _replan_loop(self) -> None:
        while True:
            self._replan.wait()
            if self._closing:
                return
            self._replan.clear()
            if not self.active:  # inputs are taken in while inactive, plans are made once active
                self._missed = True
                continue
            if self.mission_complete():  # asked for while the vehicle flew its last moves
                continue
            try:
                self.plan_and_publish()
            except (PlanError, MethodError):
                pass  # logged; the node keeps running

    def _activate(self) -> None:
        self._store.resume()  # a restored flight's path, from where the vehicle had reached
        self.log_ready()
        if self._missed:
            self._missed = False
            self._replan.set()

    def _release(self) -> None:
        self._closing = True
        if hasattr(self, "_replan"):  # absent when configuring failed
            self._replan.set()
        if getattr(self, "_worker", None):
            self._worker.join(timeout=5.0)
        store = self.__dict__.pop("_store", None)
        if store is not None:
            store.close()

    def _on_trigger(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.triggered = True
        if self.mission_complete():
            response.success, response.message = True, f"{self.prefix}: mission complete, the budget is spent"
            return response
        try:
            self.plan_and_publish()
        except (PlanError, MethodError) as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success, response.message = True, self.replans[-1].line(self.prefix)
        return response

    # ------------------------------------------------------------------ planning

    def _state(self, flight: Flight, moves: int, evidence: CellEvidence | None) -> LaneState:
        """The vehicle's state after ``moves`` moves of ``flight``. Its past visits are the counts in
        the evidence, or the visits of the paths flown where the evidence has not caught up yet (a
        pose arrives before the belief server publishes the measurement made there)."""
        on_path = self.planner.state_on_path(flight.result, moves)
        if evidence is None:
            return on_path
        counted = self.planner.state_on_path(flight.result, moves, evidence).visits
        # more measurements than the cap (another sender, a resent bag): the cell is used up, no more
        cap = flight.result.lanes.max_visits
        return replace(on_path, visits=np.minimum(np.maximum(counted, on_path.visits), cap))

    def _start(self, evidence: CellEvidence | None) -> LaneState | None:
        """The mission start for a first plan: None (a fresh mission), or, where the evidence already
        holds this vehicle's visits (another sender, a restart), the start with those visits, at most
        ``max_visits`` a cell, counted against the cap."""
        if evidence is None:
            return None
        lanes = self.planner.lanes(self.vehicle())
        return mission_start(lanes, past_visits(evidence, self.vehicle(), lanes))

    def plan_and_publish(self) -> PlanResult:
        """Plan from the vehicle's state and publish the path from where the vehicle is
        (:meth:`_plan_flight`)."""
        with self._planning:
            result, path, record = self._plan_flight(self, self._plan_vehicle)
            self.pub_path.publish(path)
            self.pub_markers.publish(path_markers(path, self.scenario, self.prefix))
            self._publish_extra(result)
        self.get_logger().info(record.line(self.prefix))
        return result

    def _plan_vehicle(self, flight: Flight | None, moves: int, belief: np.ndarray,
                      evidence: CellEvidence | None) -> tuple[PlanResult, int]:
        """This node's vehicle's plan from its state after ``moves`` moves of ``flight`` (None: the
        mission start), and the moves it had flown."""
        state = self._state(flight, moves, evidence) if flight else self._start(evidence)
        # with evidence the values are conditioned on it, from the prior (docs/replanning.md)
        result = self.planner.plan(self.vehicle(), self.param("method"), state=state, evidence=evidence,
                                   env_belief=belief if evidence is None else None, **self._options())
        return result, state.used if state is not None else 0

    def _plan_flight(self, holder, plan: Callable[..., tuple[PlanResult, int]]) -> tuple[PlanResult, Path, Replan]:
        """Plan the rest of the flight of ``holder``'s vehicle (see :meth:`_track`) with ``plan(flight,
        moves, belief, evidence)`` and install it; the path to publish, from where the vehicle is. If
        the vehicle flew on along its path while this was planned, to a cell the new path does not
        pass, the plan no longer starts at the vehicle: it is made again from the new state (at
        most ``REPLAN_TRIES`` times; docs/ros.md "Planning while taking in data"). Call with
        ``_planning`` held."""
        for attempt in range(1, REPLAN_TRIES + 1):
            with self._lock:
                belief = self.belief.copy()
                evidence, flight, passes = self.evidence, holder.flight, holder.passes
                moves = flight.tracker.reached if flight else 0
                if flight:  # mid edge step (a survey area): from the last state passed, flown on since
                    moves = replan_point(flight.result.lanes, flight.result.plan, moves)
            try:
                result, used = plan(flight, moves, belief, evidence)
            except (PlanError, MethodError) as exc:
                self.get_logger().error(f"planning failed: {exc}")
                raise
            waypoints = result.lanes.waypoints(result.plan, self.scenario)
            cells = [self.scenario.cell_of(x, y) for x, y, _ in waypoints]
            record = Replan(result.vehicle, result.method, passes, used, result.lanes.budget - used,
                            result.cost, result.objective, result.seconds * 1e3, cells[0])
            with self._lock:
                tracker = PathTracker(cells, path_measures(result.lanes, result.plan))
                retry = attempt < REPLAN_TRIES
                if flight is not None and holder.flight is not flight and retry:
                    continue  # it went back to the path before the one planned from: plan from there
                if flight is not None and holder.flight is flight:
                    since = flight.tracker.cells[moves: flight.tracker.reached + 1]  # flown while planning
                    if cells[: len(since)] == since:
                        tracker.reached = len(since) - 1  # the new path's first moves: installed from there
                    elif retry:
                        continue  # it flew on another way than the new path: plan from where it is
                holder.previous, holder.flight, holder.last = holder.flight, Flight(result, tracker), result
                self.replans.append(record)
                ahead = tracker.reached
                self._store.save()
            break
        self.planned_on = (belief, evidence)  # what _publish_extra reports on
        self._store.flush()  # on disk before any vehicle can fly it
        # published from the vehicle's latest pose: the moves it has already flown are left out
        path = waypoints_to_path(waypoints[ahead:], self.scenario.frame_id, self.get_clock().now().to_msg())
        return result, path, record


class CharacterizationPlanner(PlannerNode):
    prefix = "characterization"
    executable, parameters = "characterization_planner", CHARACTERIZATION_PLANNER

    def __init__(self, name: str = "characterization_planner", **kwargs) -> None:
        super().__init__(name, **kwargs)

    def _declare_own(self) -> None:
        self.declare("seed", self.scenario.seed, validator=at_least(0))
        self.declare("exact")

    def vehicle(self) -> str:
        return "characterization"

    def _options(self) -> dict:
        return {"exact": self.param("exact"), "seed": self.param("seed")}


class SearchPlanner(PlannerNode):
    prefix = "search"
    executable, parameters = "search_planner", SEARCH_PLANNER

    def __init__(self, name: str = "search_planner", **kwargs) -> None:
        super().__init__(name, **kwargs)

    def _configure(self) -> None:
        super()._configure()
        self.pub_accuracy = self.create_publisher(Float64, "search/anticipated_accuracy", LATCHED_QOS)
        self.pub_log_accuracy = self.create_publisher(Float64, "search/anticipated_log_accuracy", LATCHED_QOS)
        # a fleet (docs/fleets.md "Interfaces"): one path per vehicle
        self.pub_fleet = {name: self.create_publisher(Path, f"search/{name}/path", LATCHED_QOS)
                          for name, _ in self.scenario.fleet}
        self.pub_fleet_markers = {name: self.create_publisher(MarkerArray, f"search/{name}/markers", LATCHED_QOS)
                                  for name in self.pub_fleet}
        self.fleet_colours = {name: FLEET_COLOURS[i % len(FLEET_COLOURS)] for i, name in enumerate(self.pub_fleet)}
        self.fleet_vehicles: dict[str, FleetVehicle] = {}  # from the first fleet plan on
        self._due: set[str] = set()  # fleet vehicles a re-plan is due for
        for name in self.pub_fleet:  # each vehicle's pose, taken in with the beliefs
            self.create_subscription(PoseStamped, f"search/{name}/pose",
                                     lambda msg, name=name: self._on_fleet_pose(name, msg), POSE_QOS,
                                     callback_group=self._inputs)

    def _flies_fleet(self) -> bool:
        return bool(self.pub_fleet) and self.vehicle() == "search"

    def plan_and_publish(self) -> PlanResult:
        if not self._flies_fleet():
            return super().plan_and_publish()
        with self._planning:
            if not self.fleet_vehicles:
                return self._plan_fleet()
            self._replan_fleet()
            return self.last

    def _plan_fleet(self) -> PlanResult:
        """Plan the fleet on the latest belief and evidence and publish every vehicle's path from its
        start; its bands are those every later re-plan keeps to (call with ``_planning`` held)."""
        from search_planner.planning.fleet_planner import plan_fleet, replan_band, vehicle_result

        with self._lock:
            belief, evidence = self.belief.copy(), self.evidence
        try:
            result = plan_fleet(self.planner, self.param("method"),
                                env_belief=belief if evidence is None else None, evidence=evidence)
        except (PlanError, MethodError) as exc:
            self.get_logger().error(f"planning failed: {exc}")
            raise
        with self._lock:  # logged as the first vehicle's plan with the fleet's objective
            self.last = result
            self.replans.append(Replan("search", result.method, 0, 0, result.lanes.budget, result.cost,
                                       result.objective, result.seconds * 1e3, result.lanes.start_cell()))
            for v in result.fleet.vehicles:
                own = vehicle_result(result, v)
                tracker = PathTracker(path_cells_of(own, self.scenario), path_measures(v.lanes, v.plan))
                self.fleet_vehicles[v.name] = FleetVehicle(v.name, replan_band(result, v), Flight(own, tracker),
                                                           last=own)
        self.planned_on = (belief, evidence)
        stamp = self.get_clock().now().to_msg()
        for v in result.fleet.vehicles:
            self._publish_fleet_path(v.name, waypoints_to_path(v.lanes.waypoints(v.plan, self.scenario),
                                                               self.scenario.frame_id, stamp))
            band = "no band" if v.band is None else f"band rows {v.band[0]}..{v.band[1]}"
            self.get_logger().info(f"search/{v.name}/path: {band}, {v.lanes.cost(v.plan)} moves")
        self._publish_extra(result)
        return result

    def _replan_fleet(self) -> list[str]:
        """Re-plan every fleet vehicle a re-plan is due for, in the scenario's order: the rest of its
        mission from its state, within its band, on everything every vehicle measured; its new path
        published from where it is (docs/fleets.md "Interfaces"). A vehicle without a band or whose
        budget is spent is not re-planned. The lines logged; call with ``_planning`` held."""
        with self._lock:
            due, self._due = self._due, set()
        lines = []
        for vehicle in self.fleet_vehicles.values():
            if vehicle.name not in due or vehicle.band is None or vehicle.complete():
                continue
            _, path, record = self._plan_flight(vehicle, partial(self._plan_in_band, vehicle.band))
            self._publish_fleet_path(vehicle.name, path)
            lines.append(record.line(vehicle.prefix))
            self.get_logger().info(lines[-1])
        return lines

    def _publish_fleet_path(self, name: str, path: Path) -> None:
        """Publish fleet vehicle ``name``'s path and its markers (namespace ``search/<name>``,
        docs/ros.md "Markers")."""
        self.pub_fleet[name].publish(path)
        self.pub_fleet_markers[name].publish(path_markers(path, self.scenario, f"search/{name}",
                                                          self.fleet_colours[name]))

    def replan_vehicles(self, names: Sequence[str]) -> list[str]:
        """Re-plan the fleet vehicles ``names`` now, after the first fleet plan (bringup's ``replan:
        pass``); the lines logged for their plans."""
        with self._lock:
            self._due.update(names)
        with self._planning:
            return self._replan_fleet()

    def _plan_in_band(self, band: tuple[int, int], flight: Flight, moves: int, belief: np.ndarray,
                      evidence: CellEvidence | None) -> tuple[PlanResult, int]:
        """A fleet vehicle's plan from its state after ``moves`` moves of ``flight``, within ``band``."""
        from search_planner.planning.fleet_planner import plan_in_band

        state = self._state(flight, moves, evidence)
        result = plan_in_band(self.planner, self.param("method"), flight.result.lanes, state, band, evidence,
                              env_belief=belief if evidence is None else None)
        return result, state.used

    def _on_fleet_pose(self, name: str, msg: PoseStamped) -> None:
        vehicle = self.fleet_vehicles.get(name)
        if vehicle is None:  # before the first fleet plan: it starts at the mission start
            return
        if self._track(vehicle, vehicle.prefix, msg) and self.may_replan():
            with self._lock:
                self._due.add(name)
            self._replan.set()

    def _updated(self) -> None:
        if self.may_replan():
            with self._lock:  # a new belief: every fleet vehicle re-plans on it
                self._due.update(self.fleet_vehicles)
        super()._updated()

    def _on_trigger(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:  # asked for: every fleet vehicle re-plans (the first call plans the fleet)
            self._due.update(self.fleet_vehicles)
        return super()._on_trigger(request, response)

    def mission_complete(self) -> bool:
        """A single vehicle's rule; a fleet's mission is complete once every vehicle with a band has
        spent its budget."""
        if not (self._flies_fleet() and self.fleet_vehicles):
            return super().mission_complete()
        with self._lock:
            vehicles = list(self.fleet_vehicles.values())
        if not all(v.band is None or v.complete() for v in vehicles):
            return False
        if not self._complete_logged:
            self._complete_logged = True
            self.get_logger().info("search: fleet mission complete, every vehicle's budget spent: no more re-plans")
        return True

    def _declare_own(self) -> None:
        self.declare("mode", validator=self._check_mode)
        if self.scenario.fleet and self.param("mode") == "separate" and self.declare("state_file"):
            raise StateFileError(f"state_file = {self.param('state_file')!r}: a fleet's flights are not persisted "
                                 "(docs/fleets.md \"Interfaces\"); leave state_file empty")

    def _check_mode(self, mode: str) -> str | None:
        reason = one_of("separate", "combined")(mode)
        if reason:
            return reason
        if self.has_parameter("method"):
            vehicle = "combined" if mode == "combined" else "search"
            if self.param("method") not in METHODS_OF[vehicle]:
                return f"method {self.param('method')!r} is not defined in {mode} mode"
        return None

    def vehicle(self) -> str:
        return "combined" if self.param("mode") == "combined" else "search"

    def _publish_extra(self, result: PlanResult) -> None:
        self.pub_accuracy.publish(Float64(data=math.exp(result.objective)))
        self.pub_log_accuracy.publish(Float64(data=result.objective))
        self._log_mean_accuracy(result)

    def _log_mean_accuracy(self, result: PlanResult) -> None:
        """The plan's geometric-mean accuracy per cell (docs/planning.md "Accuracy per cell"), on the
        belief and evidence it was planned on."""
        from search_planner.planning.plan_accuracy import mean_accuracy

        belief, evidence = self.planned_on
        env = belief if evidence is None else self.scenario.env_prior
        accuracy = mean_accuracy(self.scenario, result, env, self.planner.model, evidence)
        if accuracy is not None:
            self.get_logger().info(f"search/path anticipated {accuracy.line()}, log accuracy {result.objective:.4f}")


def main_characterization(args: Sequence[str] | None = None) -> int:
    return run(CharacterizationPlanner, args, threads=2)


def main_search(args: Sequence[str] | None = None) -> int:
    return run(SearchPlanner, args, threads=2)
