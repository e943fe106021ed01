"""Every vehicle and method, the row decomposition, Monte Carlo and re-planning on a survey area
(docs/survey-areas.md): optima against enumeration, nothing measured off the runs."""

import dataclasses
import math

import numpy as np
import pytest

from search_planner.evaluation.monte_carlo import MODES, Evaluation
from search_planner.model.lane_geometry import LaneGeometry
from search_planner.model.scenario import load_scenario
from search_planner.planning.base import plan_value
from search_planner.planning.exhaustive import best_plan
from search_planner.planning.flight_state import replan_point, state_on_path
from search_planner.planning.lane_optimizer import decompose_rows, optimise_lanes
from search_planner.planning.lanes import LanePlan, LanesModel, Pass
from search_planner.planning.planner import METHODS_OF, Planner
from test.test_survey_lanes import random_ladder


def small_area(end: tuple[int, int] | None = (2, 4)):
    """``small`` (3 x 4) on runs 1..3, 0..3, 0..2 ((2, 3) outside the area), the combined and search
    missions recovered at ``end``."""
    base = load_scenario("small")
    survey = np.ones((3, 4), bool)
    survey[0, 0] = survey[2, 3] = False
    geometry = LaneGeometry.from_masks(survey, np.zeros((3, 6), bool))
    missions = {name: dataclasses.replace(m, end=end if name != "characterization" else None)
                for name, m in base.missions.items()}
    return dataclasses.replace(base, lanes=geometry, missions=missions, rotation=30.0, characterization_trials=0)


@pytest.mark.parametrize("vehicle", ["search", "characterization", "combined"])
def test_every_method_on_an_area(vehicle):
    scenario = small_area()
    planner = Planner(scenario)
    off = ~scenario.geometry.survey
    for method in METHODS_OF[vehicle]:
        result = planner.plan(vehicle, method)
        lanes = result.lanes
        assert not result.visit_counts()[off].any(), method  # cells off the runs are never measured
        lanes.validate(result.plan)
        if lanes.end is not None:
            assert result.positions[-1] == lanes.end
        if method == "lawnmower":
            continue
        values = planner.cell_values(vehicle, method, scenario.env_prior).reshape(3, 4, -1)
        _, best = best_plan(lanes, values)
        assert result.objective == pytest.approx(best, abs=1e-9), method
        assert result.optimal


def test_lawnmower_rows_and_moves_on_the_area():
    scenario = small_area(end=None)
    result = Planner(scenario).plan("combined", "lawnmower")
    # rows 0, 1, 2 then again while max_visits = 2 allows, budget 14: row 0 (3 cells + exit), east
    # step 0 -> 1 (1), row 1 west (4 + exit), west step 1 -> 2 (1), row 2: 3 cells, = 4 + 1 + 5 + 1 + 3 = 14
    assert result.plan == LanePlan((Pass(0, 3), Pass(1, 4), Pass(2, 3)))
    assert result.cost == 14


def _decomposition_case(rng: np.random.Generator):
    """A random area with two rows with a run, a start, a budget and maybe a reachable recovery cell
    (None when the drawn recovery cell does not fit)."""
    geometry = random_ladder(rng, (2, 5), (2, 5), 0.1)
    first, last = geometry.run_rows
    end = (int(rng.integers(first, last + 1)), -1) if rng.random() < 0.5 else None
    if end is not None and (geometry.is_blocked(*end) or (geometry.recovery_distance(end)[
            geometry.survey.nonzero()[0], geometry.survey.nonzero()[1] + 1] < 0).any()):
        return None
    max_visits = int(rng.integers(1, 3))
    lanes = LanesModel(geometry.rows, geometry.cols, int(rng.integers(first, last + 1)), int(rng.integers(0, 2)),
                       int(rng.integers(3, 14)), max_visits, None, geometry, end)
    return lanes, np.cumsum(rng.random((geometry.rows, geometry.cols, max_visits + 1)), axis=-1)


def test_row_decomposition_on_areas_against_the_optimiser():
    rng = np.random.default_rng(21)
    cases = [case for case in (_decomposition_case(rng) for _ in range(16)) if case is not None]
    assert len(cases) >= 8
    for lanes, values in cases:
        geometry = lanes.area
        for dec in decompose_rows(lanes, values):
            row_values = np.cumsum(rng.random((2, lanes.cols, lanes.max_visits + 1)), axis=-1)
            got, measured = dec.best(row_values)
            for b in range(2):
                changed = values.copy()
                changed[dec.row] = row_values[b]
                solution = optimise_lanes(lanes, changed)
                assert got[b] == pytest.approx(solution.value, abs=1e-9)
                assert not measured[b][~geometry.survey[dec.row]].any()


@pytest.mark.parametrize("mode", list(MODES))
@pytest.mark.parametrize("replan", ["never", "pass"])
def test_evaluation_on_an_area(mode, replan):
    scenario = small_area()
    evaluation = Evaluation(scenario, mode, replan=replan)
    off = ~scenario.geometry.survey.ravel()
    for counts in evaluation.counts.values():
        assert not counts[off].any()
    result = evaluation.run(20, seed=3)
    for method in MODES[mode]:
        assert np.isfinite(result.error[method]).all() and np.isfinite(result.performance[method]).all()


def test_waypoints_follow_the_rotation():
    scenario = dataclasses.replace(small_area(end=None), rotation=90.0)
    lanes = Planner(scenario).lanes("search")
    plan = LanePlan((Pass(0, 3), Pass(1, 1)))
    points = lanes.waypoints(plan, scenario)
    cells = [lanes.start_cell(), *lanes.positions(plan)]
    assert [p[:2] for p in points] == [scenario.cell_centre(r, c) for r, c in cells]
    # rotated 90 degrees: along the columns (east in the grid) is north in the map, yaw pi/2; the
    # exit-and-step to row 1 on the east side is +y in the grid: west in the map, yaw pi
    assert points[1][2] == pytest.approx(math.pi / 2)
    assert cells[5] == (1, 4) and points[5][2] == pytest.approx(math.pi)
    assert cells[6] == (1, 3) and points[6][2] == pytest.approx(-math.pi / 2)  # the pass back, south


def test_a_plan_value_is_what_the_optimiser_reports():
    scenario = small_area()
    planner = Planner(scenario)
    result = planner.plan("search", "proposed")
    values = planner.cell_values("search", "proposed", scenario.env_prior).reshape(3, 4, -1)
    assert plan_value(result.lanes, values, result.plan) == pytest.approx(result.objective)


def test_a_re_plan_starts_at_the_last_state_passed():
    # (0, 3) blocked: the east step 0 -> 1 from (0, 2) is re-routed across to (1, 2) and along row 1
    # over (1, 3) to its edge (1, 4). The moves into (1, 2) and (1, 3) end mid-step (neither is an
    # edge cell), so a re-plan there starts at the exit (0, 2), the last state the vehicle passed
    survey = np.array([[True, True, False, False], [True, True, True, True]])
    blocked = np.zeros((2, 6), bool)
    blocked[0, 4] = True
    geometry = LaneGeometry.from_masks(survey, blocked)
    lanes = LanesModel(2, 4, 0, 0, 12, 2, None, geometry)
    plan = LanePlan((Pass(0, 2), Pass(1, 4)))
    assert lanes.positions(plan)[:6] == [(0, 0), (0, 1), (0, 2), (1, 2), (1, 3), (1, 4)]
    assert [replan_point(lanes, plan, m) for m in range(7)] == [0, 1, 2, 3, 3, 3, 6]
    with pytest.raises(ValueError, match="edge move"):
        state_on_path(lanes, plan, 4)


def test_figure_visit_counts_of_a_flown_area_path():
    # the re-routed step of test_a_re_plan_starts_at_the_last_state_passed crosses (1, 2), (1, 3)
    # without measuring them: the figure counts the passes' cells only
    from search_planner.evaluation.figures import visit_counts

    survey = np.array([[True, True, False, False], [True, True, True, True]])
    blocked = np.zeros((2, 6), bool)
    blocked[0, 4] = True
    scenario = dataclasses.replace(load_scenario("small"), rows=2, lanes=LaneGeometry.from_masks(survey, blocked))
    lanes = LanesModel(2, 4, 0, 0, 12, 2, None, scenario.lanes)
    plan = LanePlan((Pass(0, 2), Pass(1, 4)))
    counts = visit_counts(scenario, [lanes.start_cell(), *lanes.positions(plan)])
    assert counts.tolist() == [[1, 1, 0, 0], [1, 1, 1, 1]]


@pytest.mark.parametrize("vehicle", ["search", "combined", "characterization"])
def test_interpreted_and_compiled_ladder_plans_are_identical(vehicle):
    from search_planner.planning import kernels

    scenario = small_area()
    with kernels.forced("python"):
        interpreted = Planner(scenario).plan(vehicle, "proposed")
    with kernels.forced("compiled"):
        compiled = Planner(scenario).plan(vehicle, "proposed")
    assert interpreted.plan == compiled.plan and interpreted.objective == compiled.objective
