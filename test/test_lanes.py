"""The lanes motion model of docs/planning.md §Motion, checked by hand."""

import math

import numpy as np
import pytest

from search_planner.model.scenario import load_scenario
from search_planner.planning.lanes import EAST, WEST, LanePlan, LanesModel, Pass, PlanError


def full(*rows, cols=10):
    return LanePlan(tuple(Pass(r, cols) for r in rows))


def test_spec_cost_example():
    # cols = 10, rows 0..4 from (0, west): 11+1+11+1+11+1+11+1+10 = 58
    model = LanesModel(10, 10, 0, WEST, 60, 3)
    assert model.cost(full(0, 1, 2, 3, 4)) == 11 + 1 + 11 + 1 + 11 + 1 + 11 + 1 + 10 == 58


def test_positions_by_hand():
    model = LanesModel(3, 2, 1, WEST, 100, 3)
    plan = LanePlan((Pass(0, 2), Pass(2, 2), Pass(2, 1)))
    # start (1,-1): 1 move down to (0,-1); pass row 0 west->east; exit (0,2);
    # 2 moves up to (2,2); pass row 2 east->west; exit (2,-1); U-turn on the last row: (1,-1), (2,-1);
    # partial pass of 1 cell from the west: (2,0).
    assert model.positions(plan) == [
        (0, -1), (0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0), (2, -1), (1, -1), (2, -1), (2, 0)]
    assert model.measured(plan) == [(0, 0), (0, 1), (2, 1), (2, 0), (2, 0)]
    assert model.cost(plan) == 12
    np.testing.assert_array_equal(model.visit_counts(plan), [[1, 1], [0, 0], [2, 1]])


def test_uturn_goes_down_except_on_last_row_and_in_place_on_one_row():
    model = LanesModel(3, 2, 0, EAST, 100, 3)
    assert model.positions(full(0, 0, cols=2)) == [(0, 1), (0, 0), (0, -1), (1, -1), (0, -1), (0, 0), (0, 1)]
    one_row = LanesModel(1, 2, 0, WEST, 100, 3)
    assert one_row.positions(full(0, 0, cols=2)) == [(0, 0), (0, 1), (0, 2), (0, 2), (0, 2), (0, 1), (0, 0)]
    # full pass (2) + exit (1) + U-turn (2) + full pass (2), no trailing exit
    assert one_row.cost(full(0, 0, cols=2)) == 7


def test_first_transit_may_be_zero_and_partial_last_pass():
    model = LanesModel(4, 5, 2, WEST, 100, 3)
    assert model.cost(LanePlan((Pass(2, 3),))) == 3
    assert model.cost(LanePlan((Pass(0, 5), Pass(3, 2)))) == 2 + 5 + 1 + 3 + 2


def test_validate_rejects_infeasible_plans():
    model = LanesModel(3, 4, 0, WEST, 9, 1)
    with pytest.raises(PlanError, match="budget"):  # 4 + 1 exit + 1 move + 4 = 10 > 9
        model.validate(full(0, 1, cols=4))
    with pytest.raises(PlanError, match="only the last pass may be partial"):
        LanesModel(3, 4, 0, WEST, 100, 3).validate(LanePlan((Pass(0, 2), Pass(1, 4))))
    with pytest.raises(PlanError, match="max_visits"):
        LanesModel(3, 4, 0, WEST, 100, 1).validate(full(1, 1, cols=4))
    with pytest.raises(PlanError, match="row 5"):
        model.validate(LanePlan((Pass(5, 4),)))


def test_waypoints_and_headings():
    scn = load_scenario("small")  # resolution 5, origin (0, 0)
    model = LanesModel(3, 4, 0, WEST, 100, 2)
    way = model.waypoints(LanePlan((Pass(1, 4),)), scn)
    # start (0,-1) at x = -2.5, y = 2.5; first move north along the outside column: yaw +pi/2
    assert way[0] == pytest.approx((-2.5, 2.5, math.pi / 2))
    assert way[1] == pytest.approx((-2.5, 7.5, math.pi / 2))
    assert way[2] == pytest.approx((2.5, 7.5, 0.0))
    way = LanesModel(3, 4, 2, EAST, 100, 2).waypoints(LanePlan((Pass(2, 2),)), scn)
    assert [w[2] for w in way] == pytest.approx([math.pi, math.pi, math.pi])
    assert way[0][:2] == pytest.approx((22.5, 12.5))
