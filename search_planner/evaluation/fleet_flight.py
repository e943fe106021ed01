"""Flying a fleet with re-planning (docs/fleets.md "Missions in flight"): all vehicles move at
once, one move per time step; a vehicle that completes a pass re-plans the rest of its mission
within its band, on everything every vehicle has measured so far."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from search_planner.evaluation.pass_ends import first_pass_end
from search_planner.evaluation.simulation import MeasurementTables
from search_planner.model.cell_evidence import CellEvidence
from search_planner.planning.fleet_planner import plan_in_band, replan_band, vehicle_result
from search_planner.planning.flight_state import past_visits, state_on_path
from search_planner.planning.planner import Planner, PlanResult

Band = tuple[int, int]


@dataclass
class _Flying:
    """One vehicle in the air: its current plan, the time step it began, where the plan's first
    completed pass ends (moves from its beginning) and its band for re-plans."""

    result: PlanResult
    began: int
    band: Band
    positions: list[tuple[int, int]] = field(default_factory=list)
    measuring: list[bool] = field(default_factory=list)
    stop: int = 0
    replans: int = 0

    def load(self, result: PlanResult, began: int) -> None:
        self.result, self.began = result, began
        self.positions = result.positions
        self.measuring = result.lanes.measuring(result.plan)
        self.stop = first_pass_end(result, self.positions)


def fly_fleet_replanning(planner: Planner, fleet: PlanResult, method: str, evidence: CellEvidence,
                         tables: MeasurementTables) -> list[int]:
    """Fly the fleet plan ``fleet`` (a :class:`~search_planner.planning.fleet_planner.FleetResult`),
    each vehicle re-planning with ``method`` within its band after each completed pass on all of
    ``evidence`` (updated in place with the search measurements). The ``v``-th visit of a cell reads
    ``tables.z[i, v]`` (bands are disjoint: one vehicle visits a cell). Returns each vehicle's moves.

    A vehicle's band for re-plans is the band of the fleet plan; a vehicle without one has nothing
    to re-plan; a one-vehicle fleet re-plans on the whole area, as the single mission does."""
    s = planner.scenario
    visits = np.zeros(s.n_cells, dtype=np.int64)
    flying = []
    for part in fleet.fleet.vehicles:
        craft = _Flying(vehicle_result(fleet, part), 0, replan_band(fleet, part))
        craft.load(craft.result, 0)
        flying.append(craft)
    moves = [0] * len(flying)
    t = 0
    while any(t - c.began < len(c.positions) for c in flying):
        t += 1
        for index, craft in enumerate(flying):
            step = t - craft.began - 1  # this vehicle's move index in its current plan
            if step >= len(craft.positions):
                continue
            moves[index] += 1
            if craft.measuring[step]:
                r, c = craft.positions[step]
                cell = r * s.cols + c
                evidence.add_search(s, np.array([cell]), np.array([tables.z[cell, visits[cell]]]))
                visits[cell] += 1
        for craft in flying:  # the vehicles that completed a pass at this step re-plan, in order
            if craft.band is not None and t - craft.began == craft.stop < len(craft.positions):
                craft.load(_replan(planner, craft, method, evidence), t)
    return moves


def _replan(planner: Planner, craft: _Flying, method: str, evidence: CellEvidence) -> PlanResult:
    """The rest of ``craft``'s mission within its band on ``evidence`` (its own past visits)."""
    lanes = craft.result.lanes
    state = state_on_path(lanes, craft.result.plan, craft.stop, past_visits(evidence, "search", lanes), craft.positions)
    craft.replans += 1
    return plan_in_band(planner, method, lanes, state, craft.band, evidence)
