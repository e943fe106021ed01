"""Planning front end: one call per (vehicle, method) of docs/planning.md §Objectives, on any environment belief."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.lane_geometry import LaneGeometry
from search_planner.model.scenario import Scenario
from search_planner.model.sensor_model import SensorModel
from search_planner.planning.base import plan_value
from search_planner.planning.characterization_gain import (
    characterization_gain,
    measured_probability_exact,
    measured_probability_sampled,
    measurement_predictive,
)
from search_planner.planning.flight_state import past_visits, state_on_path
from search_planner.planning.kernels import forced
from search_planner.planning.lane_optimizer import decompose_rows, optimise_lanes
from search_planner.planning.lanes import LanePlan, LanesModel, LaneState
from search_planner.planning.lawnmower import lawnmower_plan, lawnmower_rest
from search_planner.planning.measured_cells import pooled_counts
from search_planner.planning.objectives import (
    calibrated_values,
    combined_entropy_values,
    combined_values,
    once_values,
    search_values,
)

VEHICLES = ("search", "characterization", "combined")
METHODS = ("proposed", "entropy", "lawnmower", "no-env", "calibrated")
METHODS_OF = {
    "search": ("proposed", "no-env", "lawnmower", "calibrated"),
    "characterization": ("proposed", "entropy", "lawnmower", "no-env"),
    "combined": ("proposed", "entropy", "lawnmower", "no-env", "calibrated"),
}


class MethodError(ValueError):
    """A vehicle/method pair docs/planning.md §Objectives does not define."""


@dataclass(frozen=True)
class PlanResult:
    """A planned path with its objective (docs/cli.md ``plan`` object)."""

    vehicle: str
    method: str
    lanes: LanesModel
    plan: LanePlan
    objective: float
    optimal: bool
    seconds: float

    @property
    def positions(self) -> list[tuple[int, int]]:
        return self.lanes.positions(self.plan)

    @property
    def measured(self) -> list[tuple[int, int]]:
        return self.lanes.measured(self.plan)

    @property
    def cost(self) -> int:
        return self.lanes.cost(self.plan)

    def visit_counts(self) -> np.ndarray:
        return self.lanes.visit_counts(self.plan)

    def to_json(self) -> dict[str, Any]:
        return {
            "positions": [list(p) for p in self.positions],
            "measured": [list(p) for p in self.measured],
            "cost": self.cost,
            "objective": self.objective,
            "optimal": self.optimal,
            "seconds": self.seconds,
        }


class Planner:
    """Plans for one scenario; the sensor tables are computed once and reused."""

    def __init__(self, scenario: Scenario, model: SensorModel | None = None, jobs: int = 1,
                 scheduler: str | None = None) -> None:
        self.scenario = scenario
        self.model = model or SensorModel.for_scenario(scenario)
        self.jobs = jobs  # processes for sampled Pbar (results do not depend on it)
        self.scheduler = scheduler  # or the Dask cluster at this address (docs/cluster.md)

    def lanes(self, vehicle: str) -> LanesModel:
        return LanesModel.for_mission(self.scenario, self.scenario.mission(vehicle))

    def characterization_gain(self, env_belief: np.ndarray, exact: bool = False,
                              seed: int | None = None) -> np.ndarray:
        """``G_i`` on ``env_belief``: exact ``Pbar`` if asked or ``characterization_trials = 0``.

        In flight ``env_belief`` is ``P(.|Y)``; ``Pbar`` still plans a fresh search mission
        (docs/replanning.md §Values)."""
        s = self.scenario
        search = self.lanes("search")
        values = search_values(self.model, env_belief, search.max_visits).reshape(s.rows, s.cols, -1)
        p_y, post = measurement_predictive(env_belief, s.env_sensor)
        if exact or s.characterization_trials == 0:
            pbar = measured_probability_exact(search, values, p_y, post, self.model.v_table)
        else:
            rng = np.random.default_rng(s.seed if seed is None else seed)
            pbar = measured_probability_sampled(search, values, p_y, post, self.model.v_table,
                                                s.characterization_trials, rng, jobs=self.jobs,
                                                scheduler=self.scheduler)
        return characterization_gain(p_y, self.model.uncertainty_reduction(env_belief), pbar, s.unsearched_weight)

    def cell_values(self, vehicle: str, method: str, env_belief: np.ndarray, exact: bool = False,
                    seed: int | None = None, evidence: CellEvidence | None = None,
                    max_visits: int | None = None) -> np.ndarray:
        """The per-cell value table ``g[i, k]`` that ``vehicle``/``method`` maximises; with
        ``evidence``, conditioned on it (``k`` = further visits, ``env_belief`` = the prior it updates)."""
        if method not in METHODS_OF.get(vehicle, ()):
            raise MethodError(f"method {method!r} is not defined for the {vehicle!r} vehicle "
                              f"(choose from {', '.join(METHODS_OF.get(vehicle, METHODS))})")
        if max_visits is None:  # (a fleet passes its vehicles' largest)
            max_visits = self.lanes(vehicle).max_visits  # the cap the optimiser uses
        if method == "no-env":
            return search_values(self.model, self.scenario.env_prior, max_visits,
                                 None if evidence is None else evidence.search_only())
        if method == "calibrated":
            return calibrated_values(self.model, env_belief, max_visits, self.scenario.calibration_weight,
                                     vehicle == "combined", evidence)
        if vehicle == "search":
            return search_values(self.model, env_belief, max_visits, evidence)
        if vehicle == "combined":
            if method == "entropy":
                return combined_entropy_values(self.model, env_belief, max_visits, self.scenario.entropy_beta,
                                               evidence)
            return combined_values(self.model, env_belief, max_visits, evidence)
        belief = env_belief if evidence is None else evidence.environment_belief_on(env_belief)
        if method == "entropy":
            return once_values(self.model.environment_entropy_gain(belief), max_visits)
        return once_values(self.characterization_gain(belief, exact, seed), max_visits)

    def plan(self, vehicle: str, method: str = "proposed", env_belief: np.ndarray | None = None,
             exact: bool = False, seed: int | None = None, state: LaneState | None = None,
             evidence: CellEvidence | None = None) -> PlanResult:
        """Plan ``vehicle``'s mission with ``method`` on ``env_belief`` (default: the prior);
        ``seed`` seeds the sampled characterization gain (default: the scenario's).

        In flight (docs/replanning.md): ``state`` is where the vehicle is (the plan is the
        continuation from there) and ``evidence`` every measurement so far (the values are
        conditioned on it). A state without ``visits`` takes the vehicle's past visits from
        ``evidence``. The lawnmower is not re-planned: the rest of its path, if ``state`` is on it.
        """
        start = time.perf_counter()
        if vehicle not in METHODS_OF:
            raise MethodError(f"unknown vehicle {vehicle!r} (choose from {', '.join(VEHICLES)})")
        belief = self.scenario.env_prior if env_belief is None else np.asarray(env_belief, dtype=float)
        lanes = self.lanes(vehicle)
        if state is not None:
            if state.visits is None and evidence is not None:
                state = replace(state, visits=past_visits(evidence, vehicle, lanes))
            lanes = lanes.continuation(state)
        shape = (self.scenario.rows, self.scenario.cols, lanes.max_visits + 1)
        if method == "lawnmower":
            plan = lawnmower_plan(lanes) if state is None else lawnmower_rest(self.lanes(vehicle), lanes, state)
            values = self.cell_values(vehicle, "proposed", belief, exact, seed, evidence).reshape(shape)
            objective, optimal = plan_value(lanes, values, plan), False
        else:
            values = self.cell_values(vehicle, method, belief, exact, seed, evidence).reshape(shape)
            solution = lanes.optimise(values)
            plan, objective, optimal = solution.plan, solution.value, solution.optimal
        return PlanResult(vehicle, method, lanes, plan, objective, optimal, time.perf_counter() - start)

    def state_on_path(self, result: PlanResult, moves_flown: int,
                      evidence: CellEvidence | None = None) -> LaneState:
        """The vehicle's state after flying the first ``moves_flown`` moves of ``result``'s path.

        ``visits`` = the vehicle's past visits from ``evidence`` when given, else the path's
        state visits plus the cells measured on the flown part."""
        return state_on_path(result.lanes, result.plan, moves_flown,
                             None if evidence is None else past_visits(evidence, result.vehicle, result.lanes))


def load_kernels(characterization: bool = False, area: bool = False, fleet: bool = False) -> None:
    """Run the compiled kernels a planner uses once on a tiny problem, so that a node's first real
    plan does not pay for loading them from numba's cache (a few hundred ms in a fresh process),
    and every later plan runs compiled (kernels.py); ``characterization`` adds those of the
    characterization gains, ``area`` the survey areas' ones, ``fleet`` the fleet split's."""
    if fleet:
        from search_planner.planning.fleet import load_fleet_kernels

        load_fleet_kernels()
    model = LanesModel(2, 2, 0, 0, 3, 1)
    if area:  # runs 0..1 and 1..1: the ladder DP (docs/planning.md "Survey areas: the ladder DP")
        model = replace(model, geometry=LaneGeometry.from_masks(np.array([[True, True], [False, True]]),
                                                                np.zeros((2, 4), bool)))
    values = np.arange(8.0).reshape(2, 2, 2)
    with forced("compiled"):
        optimise_lanes(model, values)
    if characterization:
        row = decompose_rows(model, values)[1]  # (row 1: a run of one cell on the area)
        with forced("compiled"):
            pooled_counts(np.zeros((1, 2, 1, 1), np.int64), np.zeros((1, 2, 2)), row.rest_full, row.rest_partial)
