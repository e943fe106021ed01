"""Planning a fleet scenario's search vehicles together (docs/fleets.md): the values of one search
objective, the optimal split (:mod:`.fleet`) and the ``plan`` object with every vehicle's part."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import Scenario
from search_planner.planning.fleet import FleetPlan, VehiclePlan, optimise_fleet
from search_planner.planning.lanes import LanesModel, LaneState
from search_planner.planning.planner import MethodError, Planner, PlanResult

FLEET_METHODS = ("proposed", "no-env", "calibrated")  # the search methods that optimise


def fleet_missions(scenario: Scenario) -> list[LanesModel]:
    """Each vehicle's lanes, in the scenario's order."""
    return [LanesModel.for_mission(scenario, mission) for _, mission in scenario.fleet]


@dataclass(frozen=True)
class FleetResult(PlanResult):
    """A fleet plan as a :class:`PlanResult`: ``lanes``/``plan`` are the first vehicle's (its cap
    raised to the fleet's), ``objective`` and :meth:`visit_counts` the fleet's."""

    fleet: FleetPlan | None = None

    def visit_counts(self) -> np.ndarray:
        return self.fleet.visit_counts()

    def to_json(self) -> dict[str, Any]:
        vehicles = [{"name": v.name, "band": None if v.band is None else list(v.band),
                     "positions": [list(p) for p in v.lanes.positions(v.plan)],
                     "measured": [list(p) for p in v.lanes.measured(v.plan)],
                     "cost": v.lanes.cost(v.plan)} for v in self.fleet.vehicles]
        return {**super().to_json(), "vehicles": vehicles}


def plan_fleet(planner: Planner, method: str = "proposed", env_belief: np.ndarray | None = None,
               evidence: CellEvidence | None = None) -> FleetResult:
    """The proven-optimal fleet plan of ``planner``'s scenario for the search objective ``method``
    on ``env_belief`` (default: the prior), conditioned on ``evidence`` (measurements so far, none
    by the fleet itself: every vehicle starts from its mission start)."""
    start = time.perf_counter()
    scenario = planner.scenario
    if method not in FLEET_METHODS:
        raise MethodError(f"method {method!r} is not planned for a fleet (choose from {', '.join(FLEET_METHODS)})")
    missions = fleet_missions(scenario)
    cap = max(lanes.max_visits for lanes in missions)
    belief = scenario.env_prior if env_belief is None else np.asarray(env_belief, dtype=float)
    values = planner.cell_values("search", method, belief, evidence=evidence, max_visits=cap)
    values = values.reshape(scenario.rows, scenario.cols, -1)
    fleet = optimise_fleet([name for name, _ in scenario.fleet], missions, values)
    first = fleet.vehicles[0]
    return FleetResult("search", method, dataclasses.replace(first.lanes, max_visits=cap), first.plan, fleet.value,
                       fleet.optimal, time.perf_counter() - start, fleet)


def vehicle_result(fleet: FleetResult, part: VehiclePlan) -> PlanResult:
    """``part`` of the fleet plan ``fleet`` as a plan of its own (for flying and re-planning it; its
    own share of the objective is not computed: 0)."""
    return PlanResult("search", fleet.method, part.lanes, part.plan, 0.0, fleet.optimal, 0.0)


def replan_band(fleet: FleetResult, part: VehiclePlan) -> tuple[int, int] | None:
    """The rows ``part``'s vehicle re-plans within in flight (docs/fleets.md "Missions in flight"): its
    band in ``fleet`` (None: it has nothing to re-plan), or every row with a run in a one-vehicle fleet."""
    if len(fleet.fleet.vehicles) == 1:
        return fleet.lanes.area.run_rows
    return part.band


def plan_in_band(planner: Planner, method: str, lanes: LanesModel, state: LaneState, band: tuple[int, int],
                 evidence: CellEvidence | None, env_belief: np.ndarray | None = None) -> PlanResult:
    """The rest of a fleet vehicle's mission (``lanes``, flown to ``state``) within the rows ``band``,
    on ``evidence`` (everything every vehicle has measured, or None; the values conditioned on it from
    ``env_belief``, default the prior): every cell outside the band counts as visited up to the cap,
    so no pass leaves it (docs/fleets.md "Missions in flight")."""
    start = time.perf_counter()
    if method not in FLEET_METHODS:
        raise MethodError(f"method {method!r} is not planned for a fleet (choose from {', '.join(FLEET_METHODS)})")
    visits = np.array(state.visits, dtype=np.int64)
    outside = np.ones(lanes.rows, dtype=bool)
    outside[band[0]: band[1] + 1] = False
    visits[outside] = lanes.max_visits
    flying = lanes.continuation(dataclasses.replace(state, visits=visits))
    belief = planner.scenario.env_prior if env_belief is None else np.asarray(env_belief, dtype=float)
    values = planner.cell_values("search", method, belief, evidence=evidence, max_visits=lanes.max_visits)
    solution = flying.optimise(values.reshape(lanes.rows, lanes.cols, -1))
    return PlanResult("search", method, flying, solution.plan, solution.value, solution.optimal,
                      time.perf_counter() - start)
