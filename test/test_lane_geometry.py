"""Survey-area lanes (docs/survey-areas.md): runs, edge cells, edge-following steps with their
re-routing, U-turns and the recovery route, each against routes written out by hand."""

import numpy as np
import pytest

from search_planner.model.lane_geometry import EAST, WEST, GeometryError, LaneGeometry


def masks(rows: int, cols: int, runs: dict[int, tuple[int, int]], blocked: list[tuple[int, int]] = ()):
    survey = np.zeros((rows, cols), dtype=bool)
    for r, (a, b) in runs.items():
        survey[r, a:b + 1] = True
    block = np.zeros((rows, cols + 2), dtype=bool)
    for r, c in blocked:
        block[r, c + 1] = True
    return survey, block


def test_the_rectangle_is_the_outside_columns():
    g = LaneGeometry.full(4, 5)
    assert g.is_full
    assert [g.edge_col(r, WEST) for r in range(4)] == [-1] * 4
    assert [g.edge_col(r, EAST) for r in range(4)] == [5] * 4
    assert g.step_route(2, 3, EAST) == [(3, 5)]
    assert g.transit_route(3, 0, WEST) == [(2, -1), (1, -1), (0, -1)]
    assert g.uturn_route(3, WEST) == [(2, -1), (3, -1)]  # the last row turns via the row before
    assert g.uturn_route(1, EAST) == [(2, 5), (1, 5)]
    assert LaneGeometry.full(1, 5).uturn_route(0, EAST) == [(0, 5), (0, 5)]  # in place on one row
    assert LaneGeometry.full(1, 5).uturn_cost(0, EAST) == 2


# rows 0..2 with runs 1..4, 0..3, 2..5 on a 6-column grid (row 3 has none):
# edge columns west 0, -1, 1 and east 5, 4, 6.
RUNS = {0: (1, 4), 1: (0, 3), 2: (2, 5)}


def test_edge_steps_fly_sideways_in_the_row_whose_edge_is_nearer_in():
    g = LaneGeometry.from_masks(*masks(4, 6, RUNS))
    assert g.run_rows == (0, 2) and [g.run_length(r) for r in range(4)] == [4, 4, 4, 0]
    # east, row 1's edge (4) is nearer in than row 0's (5): across to (1, 5), then along row 1
    assert g.step_route(0, 1, EAST) == [(1, 5), (1, 4)]
    # east, row 1's edge (4) nearer in than row 2's (6): along row 1, then across
    assert g.step_route(1, 2, EAST) == [(1, 5), (1, 6), (2, 6)]
    assert g.step_cost(1, 2, EAST) == 3
    # west, row 1's edge (-1) is further out than row 0's (0): along row 0 to -1, then across
    assert g.step_route(0, 1, WEST) == [(0, -1), (1, -1)]
    # west, row 1's edge (-1) further out than row 2's (1): across to (2, -1), then along row 2
    assert g.step_route(1, 2, WEST) == [(2, -1), (2, 0), (2, 1)]
    assert g.transit_route(0, 2, WEST) == [(0, -1), (1, -1), (2, -1), (2, 0), (2, 1)]
    assert g.transit_cost(0, 2, WEST) == 2 + 3
    # a U-turn on row 2 (the last with a run) goes to row 1's edge and back the same way
    assert g.uturn_route(2, WEST) == [(2, 0), (2, -1), (1, -1), (2, -1), (2, 0), (2, 1)]
    assert g.uturn_cost(2, WEST) == 6
    assert g.pass_cells(0, EAST) == [(0, 4), (0, 3), (0, 2), (0, 1)]
    assert g.pass_cells(2, WEST, 2) == [(2, 2), (2, 3)]


def test_a_blocked_sideways_part_is_flown_in_the_other_row():
    g = LaneGeometry.from_masks(*masks(4, 6, RUNS, blocked=[(2, -1)]))
    # the usual route crosses (2, -1); over row 1's survey cells instead, same number of moves
    assert g.step_route(1, 2, WEST) == [(1, 0), (1, 1), (2, 1)]
    assert g.step_cost(1, 2, WEST) == 3


def test_an_edge_path_blocked_in_both_rows_is_refused():
    # row 0: run 0..2 (east edge 3); row 1: run 5..6 (east edge 7). East 0 -> 1 runs along row 0
    # through (0, 4..7) or along row 1 through (1, 3..6): block one cell of each.
    with pytest.raises(GeometryError, match="east side between rows 0 and 1"):
        LaneGeometry.from_masks(*masks(2, 8, {0: (0, 2), 1: (5, 6)}, blocked=[(0, 5), (1, 3)]))


def test_a_blocked_edge_cell_trims_the_run():
    g = LaneGeometry.from_masks(*masks(1, 5, {0: (0, 4)}, blocked=[(0, 5), (0, 4)]))
    # (0, 5) is blocked: the run gives up (0, 4), whose own cell is blocked too, then (0, 3)
    assert (g.run_start[0], g.run_end[0]) == (0, 2)
    assert g.edge_col(0, EAST) == 3
    assert g.survey.tolist() == [[True, True, True, False, False]]


def test_two_runs_and_gaps_are_refused():
    survey, block = masks(3, 5, {0: (0, 4), 1: (0, 4), 2: (0, 4)})
    survey[1, 2] = False  # a hole across row 1
    with pytest.raises(GeometryError, match="row 1 has two runs .*column 2"):
        LaneGeometry.from_masks(survey, block)
    with pytest.raises(GeometryError, match="row 1 has no survey cell"):
        LaneGeometry.from_masks(*masks(3, 5, {0: (0, 4), 2: (0, 4)}))
    with pytest.raises(GeometryError, match="no survey cell"):
        LaneGeometry.from_masks(*masks(3, 5, {}))


def test_recovery_route_is_a_shortest_route_around_blocked_cells():
    g = LaneGeometry.full(3, 3)
    # from (0, 3) to (2, -1): 2 rows and 4 columns; south first, then west
    assert g.recovery_cost((0, 3), (2, -1)) == 6
    assert g.recovery_route((0, 3), (2, -1)) == [(1, 3), (2, 3), (2, 2), (2, 1), (2, 0), (2, -1)]
    # row 1 blocked except its west outside cell: the route goes round by column -1
    survey, block = masks(3, 3, {0: (0, 2), 1: (0, 2), 2: (0, 2)}, blocked=[(1, 0), (1, 1), (1, 2), (1, 3)])
    walled = LaneGeometry(3, 3, g.run_start, g.run_end, block)
    assert walled.recovery_route((0, 3), (2, 3)) == [
        (0, 2), (0, 1), (0, 0), (0, -1), (1, -1), (2, -1), (2, 0), (2, 1), (2, 2), (2, 3)]
    assert walled.recovery_cost((0, 3), (1, 0)) == -1  # a blocked end cannot be reached
    with pytest.raises(GeometryError, match="no route"):
        walled.recovery_route((0, 3), (1, 2))
