"""Planner.plan(state=, evidence=) and the state on a path (docs/replanning.md)."""

import numpy as np
import pytest

from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import load_scenario
from search_planner.planning.base import plan_value
from search_planner.planning.exhaustive import best_plan
from search_planner.planning.lanes import EAST, WEST, LanePlan, LaneState, Pass, PlanError
from search_planner.planning.planner import Planner


@pytest.fixture(scope="module")
def small():
    s = load_scenario("small")
    return s, Planner(s)


def _evidence(s, zs=(), ys=()):
    ev = CellEvidence.empty(s)
    for cell, z in zs:
        ev.add_search(s, np.array([cell]), np.array([z]))
    for cell, y in ys:
        ev.add_environment(s, np.array([cell]), np.array([y]))
    return ev


def test_no_state_no_evidence_is_todays_plan(small):
    s, planner = small
    for vehicle, method in [("search", "proposed"), ("combined", "proposed"), ("combined", "entropy"),
                            ("combined", "lawnmower"), ("characterization", "entropy")]:
        a = planner.plan(vehicle, method, exact=True)
        b = planner.plan(vehicle, method, exact=True, evidence=CellEvidence.empty(s))
        assert (a.plan, a.objective) == (b.plan, b.objective)


STATES = [
    LaneState(used=3, row=0, col=2, side=EAST),   # mid-pass on row 0 heading east (cost 3 = 3 cells)
    LaneState(used=5, row=0, col=None, side=EAST, last_pass_row=0),   # just exited row 0
    LaneState(used=6, row=1, col=None, side=EAST, last_pass_row=0),   # one move down the east column
    LaneState(used=13, row=1, col=1, side=WEST),  # near the end of the budget, heading west
]


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("vehicle,method", [("search", "proposed"), ("combined", "proposed"),
                                            ("combined", "entropy"), ("combined", "no-env")])
def test_continuation_is_the_exhaustive_optimum(small, state, vehicle, method):
    s, planner = small
    # measurements consistent with a path along row 0 so far, plus one y on row 1
    zs = [(0, 1), (1, 0), (2, 0)]
    ys = [(0, 1), (1, 0), (2, 1), (5, 0)] if vehicle == "combined" else []
    ev = _evidence(s, zs, ys)
    result = planner.plan(vehicle, method, state=state, evidence=ev)
    values = planner.cell_values(vehicle, method, s.env_prior, evidence=ev).reshape(s.rows, s.cols, -1)
    _, best = best_plan(result.lanes, values)
    assert result.optimal
    assert result.objective == pytest.approx(best, abs=1e-9)
    result.lanes.validate(result.plan)
    assert result.lanes.past_visits().ravel().tolist() == ev.search_visits.tolist()
    assert result.cost <= s.mission(vehicle).budget - state.used


def test_caps_count_past_visits(small):
    # every cell of row 0 already searched max_visits = 2 times: no continuation may measure it
    s, planner = small
    ev = _evidence(s, [(c, 0) for c in range(4)] * 2)
    result = planner.plan("search", state=LaneState(used=2, row=0, side=WEST, last_pass_row=None), evidence=ev)
    assert result.visit_counts()[0].tolist() == [0, 0, 0, 0]
    assert result.cost > 0


def test_state_on_path_by_hand():
    # paper (10x10), passes over rows 0 and 1: (0,0)..(0,9) [10 moves], exit (0,10) [11],
    # down the east column (1,10) [12], then row 1 westwards (1,9) [13] ...
    s = load_scenario("paper")
    planner = Planner(s)
    lanes = planner.lanes("search")
    result = planner.plan("search")
    result = type(result)("search", "proposed", lanes, LanePlan((Pass(0, 10), Pass(1, 10))), 0.0, False, 0.0)
    at = planner.state_on_path(result, 5)
    assert (at.used, at.row, at.col, at.side) == (5, 0, 4, EAST)
    assert at.visits[0].tolist() == [1] * 5 + [0] * 5
    at = planner.state_on_path(result, 11)
    assert (at.used, at.row, at.col, at.side, at.last_pass_row) == (11, 0, None, EAST, 0)
    at = planner.state_on_path(result, 12)
    assert (at.row, at.col, at.side, at.last_pass_row) == (1, None, EAST, 0)
    at = planner.state_on_path(result, 13)
    assert (at.row, at.col, at.side) == (1, 9, WEST)
    at = planner.state_on_path(result, 0)
    assert (at.used, at.row, at.col, at.side, at.last_pass_row) == (0, 0, None, WEST, None)
    with pytest.raises(PlanError):
        planner.state_on_path(result, 23)  # the path has 10 + 1 + 1 + 10 = 22 moves
    # re-planning from a state on the path: positions continue where the path was
    again = planner.plan("search", state=planner.state_on_path(result, 13))
    assert again.lanes.waypoints(again.plan, s)[0][:2] == s.cell_centre(1, 9)


@pytest.mark.parametrize("moves", [0, 1, 4, 5, 6, 9, 14])
def test_lawnmower_rest_of_its_path(small, moves):
    s, planner = small
    full = planner.plan("combined", "lawnmower")
    positions = full.positions  # small: rows 0, 1, 2 west->east->west..., budget 14
    state = planner.state_on_path(full, moves)
    rest = planner.plan("combined", "lawnmower", state=state)
    assert rest.positions == positions[moves:]
    assert not rest.optimal


def test_lawnmower_state_off_its_path_is_refused(small):
    s, planner = small
    # after 6 moves the lawnmower is on the east outside cell of row 1 (row 0: 4 cells + exit + 1 down)
    with pytest.raises(PlanError, match="not on the lawnmower path"):
        planner.plan("combined", "lawnmower", state=LaneState(used=6, row=2, side=EAST, last_pass_row=0))
    with pytest.raises(PlanError, match="not on the lawnmower path"):
        planner.plan("combined", "lawnmower", state=LaneState(used=2, row=0, col=1, side=WEST))
    with pytest.raises(PlanError):
        planner.plan("combined", "lawnmower", state=LaneState(used=14, row=0, col=1, side=EAST))


def test_objective_of_continuation_counts_all_cells(small):
    # docs/replanning.md: search/combined objective = sum over ALL cells of g_i(k_i), k_i further visits
    s, planner = small
    ev = _evidence(s, [(0, 2)])
    result = planner.plan("search", state=LaneState(used=1, row=0, col=0, side=EAST), evidence=ev)
    values = planner.cell_values("search", "proposed", s.env_prior, evidence=ev).reshape(s.rows, s.cols, -1)
    assert result.objective == pytest.approx(plan_value(result.lanes, values, result.plan), abs=1e-12)
    counts = result.visit_counts()
    assert result.objective == pytest.approx(sum(values[r, c, counts[r, c]] for r in range(3) for c in range(4)))
