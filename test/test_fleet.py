"""The fleet planner (docs/fleets.md) against exhaustive enumeration of every choice of bands, of
which vehicle flies which band, and of every path within the bands."""

import itertools

import numpy as np
import pytest

from search_planner.model.lane_geometry import LaneGeometry
from search_planner.planning import kernels
from search_planner.planning.exhaustive import enumerate_plans
from search_planner.planning.fleet import (
    _BandGains,
    _split,
    _unavoidable_moves,
    band_model,
    fleet_value,
    optimise_fleet,
)
from search_planner.planning.lanes import EAST, WEST, LanePlan, LanesModel, Pass
from test.test_survey_lanes import area, random_area


def _plan_gains(lanes: LanesModel, values: np.ndarray) -> list[tuple[tuple[int, int] | None, float]]:
    """(rows the plan passes over, first to last; value added over the unmeasured area) of every
    feasible path of the vehicle on the whole area."""
    own = values[..., : lanes.max_visits + 1]
    out = []
    for plan in enumerate_plans(lanes):
        counts = lanes.visit_counts(plan)
        gain = float((np.take_along_axis(own, counts[..., None], axis=-1)[..., 0] - own[..., 0]).sum())
        rows = [p.row for p in plan.passes]
        out.append(((min(rows), max(rows)) if rows else None, gain))
    return out


def exhaustive_fleet(missions: list[LanesModel], values: np.ndarray) -> float:
    """The best fleet objective over every assignment of disjoint bands (or none) to the vehicles
    and every path of each vehicle that passes only over its band's rows."""
    first, last = missions[0].area.run_rows
    bands = [None] + [(s, e) for s in range(first, last + 1) for e in range(s, last + 1)]
    per_vehicle = [_plan_gains(lanes, values) for lanes in missions]

    def best_in(v: int, band) -> float:
        inside = [g for rows, g in per_vehicle[v]
                  if rows is None or (band is not None and band[0] <= rows[0] and rows[1] <= band[1])]
        return max(inside)

    best = -np.inf
    for choice in itertools.product(bands, repeat=len(missions)):
        used = [b for b in choice if b is not None]
        if any(a[1] >= b[0] and b[1] >= a[0] for a, b in itertools.combinations(used, 2)):
            continue  # bands overlap
        best = max(best, sum(best_in(v, b) for v, b in enumerate(choice)))
    return float(values[..., 0].sum()) + best


def _vehicle(geometry, start_row, side, budget, max_visits, end=None) -> LanesModel:
    return LanesModel(geometry.rows, geometry.cols, start_row, side, budget, max_visits, None, geometry, end)


def _random_fleet(rng: np.random.Generator, with_end: bool, rectangle: bool = False):
    rows, cols = int(rng.integers(2, 5)), int(rng.integers(2, 5))
    geometry = LaneGeometry.full(rows, cols) if rectangle else random_area(rng, rows, cols, 0.1)
    if geometry is None:
        return None
    runs = [r for r in range(rows) if geometry.has_run(r)]
    free = [(r, c) for r in range(rows) for c in range(-1, cols + 1) if not geometry.is_blocked(r, c)]
    max_visits = int(rng.integers(1, 3))
    fleet = []
    for _ in range(int(rng.integers(2, 4))):
        budget = int(rng.integers(1, 12))
        end = free[int(rng.integers(len(free)))] if with_end else None
        if end is not None and (geometry.recovery_distance(end)[~geometry.blocked] < 0).any():
            return None  # some unblocked cell cannot reach the recovery cell
        lanes = _vehicle(geometry, int(rng.choice(runs)), int(rng.integers(0, 2)), budget, min(max_visits, budget),
                         end)
        if lanes.cost(LanePlan()) > budget:
            return None  # the recovery cell lies beyond the budget: no plan at all
        fleet.append(lanes)
    values = np.cumsum(rng.random((rows, cols, max_visits + 1)) - 0.3, axis=-1)  # not concave, may fall
    return fleet, values


def _check(plan, values):
    bands = [v.band for v in plan.vehicles if v.band is not None]
    assert all(a[1] < b[0] or b[1] < a[0] for a, b in itertools.combinations(bands, 2))  # disjoint
    for v in plan.vehicles:
        v.lanes.validate(v.plan)
        measured = v.lanes.measured(v.plan)
        assert all(v.band[0] <= r <= v.band[1] for r, _ in measured) if v.band else measured == []
    assert plan.value == pytest.approx(fleet_value(plan.vehicles, values), abs=1e-9)


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize(("with_end", "rectangle"), [(False, False), (True, False), (False, True), (True, True)])
def test_fleet_matches_enumeration_on_random_areas(seed, with_end, rectangle):
    rng = np.random.default_rng(1000 * seed + 10 * rectangle + with_end)
    checked = 0
    while checked < 6:
        case = _random_fleet(rng, with_end, rectangle)
        if case is None:
            continue
        fleet, values = case
        plan = optimise_fleet([f"v{i}" for i in range(len(fleet))], fleet, values)
        assert plan.optimal
        assert plan.value == pytest.approx(exhaustive_fleet(fleet, values), abs=1e-9)
        _check(plan, values)
        checked += 1


def test_one_vehicle_is_todays_plan():
    rng = np.random.default_rng(7)
    geometry = area([(1, 4), (0, 3), (2, 5), (2, 3)], 6)
    values = np.cumsum(rng.random((4, 6, 3)), axis=-1)
    lanes = _vehicle(geometry, 2, EAST, 23, 2, (0, -1))
    today = lanes.optimise(values)
    plan = optimise_fleet(["solo"], [lanes], values)
    assert plan.vehicles[0].plan == today.plan and plan.value == today.value
    assert plan.vehicles[0].lanes.positions(plan.vehicles[0].plan) == lanes.positions(today.plan)
    rows = [p.row for p in today.plan.passes]
    assert plan.vehicles[0].band == (min(rows), max(rows))
    # the split itself, with a second vehicle whose budget measures nothing, finds the same optimum
    idle = _vehicle(geometry, 0, WEST, 0, 0)
    both = optimise_fleet(["solo", "idle"], [lanes, idle], values)
    assert both.value == pytest.approx(today.value, abs=1e-9)
    spare = both.vehicles[1]
    assert spare.band is None and spare.lanes.positions(spare.plan) == [] and spare.lanes.cost(spare.plan) == 0


def test_a_vehicle_without_a_band_flies_to_its_end():
    # a 2 x 3 rectangle, every cell worth 1 on its first visit. a and b (budget 4) can each fly one
    # full row (3 moves); c (budget 4, start (0, 3), end (1, 3)) cannot: a full row plus the route
    # back is 3 + 4 = 7 moves. Both rows measured (6) needs a and b, so c gets no band and flies
    # straight to its end: 1 move.
    values = np.zeros((2, 3, 2))
    values[..., 1] = 1.0
    full = area([(0, 2), (0, 2)], 3)
    a = _vehicle(full, 0, WEST, 4, 1)
    b = _vehicle(full, 1, WEST, 4, 1)
    c = _vehicle(full, 0, EAST, 4, 1, end=(1, 3))
    plan = optimise_fleet(["a", "b", "c"], [a, b, c], values)
    assert plan.value == 6.0 == exhaustive_fleet([a, b, c], values)
    assert plan.vehicles[2].band is None
    idle = plan.vehicles[2]
    assert idle.lanes.positions(idle.plan) == [(1, 3)] and idle.lanes.cost(idle.plan) == 1
    _check(plan, values)


def test_a_start_outside_the_band():
    # a 4 x 2 rectangle; only rows 2 and 3 are worth anything (2 per cell, once). Both vehicles start
    # at (0, -1). a (budget 9) alone: 2 moves down, row 2 (2 cells, exit), 1 move, row 3 (2 cells) =
    # 8 moves, value 8. b (budget 5) reaches row 3 (3 moves, 2 cells), value 4. Best: 8, and every
    # band that measures anything lies in rows 2..3, away from the starts.
    values = np.zeros((4, 2, 2))
    values[2:, :, 1] = 2.0
    full = area([(0, 1)] * 4, 2)
    a = _vehicle(full, 0, WEST, 9, 1)
    b = _vehicle(full, 0, WEST, 5, 1)
    plan = optimise_fleet(["a", "b"], [a, b], values)
    assert plan.value == 8.0 == exhaustive_fleet([a, b], values)
    _check(plan, values)
    assert any(v.band is not None for v in plan.vehicles)
    assert all(v.band is None or v.band[0] >= 2 for v in plan.vehicles)


def test_band_model_forbids_passes_outside_the_band():
    full = area([(0, 1)] * 3, 2)
    lanes = band_model(_vehicle(full, 0, WEST, 20, 1), (1, 1))
    values = np.ones((3, 2, 2)) * np.arange(2)  # every cell worth 1 once: row 0 would be nearest
    solution = lanes.optimise(values)
    assert {p.row for p in solution.plan.passes} == {1}
    with pytest.raises(ValueError):
        lanes.validate(LanePlan((Pass(0, 2),)))


@pytest.mark.parametrize("how", ["python", "compiled"])
@pytest.mark.parametrize("seed", range(10))
def test_reach_and_upper_bounds_hold_for_every_path(seed, how):
    # the branch and bound is exact only if every path whose passes span rows s..e (first to last)
    # has s..e within the budget's reach and is worth at most upper[s, e]: check every path, with the
    # bounds' kernel interpreted and compiled
    rng = np.random.default_rng(50 + seed)
    checked = 0
    while checked < 4:
        case = _random_fleet(rng, with_end=bool(seed % 2), rectangle=seed % 3 == 0)
        if case is None:
            continue
        fleet, values = case
        first, last = fleet[0].area.run_rows
        for lanes in fleet:
            with kernels.forced(how):
                gains = _BandGains(lanes, values, first, last)
            for rows, gain in _plan_gains(lanes, values):
                if rows is None:
                    continue
                s, e = rows[0] - first, rows[1] - first
                assert e <= gains.reach[s]
                assert gain <= gains.upper[s, e] + 1e-9
        checked += 1


def test_bounds_interpreted_and_compiled_are_identical():
    rng = np.random.default_rng(11)
    values = np.cumsum(rng.random((7, 5, 3)) - 0.3, axis=-1)
    for end in (None, (2, 5), (6, -1)):
        lanes = _vehicle(LaneGeometry.full(7, 5), 3, EAST, 21, 2, end)
        with kernels.forced("python"):
            interpreted = _BandGains(lanes, values, 0, 6).upper
        with kernels.forced("compiled"):
            compiled = _BandGains(lanes, values, 0, 6).upper
        assert np.array_equal(interpreted, compiled)


def test_the_bound_keeps_the_sides_and_the_recovery_route():
    # a 2 x 3 rectangle, every cell worth 1 once; start (0, east), recovery cell (0, 3) (its east
    # edge cell), budget 8. Band 0..1: 2 edge moves no path avoids (down to row 1 and back to row 0);
    # of the 6 moves left, a full pass of row 0 from the east (3 moves, ending at column 0) and the
    # recovery along the row (3 moves) fit: bound 3. Two passes never fit: the second enters from the
    # west and its last cell is 4 - p columns from the recovery cell, 4 + 4 + 2 > 8. Dropping the
    # sides and the recovery (the budget plus the last exit move, less 1 edge move: 8 moves) would
    # allow a full pass and a second one of 3 cells: 6.
    values = np.zeros((2, 3, 2))
    values[..., 1] = 1.0
    lanes = _vehicle(LaneGeometry.full(2, 3), 0, EAST, 8, 1, (0, 3))
    gains = _BandGains(lanes, values, 0, 1)
    assert gains.upper[0, 1] == 3.0
    assert gains.upper[0, 0] == 3.0  # row 0 alone: the pass from the east and 3 moves back
    paths = _plan_gains(lanes, values)
    assert all(rows != (0, 1) for rows, _ in paths)  # indeed no path spans both rows (10 moves)
    assert max(g for rows, g in paths if rows == (0, 0)) == 3.0  # and the bound of row 0 is reached


@pytest.mark.parametrize("how", ["python", "compiled"])
def test_split_against_every_choice_of_bands(how):
    # the split's programme against enumeration: every vehicle a band s..e (or none), bands disjoint
    rng = np.random.default_rng(5)
    for _ in range(20):
        count, n = int(rng.integers(1, 4)), int(rng.integers(1, 6))
        tables = [np.triu(rng.normal(size=(n, n))) for _ in range(count)]
        for table in tables:
            table[np.tril_indices(n, -1)] = -np.inf  # no band ends before it starts
            table[rng.random((n, n)) < 0.2] = -np.inf  # beyond the budget's reach
        with kernels.forced(how):
            bands, total = _split(tables)
        options = [None] + [(s, e) for s in range(n) for e in range(s, n)]
        best = max(sum(tables[v][b] for v, b in enumerate(choice) if b is not None)
                   for choice in itertools.product(options, repeat=count)
                   if not any(a[1] >= b[0] and b[1] >= a[0]
                              for a, b in itertools.combinations([b for b in choice if b is not None], 2)))
        assert total == pytest.approx(best, abs=1e-12)
        assert total == pytest.approx(sum(tables[v][b] for v, b in enumerate(bands) if b is not None), abs=1e-12)


def test_unavoidable_moves_by_hand():
    full = LaneGeometry.full(5, 2)
    # from row 2, band 0..4: up to 0 and down to 4 (or the other way): 2 + 4
    assert _unavoidable_moves(_vehicle(full, 2, WEST, 20, 1), 0, 5)[0, 4] == 6
    # with the recovery on row 4: up to 0, down to 4, recovered there: still 6 (down first: 10)
    assert _unavoidable_moves(_vehicle(full, 2, WEST, 20, 1, (4, -1)), 0, 5)[0, 4] == 6
    # band 3..4 from row 2, recovery on row 0: down to 4 and back up to 0
    assert _unavoidable_moves(_vehicle(full, 2, WEST, 20, 1, (0, -1)), 0, 5)[3, 4] == 2 + 4
    # band 1..1 from row 4 without recovery: 3 rows up
    assert _unavoidable_moves(_vehicle(full, 4, WEST, 20, 1), 0, 5)[1, 1] == 3


@pytest.mark.parametrize("end", [None, (5, -1), (1, 4), (6, 2)])
def test_cropping_the_rectangle_changes_no_optimum(end):
    # every band of a 7 x 4 rectangle: the optimum on the rows from the start, band and recovery cell
    # equals the optimum on the whole rectangle
    rng = np.random.default_rng(3)
    values = np.cumsum(rng.random((7, 4, 3)) - 0.2, axis=-1)
    lanes = _vehicle(LaneGeometry.full(7, 4), 3, EAST, 17, 2, end)
    gains = _BandGains(lanes, values, 0, 6)
    base = float(values[..., 0].sum())
    for s in range(7):
        for e in range(s, 7):
            whole = band_model(lanes, (s, e)).optimise(values)
            gain, plan = gains._optimise(s, e)
            assert gain == pytest.approx(whole.value - base, abs=1e-9)
            lanes.validate(plan)
            assert all(s <= p.row <= e for p in plan.passes)


def test_recovery_distance_without_blocked_cells_is_the_breadth_first_search():
    geometry = LaneGeometry.full(5, 4)
    for end in [(0, -1), (2, 2), (4, 4), (3, 0)]:
        assert np.array_equal(geometry.recovery_distance(end), geometry._bfs(end))
