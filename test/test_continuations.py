"""Continuations from a mid-mission state (docs/replanning.md "Continuations"): the geometry checked
by hand, and the exact optimiser against exhaustive enumeration of every continuation."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from search_planner.model.scenario import load_scenario
from search_planner.planning.exhaustive import best_plan, enumerate_plans
from search_planner.planning.lane_optimizer import optimise_lanes
from search_planner.planning.lanes import EAST, WEST, LanePlan, LanesModel, LaneState, Pass, PlanError

# ---------------------------------------------------------------------------- geometry by hand


def test_in_grid_state_lead_exit_and_pass_from_the_far_side():
    # heading east at (1, 1) of a 3x4 grid: lead (1,2),(1,3), exit (1,4), down the east column to
    # (2,4), then row 2 entered from the east: (2,3),(2,2),(2,1),(2,0)
    model = LanesModel(3, 4, 0, WEST, 100, 2, LaneState(used=10, row=1, col=1, side=EAST))
    plan = LanePlan((Pass(2, 4),), lead=2)
    assert model.positions(plan) == [(1, 2), (1, 3), (1, 4), (2, 4), (2, 3), (2, 2), (2, 1), (2, 0)]
    assert model.measured(plan) == [(1, 2), (1, 3), (2, 3), (2, 2), (2, 1), (2, 0)]
    assert model.cost(plan) == 8
    model.validate(plan)
    assert model.visit_counts(plan)[1].tolist() == [0, 0, 1, 1]  # new visits only


def test_in_grid_state_heading_west_rerunning_its_row_needs_a_uturn():
    # heading west at (0, 2): lead (0,1),(0,0), exit (0,-1); re-running row 0 = U-turn via row 1
    model = LanesModel(2, 3, 0, WEST, 100, 3, LaneState(used=4, row=0, col=2, side=WEST))
    plan = LanePlan((Pass(0, 3),), lead=2)
    assert model.positions(plan) == [(0, 1), (0, 0), (0, -1), (1, -1), (0, -1), (0, 0), (0, 1), (0, 2)]
    assert model.cost(plan) == 2 + 1 + 2 + 3
    # stopping inside the row: just the cells ahead
    assert model.positions(LanePlan((), 1)) == [(0, 1)]
    assert model.cost(LanePlan()) == 0


def test_in_grid_state_on_the_last_cell_of_its_row():
    # heading east at the last cell: nothing ahead; a following pass starts with the exit move
    model = LanesModel(3, 4, 0, WEST, 100, 2, LaneState(used=7, row=0, col=3, side=EAST))
    assert model.cells_left() == 0
    plan = LanePlan((Pass(1, 2),))
    assert model.positions(plan) == [(0, 4), (1, 4), (1, 3), (1, 2)]
    model.validate(plan)


def test_outside_state_uturn_only_after_a_pass_over_that_row():
    after_pass = LanesModel(3, 4, 0, WEST, 100, 2, LaneState(used=5, row=2, side=EAST, last_pass_row=2))
    plan = LanePlan((Pass(2, 4),))
    # U-turn on the last row goes via row 1: (1,4), (2,4), then the row from the east
    assert after_pass.positions(plan) == [(1, 4), (2, 4), (2, 3), (2, 2), (2, 1), (2, 0)]
    assert after_pass.cost(plan) == 6
    arrived = after_pass.continuation(LaneState(used=5, row=2, side=EAST, last_pass_row=1))
    assert arrived.cost(plan) == 4
    assert arrived.cost(LanePlan((Pass(0, 4), Pass(1, 1)))) == 2 + 5 + 1 + 1
    assert arrived.state == LaneState(used=5, row=2, side=EAST, last_pass_row=1)


def test_budget_and_caps_count_the_past():
    visits = np.zeros((3, 4), int)
    visits[1, 0] = 2
    model = LanesModel(3, 4, 0, WEST, 12, 2, LaneState(used=5, row=1, side=WEST, visits=visits))
    assert model.remaining == 7
    with pytest.raises(PlanError, match="budget"):
        model.validate(LanePlan((Pass(0, 4), Pass(1, 2))))  # 1 + 5 + 1 + 2 = 9 > 7
    with pytest.raises(PlanError, match="max_visits"):
        model.validate(LanePlan((Pass(1, 1),)))  # (1, 0) would be visited a third time
    model.validate(LanePlan((Pass(2, 4),)))  # 1 + 4 = 5 moves, cells never visited


def test_bad_leads_and_states_are_plan_errors():
    in_grid = LanesModel(3, 4, 0, WEST, 100, 2, LaneState(used=3, row=0, col=1, side=EAST))
    with pytest.raises(PlanError, match="lead 3"):
        in_grid.validate(LanePlan((), 3))  # only 2 cells ahead
    with pytest.raises(PlanError, match="unfinished"):
        in_grid.validate(LanePlan((Pass(1, 4),), 1))
    with pytest.raises(PlanError, match="lead 1"):
        LanesModel(3, 4, 0, WEST, 100, 2, LaneState(used=3, row=0)).validate(LanePlan((), 1))
    with pytest.raises(PlanError, match="used 101"):
        LanesModel(3, 4, 0, WEST, 100, 2, LaneState(used=101))
    with pytest.raises(PlanError, match="col 4"):
        LanesModel(3, 4, 0, WEST, 100, 2, LaneState(row=0, col=4))
    with pytest.raises(PlanError, match="row 3"):
        LanesModel(3, 4, 0, WEST, 100, 2, LaneState(row=3))
    with pytest.raises(PlanError, match="visits"):
        LanesModel(3, 4, 0, WEST, 100, 2, LaneState(visits=np.full((3, 4), 3)))


def test_waypoints_start_at_the_state():
    scn = load_scenario("small")  # resolution 5, origin (0, 0)
    model = LanesModel(3, 4, 0, WEST, 100, 2, LaneState(used=3, row=1, col=1, side=EAST))
    way = model.waypoints(LanePlan((), 2), scn)
    assert way == pytest.approx([(7.5, 7.5, 0.0), (12.5, 7.5, 0.0), (17.5, 7.5, 0.0)])
    # nothing left to fly: only the state's pose, facing its heading (west)
    west = model.continuation(LaneState(used=3, row=2, col=0, side=WEST))
    assert west.waypoints(LanePlan(), scn) == pytest.approx([(2.5, 12.5, math.pi)])
    outside = model.continuation(LaneState(used=3, row=2, side=EAST, last_pass_row=2))
    way = outside.waypoints(LanePlan((Pass(0, 1),)), scn)
    assert way[0] == pytest.approx((22.5, 12.5, -math.pi / 2))  # (2, 4), first move south


# ---------------------------------------------------------------------------- optimiser vs exhaustive


def _values(rng: np.random.Generator, rows: int, cols: int, visits: int, concave: bool) -> np.ndarray:
    raw = rng.uniform(-3, 3, (rows, cols, visits + 1))
    return np.cumsum(np.abs(raw), axis=-1) if concave else raw


def _check_optimal(model: LanesModel, values: np.ndarray) -> None:
    solution = optimise_lanes(model, values)
    _, best = best_plan(model, values)
    assert solution.optimal
    assert solution.value == pytest.approx(best, abs=1e-9)
    model.validate(solution.plan)
    counts = model.visit_counts(solution.plan)
    assert np.take_along_axis(values, counts[..., None], axis=-1).sum() == pytest.approx(solution.value)


@st.composite
def continuation_problems(draw):
    rows, cols = draw(st.integers(1, 4)), draw(st.integers(1, 4))
    max_visits = draw(st.integers(1, 3))
    budget = draw(st.integers(0, 3 * (cols + 2) + 2))
    used = draw(st.integers(0, budget))
    row = draw(st.integers(0, rows - 1))
    side = draw(st.integers(0, 1))
    visits = np.array(draw(st.lists(st.integers(0, max_visits), min_size=rows * cols,
                                    max_size=rows * cols))).reshape(rows, cols)
    if draw(st.booleans()):
        state = LaneState(used, row, draw(st.integers(0, cols - 1)), side, visits=visits)
    else:
        last = draw(st.sampled_from([None, row, *range(rows)]))
        state = LaneState(used, row, None, side, last, visits)
    model = LanesModel(rows, cols, 0, WEST, budget, max_visits, state)
    seed = draw(st.integers(0, 2**32 - 1))
    return model, _values(np.random.default_rng(seed), rows, cols, max_visits, draw(st.booleans()))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(continuation_problems())
def test_continuation_optimum_equals_exhaustive_enumeration(problem):
    _check_optimal(*problem)


CASES = {
    # name: (rows, cols, max_visits, budget, state)
    "mid-pass east": (3, 4, 2, 30, LaneState(4, 1, 1, EAST)),
    "mid-pass west": (3, 4, 2, 30, LaneState(4, 2, 2, WEST)),
    "last cell of its row": (3, 3, 2, 25, LaneState(4, 0, 2, EAST)),
    "first cell heading west": (4, 3, 2, 25, LaneState(4, 3, 0, WEST)),
    "U-turn at the state": (3, 3, 3, 30, LaneState(8, 1, None, WEST, last_pass_row=1)),
    "U-turn on the last row": (3, 3, 3, 30, LaneState(8, 2, None, EAST, last_pass_row=2)),
    "before any pass": (3, 3, 2, 20, LaneState(2, 2, None, EAST)),
    "one row, in grid": (1, 4, 3, 30, LaneState(2, 0, 1, EAST)),
    "one row, outside after its pass": (1, 3, 3, 30, LaneState(4, 0, None, EAST, last_pass_row=0)),
}


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("seed", range(6))
def test_named_continuations_against_exhaustive(name, seed):
    rows, cols, max_visits, budget, state = CASES[name]
    rng = np.random.default_rng(seed)
    visits = rng.integers(0, max_visits + 1, (rows, cols))
    if seed % 2:  # caps binding: the state's row fully used up but the cell ahead
        visits[state.row] = max_visits
    model = LanesModel(rows, cols, 0, WEST, budget, max_visits, LaneState(
        state.used, state.row, state.col, state.side, state.last_pass_row, visits))
    _check_optimal(model, _values(rng, rows, cols, max_visits, concave=seed < 3))


def test_uturn_at_the_state_is_charged():
    # 2x2, only row 0 is worth anything; at (0, west) right after a pass over row 0
    # with 3 moves left: re-running row 0 costs 2 + 2 = 4 > 3, so only 1 cell after the U-turn
    values = np.zeros((2, 2, 3))
    values[0, :, 1:] = 1.0
    model = LanesModel(2, 2, 0, WEST, 10, 2, LaneState(7, 0, None, WEST, last_pass_row=0))
    solution = optimise_lanes(model, values)
    assert solution.value == pytest.approx(1.0)
    assert solution.plan == LanePlan((Pass(0, 1),))
    assert model.positions(solution.plan) == [(1, -1), (0, -1), (0, 0)]
    fresh = model.continuation(LaneState(7, 0, None, WEST))  # arrived without a pass: no U-turn
    assert optimise_lanes(fresh, values).value == pytest.approx(2.0)


def test_caps_exclude_cells_at_max_visits():
    values = np.tile(np.array([0.0, 1.0, 1.5]), (2, 3, 1))
    visits = np.array([[2, 2, 2], [0, 0, 0]])
    model = LanesModel(2, 3, 0, WEST, 100, 2, LaneState(0, 0, None, WEST, visits=visits))
    solution = optimise_lanes(model, values)
    # row 0 is used up; best = row 1 twice: 1 + 3 (to row 1 and pass) + 1 + 2 (U-turn) + 3
    assert solution.value == pytest.approx(3 * 1.5)
    assert model.visit_counts(solution.plan)[0].tolist() == [0, 0, 0]


def test_no_budget_left_is_the_empty_plan():
    values = np.ones((3, 4, 3))
    for state in (LaneState(20, 1, 2, EAST), LaneState(20, 2, None, WEST, last_pass_row=2)):
        model = LanesModel(3, 4, 0, WEST, 20, 2, state)
        solution = optimise_lanes(model, values)
        assert solution.plan == LanePlan() and model.cost(solution.plan) == 0
        assert solution.value == pytest.approx(values[..., 0].sum())
        assert list(enumerate_plans(model)) == [LanePlan()]


def test_state_at_the_mission_start_equals_the_mission():
    rng = np.random.default_rng(3)
    for rows, cols, start, side, budget in [(4, 3, 2, WEST, 27), (3, 5, 0, EAST, 40), (5, 2, 4, WEST, 17)]:
        values = _values(rng, rows, cols, 2, concave=False)
        mission = LanesModel(rows, cols, start, side, budget, 2)
        same = mission.continuation(LaneState(0, start, None, side))
        assert optimise_lanes(same, values).value == pytest.approx(optimise_lanes(mission, values).value, abs=1e-12)
        assert optimise_lanes(mission, values).value == pytest.approx(best_plan(mission, values)[1], abs=1e-9)
