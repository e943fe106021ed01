"""PathTracker and resume_index: progress along a published path from reported poses (no ROS)."""

from search_planner.planning.lanes import EAST, LanePlan, LanesModel, LaneState, Pass
from search_planner.planning.path_tracking import PathTracker, path_measures, resume_index

# 2 x 4 grid from (0, west): a full pass over row 0, a U-turn via (1, east), row 0 again, 2 cells
LANES = LanesModel(rows=2, cols=4, start_row=0, start_side=0, budget=20, max_visits=2)
PLAN = LanePlan((Pass(0, 4), Pass(0, 2)))
CELLS = [(0, -1), *LANES.positions(PLAN)]


def test_the_path_under_test():
    # worked out by hand from the lanes rules: 4 cells + exit, U-turn of 2, 2 cells west
    assert CELLS == [(0, -1), (0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 4), (0, 4), (0, 3), (0, 2)]


def test_the_measuring_flags_under_test():
    # by hand: the 4 cells of the first pass and the 2 of the second measure, the exit and U-turn not
    assert [False, *LANES.measuring(PLAN)] == [False, True, True, True, True, False, False, False, True, True]


def test_progress_counts_passes_and_moves_forward_only():
    tracker = PathTracker(CELLS, [False, *LANES.measuring(PLAN)])
    assert tracker.advance((0, 1)) == 0 and tracker.reached == 2
    assert tracker.advance((0, 4)) == 1 and tracker.reached == 5  # stepped out of the grid: pass 1 done
    assert tracker.advance((1, 4)) == 0 and tracker.reached == 6
    assert tracker.advance((0, 4)) == 0 and tracker.reached == 7  # the second visit, not the first
    assert tracker.advance((0, 1)) is None and tracker.reached == 7  # behind the vehicle: not on the rest
    assert tracker.advance((0, 2)) == 0 and tracker.finished and tracker.remaining == 0


def test_skipped_poses_still_count_the_passes_between():
    tracker = PathTracker(CELLS, [False, *LANES.measuring(PLAN)])
    assert tracker.advance((1, 4)) == 1 and tracker.reached == 6 and tracker.remaining == 3


def test_a_path_from_a_cell_just_measured_completes_its_pass_on_stepping_off():
    # a re-plan at (0, 2), heading east on row 0's pass (3 moves flown, (0, 0..2) measured): the rest of
    # the pass is (0, 3), then the exit onto (0, 4) completes it; the start counts as measured
    state = LaneState(3, 0, 2, EAST, None, None)
    rest = LanePlan((Pass(1, 2),), lead=1)  # the pass's last cell, the exit, a step, 2 cells of row 1
    cells = [(0, 2), *LANES.continuation(state).positions(rest)]
    flags = path_measures(LANES.continuation(state), rest)
    assert cells == [(0, 2), (0, 3), (0, 4), (1, 4), (1, 3), (1, 2)]
    assert flags == [True, True, False, False, True, True]
    tracker = PathTracker(cells, flags)
    assert tracker.advance((0, 3)) == 0 and tracker.advance((0, 4)) == 1
    tracker = PathTracker(cells[1:], flags[1:])  # the same from (0, 3) on: a plan from there
    assert tracker.advance((0, 4)) == 1
    assert path_measures(LANES, PLAN)[0] is False  # a mission start measures nothing


def test_resume_index():
    flown = CELLS[:4]  # at (0, 2)
    assert resume_index(flown, CELLS[2:]) == 1  # starts one move back, agrees since: at its index 1
    assert resume_index(flown, [(0, 2), (0, 3)]) == 0  # starts where the vehicle is
    assert resume_index(flown, CELLS) == 3
    assert resume_index(flown, [(0, 1), (1, 1)]) is None  # disagrees with the move the vehicle made
    assert resume_index(flown, [(1, 0)]) is None  # starts where it never was
    assert resume_index(CELLS[:8], [(0, 4), (0, 3)]) == 0  # the latest visit of (0, 4) wins
