"""The exact lane optimiser against exhaustive enumeration, and the plans of every vehicle/method."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from search_planner.model.scenario import load_scenario, parse_scenario
from search_planner.planning.exhaustive import best_plan, enumerate_plans
from search_planner.planning.lane_optimizer import decompose_rows, optimise_lanes
from search_planner.planning.lanes import LanePlan, LanesModel, Pass, PlanError
from search_planner.planning.lawnmower import lawnmower_plan
from search_planner.planning.planner import METHODS_OF, Planner


@st.composite
def lane_problems(draw, min_rows=1):
    rows = draw(st.integers(min_rows, 4))
    cols = draw(st.integers(1, 4))
    visits = draw(st.integers(1, 3))
    budget = draw(st.integers(1, 3 * (cols + 2) + 2))
    model = LanesModel(rows, cols, draw(st.integers(0, rows - 1)), draw(st.integers(0, 1)), budget, visits)
    raw = np.array(draw(st.lists(st.floats(-3, 3), min_size=rows * cols * (visits + 1),
                                 max_size=rows * cols * (visits + 1)))).reshape(rows, cols, visits + 1)
    concave = draw(st.booleans())
    values = np.cumsum(np.abs(raw), axis=-1) if concave else raw  # non-concave, non-monotone too
    return model, values


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lane_problems())
def test_optimum_equals_exhaustive_enumeration(problem):
    model, values = problem
    solution = optimise_lanes(model, values)
    _, best = best_plan(model, values)
    assert solution.optimal
    assert solution.value == pytest.approx(best, abs=1e-9)
    model.validate(solution.plan)  # within budget and max_visits
    counts = model.visit_counts(solution.plan)
    assert np.take_along_axis(values, counts[..., None], axis=-1).sum() == pytest.approx(solution.value)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lane_problems(min_rows=2), st.data())
def test_row_decomposition_equals_full_optimum(problem, data):
    model, values = problem
    row = data.draw(st.integers(0, model.rows - 1))
    decomposition = decompose_rows(model, values)[row]
    assert decomposition.row == row
    replacement = np.array(data.draw(st.lists(st.floats(-3, 3), min_size=values[row].size,
                                              max_size=values[row].size))).reshape(1, *values[row].shape)
    best, _ = decomposition.best(replacement)
    changed = values.copy()
    changed[row] = replacement[0]
    assert best[0] == pytest.approx(best_plan(model, changed)[1], abs=1e-9)


def test_enumeration_covers_revisits_uturns_and_partials():
    model = LanesModel(2, 2, 0, 0, 9, 2)
    plans = set(enumerate_plans(model))
    assert LanePlan((Pass(0, 2), Pass(0, 2))) in plans  # U-turn revisit: 3 + 2 + 2 = 7
    assert LanePlan((Pass(1, 2), Pass(0, 1))) in plans  # 1 + 3 + 1 + 1 = 6
    assert LanePlan((Pass(0, 2), Pass(0, 2), Pass(1, 1))) not in plans  # 3 + 2 + 3 + 1 + 1 = 10 > 9


def test_budget_too_small_is_a_clear_error():
    with pytest.raises(PlanError, match="budget 0 is too small"):
        optimise_lanes(LanesModel(2, 2, 0, 0, 0, 1), np.zeros((2, 2, 2)))


def test_lawnmower_order_exactly():
    # start row 2 of 4, cols 3, max_visits 2: rows 2, 3, then 1, 0, then again 2, 3, 1, 0
    model = LanesModel(4, 3, 2, 0, 27, 2)
    # costs: row2 4, (exit counted) move 1 -> row3 4, move 2 -> row1 4, move 1 -> row0 4, move 2 -> row2 ...
    # 3+1 | +1+3+1 | +2+3+1 | +1+3+1 | +2 = 22 reaching row 2 again; a full pass (3) would end at 25 <= 27:
    # then exit 1 + move 1 = 27 leaves no cell for row 3.
    assert lawnmower_plan(model).passes == (Pass(2, 3), Pass(3, 3), Pass(1, 3), Pass(0, 3), Pass(2, 3))
    model = LanesModel(4, 3, 2, 0, 28, 2)
    assert lawnmower_plan(model).passes[-1] == Pass(3, 1)
    paper = load_scenario("paper")
    result = Planner(paper).plan("combined", "lawnmower")
    assert result.plan.passes == tuple(Pass(r, 10) for r in range(5)) and result.cost == 58
    assert not result.optimal


def _scenario(draw):
    rows, cols = draw(st.integers(2, 3)), draw(st.integers(2, 3))
    prob = st.floats(0.05, 0.95)
    priors = {}
    for i in range(rows * cols):
        p = draw(prob)
        priors[f"R{i}"] = [p, 1 - p]
    budget = st.integers(1, 2 * (cols + 2) + 1)
    return {
        "grid": {"rows": rows, "cols": cols},
        "objects": {"max_count": draw(st.integers(1, 2))},
        "environments": [{"detection": draw(st.floats(0.3, 1.0)), "false_alarm": draw(st.floats(0.0, 0.6))}
                         for _ in range(2)],
        "environment_sensor": {"accuracy": [draw(st.floats(0.6, 0.99)), draw(st.floats(0.6, 0.99))]},
        "regions": priors,
        "layout": [" ".join(f"R{r * cols + c}" for c in range(cols)) for r in range(rows)],
        "missions": {v: {"budget": draw(budget), "start": {"row": draw(st.integers(0, rows - 1)),
                                                          "side": draw(st.sampled_from(["west", "east"]))},
                         "max_visits": draw(st.integers(1, 2))} for v in ("search", "characterization", "combined")},
        "characterization_trials": 0,
    }


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_every_vehicle_and_method_is_the_exhaustive_optimum(data):
    scenario = parse_scenario(_scenario(data.draw))
    planner = Planner(scenario)
    for vehicle, methods in METHODS_OF.items():
        for method in methods:
            if method == "lawnmower":
                continue
            result = planner.plan(vehicle, method)
            lanes = planner.lanes(vehicle)
            values = planner.cell_values(vehicle, method, scenario.env_prior).reshape(
                scenario.rows, scenario.cols, lanes.max_visits + 1)
            assert result.optimal
            assert result.objective == pytest.approx(best_plan(lanes, values)[1], abs=1e-9), (vehicle, method)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lane_problems(min_rows=2), st.booleans(), st.booleans())
def test_checkpointed_and_threaded_dp_find_the_same_optimum(problem, checkpoints, threads):
    """With no room for the per-row history the optimiser recomputes blocks from checkpoints; with
    threads the partial modes run on two threads and the blocks two at a time (large grids do both)."""
    import search_planner.planning.lane_optimizer as lane_optimizer

    model, values = problem
    saved = lane_optimizer.HISTORY_LIMIT_BYTES, lane_optimizer.THREADED_ROW_WORK
    lane_optimizer.HISTORY_LIMIT_BYTES = 0 if checkpoints else saved[0]
    lane_optimizer.THREADED_ROW_WORK = 0 if threads else saved[1]
    try:
        solution = optimise_lanes(model, values)
        decomposition = decompose_rows(model, values)
    finally:
        lane_optimizer.HISTORY_LIMIT_BYTES, lane_optimizer.THREADED_ROW_WORK = saved
    assert solution.value == pytest.approx(best_plan(model, values)[1], abs=1e-9)
    model.validate(solution.plan)
    for row, part in enumerate(decomposition):  # the row's own values back in: the optimum again
        assert part.best(values[row][None])[0][0] == pytest.approx(solution.value, abs=1e-9)


def test_partial_convolution_against_a_direct_loop():
    from search_planner.planning.maxplus import _convolve

    rng = np.random.default_rng(0)
    for size, p_max in ((17, 6), (5, 9), (40, 40)):
        row = rng.normal(size=size)
        row[: size // 3] = -np.inf
        gain = np.concatenate([[0.0], rng.normal(size=p_max)])
        out = np.empty(size)
        _convolve(row, gain, p_max, out)
        for c in range(size):
            best = max((row[c - p] + gain[p] for p in range(1, p_max + 1) if c - p >= 0), default=-np.inf)
            assert out[c] == best


def test_near_ties_of_1e9_are_told_apart():
    """Two plans 1e-9 apart (found by hypothesis; 4bc3659 returned the worse one or failed to
    back-track): the optimiser must return the better one exactly."""
    model = LanesModel(2, 4, 1, 0, 14, 3)
    first = np.zeros((2, 4, 4))
    first[0, 0, 1], first[0, 0, 2], first[0, 3, 1], first[1, 3, 2] = 1e-9, 1.0, 1.0, 2.0
    second = np.zeros((2, 4, 4))
    second[0, 0, 1], second[0, 0, 2], second[1, 1, 2], second[1, 3, 1] = 1e-9, 1.0, 1.0, 1.0
    for values in (first, second):
        best = best_plan(model, values)[1]
        assert best == 2.0 + 1e-9
        assert optimise_lanes(model, values).value == best
