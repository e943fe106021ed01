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
from search_planner.planning.fleet import FleetPlan, optimise_fleet
from search_planner.planning.lanes import LanesModel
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
