"""The lanes model on survey areas (docs/survey-areas.md): moves worked out by hand, the optimiser
against exhaustive enumeration of every path the rules allow, the lawnmower, path decoding."""

import numpy as np
import pytest

from search_planner.model.lane_geometry import LaneGeometry
from search_planner.planning.exhaustive import best_plan, enumerate_plans
from search_planner.planning.flight_state import state_on_path
from search_planner.planning.lane_optimizer import optimise_lanes
from search_planner.planning.lanes import EAST, WEST, LanePlan, LanesModel, LaneState, Pass
from search_planner.planning.lawnmower import lawnmower_plan
from search_planner.planning.path_decoding import measuring_moves


def area(runs: list[tuple[int, int] | None], cols: int, blocked: tuple = ()) -> LaneGeometry:
    survey = np.zeros((len(runs), cols), bool)
    for r, run in enumerate(runs):
        if run is not None:
            survey[r, run[0]: run[1] + 1] = True
    mask = np.zeros((len(runs), cols + 2), bool)
    for r, c in blocked:
        mask[r, c + 1] = True
    return LaneGeometry.from_masks(survey, mask)


# 4 x 6 grid, runs 1..4, 0..3, 2..5, 2..3: edge cells west 0, -1, 1, 1 and east 5, 4, 6, 4
AREA = area([(1, 4), (0, 3), (2, 5), (2, 3)], 6)


def model(geometry, start_row=0, side=WEST, budget=40, max_visits=2, end=None) -> LanesModel:
    return LanesModel(geometry.rows, geometry.cols, start_row, side, budget, max_visits, None, geometry, end)


def test_a_path_worked_out_by_hand():
    lanes = model(AREA, end=(3, 6))
    plan = LanePlan((Pass(0, 4), Pass(1, 4), Pass(3, 1)))
    # pass over row 0 from (0, 0): 4 cells, exit to (0, 5); east step 0 -> 1: e' = 4 < 5, across
    # to (1, 5) then along row 1 to (1, 4); pass west over row 1: 4 cells, exit to (1, -1); west
    # steps 1 -> 2 (e' = 1 > -1: across to (2, -1), along to (2, 1)) and 2 -> 3 (e' = e = 1: across
    # to (3, 1)); 1 cell (3, 2) of row 3; recovery to (3, 6): east over (3, 3), (3, 4), (3, 5), (3, 6)
    expected = [(0, 1), (0, 2), (0, 3), (0, 4), (0, 5), (1, 5), (1, 4), (1, 3), (1, 2), (1, 1), (1, 0),
                (1, -1), (2, -1), (2, 0), (2, 1), (3, 1), (3, 2), (3, 3), (3, 4), (3, 5), (3, 6)]
    assert lanes.positions(plan) == expected
    assert lanes.cost(plan) == 4 + 1 + 2 + 4 + 1 + 3 + 1 + 1 + 4 == 21
    assert (AREA.step_cost(2, 3, WEST), AREA.step_cost(2, 3, EAST)) == (1, 3)  # the sides differ
    assert lanes.measured(plan) == [(0, 1), (0, 2), (0, 3), (0, 4), (1, 3), (1, 2), (1, 1), (1, 0), (3, 2)]
    flags = lanes.measuring(plan)
    assert [cell for cell, m in zip(expected, flags, strict=True) if m] == lanes.measured(plan)
    assert flags[16] and not any(flags[17:])  # the recovery route over (3, 3) measures nothing


def test_the_rectangle_is_the_special_case():
    full = LaneGeometry.full(3, 4)
    plain = LanesModel(3, 4, 1, EAST, 30, 2)
    area_model = model(full, start_row=1, side=EAST, budget=30)
    plan = LanePlan((Pass(1, 4), Pass(1, 4), Pass(0, 2)))
    assert area_model.positions(plan) == plain.positions(plan)
    # by hand: 4 cells + exit to (1, -1), U-turn via (2, -1), back over row 1, exit to (1, 4),
    # up to (0, 4), 2 cells
    assert plain.positions(plan) == [(1, 3), (1, 2), (1, 1), (1, 0), (1, -1), (2, -1), (1, -1), (1, 0), (1, 1),
                                     (1, 2), (1, 3), (1, 4), (0, 4), (0, 3), (0, 2)]


def test_re_routed_sideways_step():
    # row 0 run 0..1 (east edge 2), row 1 run 0..3 (east edge 4): the east step 0 -> 1 flies along
    # row 0 to (0, 4) unless that crosses a blocked cell: (0, 3) blocked, so across to (1, 2) and
    # along row 1 over its survey cells (1, 3), (1, 4), measuring nothing
    geometry = area([(0, 1), (0, 3)], 4, blocked=((0, 3),))
    assert geometry.step_route(0, 1, EAST) == [(1, 2), (1, 3), (1, 4)]
    lanes = model(geometry, budget=12)
    plan = LanePlan((Pass(0, 2), Pass(1, 4)))
    assert lanes.positions(plan) == [(0, 0), (0, 1), (0, 2), (1, 2), (1, 3), (1, 4), (1, 3), (1, 2), (1, 1),
                                     (1, 0)]
    assert lanes.measured(plan) == [(0, 0), (0, 1), (1, 3), (1, 2), (1, 1), (1, 0)]
    cells = [lanes.start_cell(), *lanes.positions(plan)]
    assert measuring_moves(geometry, cells) == [False, *lanes.measuring(plan)]
    assert lanes.measuring(plan) == [True, True, False, False, False, False, True, True, True, True]


def test_one_row_area_re_runs_with_two_moves_in_place():
    geometry = area([None, (1, 2), None], 4)
    lanes = model(geometry, start_row=1, budget=9)
    plan = LanePlan((Pass(1, 2), Pass(1, 2)))
    assert lanes.positions(plan) == [(1, 1), (1, 2), (1, 3), (1, 3), (1, 3), (1, 2), (1, 1)]


def random_area(rng: np.random.Generator, rows: int, cols: int, blocked_share: float) -> LaneGeometry | None:
    """An area of random runs with a share of the cells blocked (None: refused geometry)."""
    survey = np.zeros((rows, cols), bool)
    for r in range(rows):
        a = int(rng.integers(0, cols))
        survey[r, a: int(rng.integers(a, cols)) + 1] = True
    try:
        return LaneGeometry.from_masks(survey, rng.random((rows, cols + 2)) < blocked_share)
    except ValueError:
        return None


def random_ladder(rng: np.random.Generator, rows: tuple[int, int], cols: tuple[int, int],
                  blocked_share: float) -> LaneGeometry:
    """A random area of ``rows`` x ``cols`` (ranges) with at least two rows with a run."""
    while True:
        geometry = random_area(rng, int(rng.integers(*rows)), int(rng.integers(*cols)), blocked_share)
        if geometry is not None and geometry.run_rows[0] != geometry.run_rows[1]:
            return geometry


def _random_case(rng: np.random.Generator, blocked_share: float, with_end: bool):
    rows, cols = int(rng.integers(2, 5)), int(rng.integers(2, 6))
    geometry = random_area(rng, rows, cols, blocked_share)
    if geometry is None:
        return None
    end = None
    if with_end:
        free = [(r, c) for r in range(rows) for c in range(-1, cols + 1) if not geometry.is_blocked(r, c)]
        end = free[int(rng.integers(len(free)))]
        reach = geometry.recovery_distance(end)[geometry.survey.nonzero()[0], geometry.survey.nonzero()[1] + 1]
        if (reach < 0).any():
            return None
    runs = [r for r in range(rows) if geometry.has_run(r)]
    max_visits = int(rng.integers(1, 3))
    lanes = model(geometry, int(rng.choice(runs)), int(rng.integers(0, 2)), int(rng.integers(1, 16)), max_visits,
                  end)
    values = np.cumsum(rng.random((rows, cols, max_visits + 1)) - 0.3, axis=-1)  # not concave, may fall
    return lanes, values


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("with_end", [False, True])
def test_optimiser_matches_enumeration_on_random_areas(seed, with_end):
    for lanes, values, best in _enumerated_cases(np.random.default_rng(100 * seed + with_end), with_end, 12):
        solution = optimise_lanes(lanes, values)
        assert solution.value == pytest.approx(best, abs=1e-9)
        lanes.validate(solution.plan)


def _enumerated_cases(rng: np.random.Generator, with_end: bool, count: int):
    """``count`` random cases that have a plan, with the best value found by enumeration."""
    checked = 0
    while checked < count:
        case = _random_case(rng, 0.12, with_end)
        if case is None:
            continue
        lanes, values = case
        try:
            _, best = best_plan(lanes, values)
        except ValueError:  # the budget cannot reach the recovery cell: no plan
            continue
        yield lanes, values, best
        checked += 1


@pytest.mark.parametrize("seed", range(4))
def test_continuations_match_enumeration(seed):
    rng = np.random.default_rng(500 + seed)
    checked = 0
    while checked < 10:
        case = _random_case(rng, 0.12, bool(seed % 2))
        if case is None:
            continue
        lanes, values = case
        plans = [p for p in enumerate_plans(lanes) if lanes.cost(p) > 0]
        if not plans:
            continue
        plan = plans[int(rng.integers(len(plans)))]
        try:
            state = state_on_path(lanes, plan, int(rng.integers(1, lanes.cost(plan) + 1)))
        except ValueError:  # mid edge step or on the recovery route: no re-plan state there
            continue
        flying = lanes.continuation(state)
        try:
            _, best = best_plan(flying, values)
        except ValueError:
            continue
        solution = optimise_lanes(flying, values)
        assert solution.value == pytest.approx(best, abs=1e-9)
        flying.validate(solution.plan)
        checked += 1


def test_re_running_a_row_takes_the_u_turn_via_the_next_row():
    # east edges 2, 4, 2, 1: the U-turn of row 1 goes via row 2; values make re-running row 1 worth it:
    # 2 cells + exit (3), U-turn (6), 2 cells (2) = 11 moves within 16
    geometry = area([(0, 1), (2, 3), (0, 1), (0, 0)], 5)
    lanes = model(geometry, start_row=1, budget=16, max_visits=2)
    values = np.zeros((4, 5, 3))
    values[1, 2:4, 1] = 1.0
    values[1, 2:4, 2] = 2.0
    _, best = best_plan(lanes, values)
    solution = optimise_lanes(lanes, values)
    assert solution.value == pytest.approx(best) == pytest.approx(4.0)
    # by hand: the U-turn on row 1's east edge (1, 4) goes to row 2's edge (2, 2) and back: 2 * 3
    assert geometry.uturn_cost(1, EAST) == 6 and geometry.uturn_route(1, EAST) == [(2, 4), (2, 3), (2, 2), (2, 3),
                                                                                   (2, 4), (1, 4)]


def test_lawnmower_stops_for_the_recovery_route():
    geometry = area([(0, 2), (0, 2)], 3)
    lanes = model(geometry, budget=9, max_visits=1, end=(0, -1))
    plan = lawnmower_plan(lanes)
    # row 0 as the last pass: 3 cells, home from (0, 2): 3 moves west, 6 <= 9. Going on: 3 cells +
    # exit (4), step to (1, 3) (1), p cells of row 1 westward and home from (1, 3 - p): 1 north and
    # 3 - p + 1 west: 4 + 1 + p + 5 - p = 10 > 9 whatever p, so the path stops after row 0
    assert plan == LanePlan((Pass(0, 3),))
    assert lanes.cost(plan) == 3 + 3 == 6
    assert lanes.positions(plan)[-1] == (0, -1)


def _readings(lanes: LanesModel, plans) -> dict:
    out: dict = {}
    for plan in plans:
        cells = tuple([lanes.start_cell(), *lanes.positions(plan)])
        out.setdefault(cells, set()).add((False, *lanes.measuring(plan)))
    return out


@pytest.mark.parametrize("blocked_share", [0.0, 0.2])
@pytest.mark.parametrize("with_end", [False, True])
def test_decoding_paths_into_passes(blocked_share, with_end):
    # every path of random small areas decodes to a reading some plan with those cells has; with
    # neither blocked cells nor a recovery cell that reading is the only one
    rng = np.random.default_rng(9 + with_end)
    checked = 0
    while checked < 20:
        case = _random_case(rng, blocked_share, with_end)
        if case is None:
            continue
        lanes, _ = case
        lanes = model(lanes.area, lanes.start_row, lanes.start_side, 12, 2, lanes.end)
        for cells, flags in _readings(lanes, enumerate_plans(lanes)).items():
            decoded = measuring_moves(lanes.area, cells, lanes.end)
            assert tuple(decoded) in flags
            if blocked_share == 0 and not with_end:
                assert len(flags) == 1
        checked += 1


def test_decoding_a_re_plan_that_starts_with_a_u_turn():
    # in flight, after a pass over row 0 ending on its east edge (0, 2): U-turn via (1, 2)
    geometry = area([(0, 1), (0, 1)], 2)
    lanes = model(geometry, budget=20).continuation(LaneState(3, 0, None, EAST, 0))
    plan = LanePlan((Pass(0, 2),))
    cells = [lanes.start_cell(), *lanes.positions(plan)]
    assert cells == [(0, 2), (1, 2), (0, 2), (0, 1), (0, 0)]
    assert measuring_moves(geometry, cells, after_pass=True) == [False, False, False, True, True]
    assert measuring_moves(geometry, cells) is None  # a fresh start cannot turn before its first pass


def test_ambiguous_reading_the_longer_edge_move_wins():
    # rows 0..2: runs 1..2, 2..2, 0..0; (1, 0) and (2, 3) blocked. From (1, 1) (row 1's west edge)
    # the west step to row 2 is re-routed through row 2 (over its one cell (2, 0)); after a pass over
    # row 1 the U-turn via row 2 flies the same cells as that step, a pass over row 2 and a step back
    survey = np.zeros((3, 3), bool)
    survey[0, 1:3] = survey[1, 2] = survey[2, 0] = True
    blocked = np.zeros((3, 5), bool)
    blocked[1, 1] = blocked[2, 4] = True
    geometry = LaneGeometry.from_masks(survey, blocked)
    assert geometry.uturn_route(1, WEST) == [(2, 1), (2, 0), (2, -1), (2, 0), (2, 1), (1, 1)]
    cells = [(1, 1), *geometry.uturn_route(1, WEST), (1, 2), (1, 3)]
    # the U-turn (6 edge moves) is longer than the step to row 2 (3): it wins
    assert measuring_moves(geometry, cells, after_pass=True) == [False] * 7 + [True, False]




def test_recovery_with_and_without_a_pass():
    # 2 rows, runs 0..2; start (0, west) = (0, -1), recovery at (1, -1). Values: only (0, 0) is worth
    # anything. One cell costs 1 move, and the route home from (0, 0) is 2 (south, west): 3 moves.
    geometry = area([(0, 2), (0, 2)], 3)
    values = np.zeros((2, 3, 2))
    values[0, 0, 1] = 1.0
    with_pass = model(geometry, budget=3, max_visits=1, end=(1, -1))
    solution = optimise_lanes(with_pass, values)
    assert solution.plan == LanePlan((Pass(0, 1),)) and solution.value == 1.0
    assert with_pass.positions(solution.plan) == [(0, 0), (1, 0), (1, -1)]
    # with 2 moves the pass does not fit: the empty plan flies home (1 move south)
    without = model(geometry, budget=2, max_visits=1, end=(1, -1))
    solution = optimise_lanes(without, values)
    assert solution.plan == LanePlan() and solution.value == 0.0
    assert without.positions(solution.plan) == [(1, -1)]
    # with 0 moves not even that: no plan
    with pytest.raises(ValueError, match="recovery"):
        optimise_lanes(model(geometry, budget=0, max_visits=1, end=(1, -1)), values)


@pytest.mark.parametrize("budget", [6, 9, 12])
def test_one_row_area_optimum_against_enumeration(budget):
    geometry = area([None, (1, 3), None], 5)
    rng = np.random.default_rng(budget)
    values = np.cumsum(rng.random((3, 5, 4)) - 0.2, axis=-1)
    for end in (None, (2, 0)):
        lanes = model(geometry, start_row=1, side=EAST, budget=budget, max_visits=3, end=end)
        _, best = best_plan(lanes, values)
        solution = optimise_lanes(lanes, values)
        assert solution.value == pytest.approx(best)
        assert not lanes.visit_counts(solution.plan)[[0, 2]].any()


def test_decoding_a_long_path():
    # 600 one-cell rows flown in turn and home: 1801 poses decode (no recursion limit), exactly
    rows = 600
    survey = np.zeros((rows, 3), bool)
    survey[:, 1] = True
    geometry = LaneGeometry.from_masks(survey, np.zeros((rows, 5), bool))
    lanes = model(geometry, budget=10**6, max_visits=1, end=(rows - 1, -1))
    plan = LanePlan(tuple(Pass(r, 1) for r in range(rows)))
    cells = [lanes.start_cell(), *lanes.positions(plan)]
    assert len(cells) == 1 + 3 * rows
    assert measuring_moves(geometry, cells, lanes.end) == [False, *lanes.measuring(plan)]


def test_continuations_with_three_visits_match_enumeration():
    # max_visits 3 and budgets that allow many edge crossings: the multiplicity bound is tight here
    rng = np.random.default_rng(13)
    checked = 0
    while checked < 12:
        geometry = random_ladder(rng, (3, 5), (1, 4), 0.1)
        rows, cols = geometry.rows, geometry.cols
        runs = [r for r in range(rows) if geometry.has_run(r)]
        lanes = model(geometry, int(rng.choice(runs)), int(rng.integers(0, 2)), int(rng.integers(12, 22)), 3)
        values = np.cumsum(rng.random((rows, cols, 4)) ** 3 * 3, axis=-1)
        plan, _ = best_plan(lanes, values)
        if lanes.cost(plan) < 3:
            continue
        try:
            state = state_on_path(lanes, plan, int(rng.integers(1, lanes.cost(plan))))
        except ValueError:
            continue
        flying = lanes.continuation(state)
        assert optimise_lanes(flying, values).value == pytest.approx(best_plan(flying, values)[1], abs=1e-9)
        checked += 1


def test_undominated_last_pass_lengths_by_hand():
    from search_planner.planning.ladder_dp import _undominated

    # one side, one n; lengths 1..4 cost 5, 5, 7, 6 and are worth 1, 2, 3, 1.5: length 1 loses to
    # length 2 (same cost, worth less), length 4 to length 2 (dearer, worth less), 3 stays (worth most)
    gain = np.array([[[0.0, 1.0, 2.0, 3.0, 1.5]], [[0.0, 1.0, 2.0, 3.0, 2.5]]])
    cost = np.array([[0, 5, 5, 7, 6], [0, 5, 5, 7, 6]])
    kept = _undominated(gain, cost)
    assert np.isneginf(kept[0, 0, [0, 1, 4]]).all() and list(kept[0, 0, [2, 3]]) == [2.0, 3.0]
    # on the other side length 4 (2.5 > 2 at cost 6 < 7) stays
    assert np.isneginf(kept[1, 0, [0, 1]]).all() and list(kept[1, 0, 2:]) == [2.0, 3.0, 2.5]


@pytest.mark.parametrize("seed", range(4))
def test_dropping_dominated_last_pass_lengths_never_changes_the_optimum(seed, monkeypatch):
    """Random small areas with recovery cells (where last passes of several lengths cost the same)
    and values that may fall with more cells: the ladder DP with and without the dominated lengths
    against enumeration of every plan."""
    from search_planner.planning import ladder_dp

    dropped = 0
    for lanes, values, best in _enumerated_cases(np.random.default_rng(900 + seed), True, 15):
        pruned = optimise_lanes(lanes, values)
        with monkeypatch.context() as patch:
            patch.setattr(ladder_dp, "_undominated", lambda gain, cost: gain)
            every_length = optimise_lanes(lanes, values)
            raw = ladder_dp._tables(lanes, values)
        assert pruned.value == pytest.approx(best, abs=1e-9)
        assert every_length.value == pytest.approx(best, abs=1e-9)
        lanes.validate(pruned.plan)
        kept = ladder_dp._tables(lanes, values)
        dropped += sum(int(np.isfinite(g).sum() - np.isfinite(k).sum())
                       for g, k in zip(raw.gain, kept.gain, strict=True))
    assert dropped > 0  # the cases exercise the pruning


def _queue_distances(blocked: np.ndarray, end: tuple[int, int]) -> np.ndarray:
    """Breadth-first distances over the free cells of ``blocked`` ([rows, cols + 2], column c + 1),
    one cell at a time from a queue: the oracle for the geometry's array-at-a-time search."""
    rows, width = blocked.shape
    dist = np.full((rows, width), -1)
    start = (end[0], end[1] + 1)
    if blocked[start]:
        return dist
    dist[start], queue = 0, [start]
    for r, c in queue:
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= nr < rows and 0 <= nc < width and not blocked[nr, nc] and dist[nr, nc] < 0:
                dist[nr, nc] = dist[r, c] + 1
                queue.append((nr, nc))
    return dist


@pytest.mark.parametrize("seed", range(20))
def test_recovery_distances_are_the_breadth_first_search_over_unblocked_cells(seed):
    rng = np.random.default_rng(seed)
    rows, cols = int(rng.integers(1, 9)), int(rng.integers(1, 9))
    blocked = rng.random((rows, cols + 2)) < rng.uniform(0.0, 0.5)
    geometry = LaneGeometry(rows, cols, np.zeros(rows, np.int64), np.full(rows, cols - 1, np.int64), blocked)
    for end in [(int(rng.integers(rows)), int(rng.integers(-1, cols + 1))) for _ in range(4)]:
        assert np.array_equal(geometry.recovery_distance(end), _queue_distances(blocked, end))


def test_recovery_distances_around_a_wall_by_hand():
    blocked = np.zeros((3, 4), bool)  # 3 x 2 grid with its outside columns
    blocked[0:2, 2] = True  # column 1 blocked on rows 0 and 1: the way round is over row 2
    geometry = LaneGeometry(3, 2, np.zeros(3, np.int64), np.ones(3, np.int64), blocked)
    assert geometry.recovery_distance((0, 0)).tolist() == [[1, 0, -1, 6], [2, 1, -1, 5], [3, 2, 3, 4]]
