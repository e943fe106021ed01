"""Where a vehicle is on a planned path (docs/replanning.md §Continuations): the state after
``n`` moves, and the past visits a re-plan's visit caps count."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from search_planner.model.cell_evidence import CellEvidence
from search_planner.planning.base import LanePlan, PlanError
from search_planner.planning.lanes import EAST, WEST, LanesModel, LaneState
from search_planner.planning.path_decoding import measuring_moves


def past_visits(evidence: CellEvidence, vehicle: str, lanes: LanesModel) -> np.ndarray:
    """The visits that count against ``vehicle``'s cap: ``|Y_i|`` (characterization) or ``|Z_i|``."""
    counts = evidence.environment_visits if vehicle == "characterization" else evidence.search_visits
    return np.asarray(counts, dtype=np.int64).reshape(lanes.rows, lanes.cols)


def initial_state(lanes: LanesModel) -> LaneState:
    """The state ``lanes`` starts from: its continuation state, or the mission start."""
    if lanes.state is not None:
        return lanes.state
    return LaneState(0, lanes.start_row, None, lanes.start_side, None, None)


def state_on_path(lanes: LanesModel, plan: LanePlan, moves: int, visits: np.ndarray | None = None,
                  positions: list[tuple[int, int]] | None = None, measuring: list[bool] | None = None) -> LaneState:
    """The state after the first ``moves`` moves of ``plan`` (``lanes`` may itself be a continuation).

    ``visits`` overrides the past visits; by default they are the start state's plus the cells
    measured on the flown part. ``positions``: ``lanes.positions(plan)`` if the caller has them, or
    a flown track with its ``measuring`` flags (the plan then unused).
    """
    positions = lanes.positions(plan) if positions is None else positions
    if not 0 <= moves <= len(positions):
        raise PlanError(f"moves flown = {moves}: the path has {len(positions)} moves")
    base = initial_state(lanes)
    flown = positions[:moves]
    # only moves along a pass measure (edge cells and the recovery route may be grid cells)
    measuring = (lanes.measuring(plan) if measuring is None else measuring)[:moves]
    if visits is None:
        visits = np.zeros((lanes.rows, lanes.cols), dtype=np.int64) if base.visits is None else base.visits.copy()
        for (r, c), measures in zip(flown, measuring, strict=True):
            if measures:
                visits[r, c] += 1
    if moves == 0:
        return replace(base, visits=visits)
    row, col = flown[-1]
    if measuring[-1]:
        previous = flown[-2][1] if moves >= 2 else lanes.start_cell()[1]
        return LaneState(base.used + moves, row, col, EAST if col > previous else WEST, None, visits)
    in_grid = [r for (r, _), measures in zip(flown, measuring, strict=True) if measures]
    last = in_grid[-1] if in_grid else (base.row if base.col is not None else base.last_pass_row)
    side = _edge_side(lanes, row, col)
    if side is None:
        raise PlanError(f"moves flown = {moves}: ({row}, {col}) is on an edge move or the recovery route, "
                        "not on an edge cell a re-plan can start from")
    return LaneState(base.used + moves, row, None, side, last, visits)


def _edge_side(lanes: LanesModel, row: int, col: int) -> int | None:
    """The side of which ``(row, col)`` is ``row``'s edge cell, or None."""
    if not lanes.area.has_run(row):
        return None
    return next((side for side in (WEST, EAST) if lanes.edge_col(row, side) == col), None)


def replan_point(lanes: LanesModel, plan: LanePlan, moves: int) -> int:
    """The latest ``m <= moves`` at which a re-plan can start on ``plan``'s path: the start, a cell
    just measured, or an edge cell (docs/replanning.md "Continuations"); on a survey area a vehicle
    in the middle of an edge step or a U-turn is not at such a state, so it re-plans from the last
    one it passed."""
    return _last_state(lanes, lanes.positions(plan), lanes.measuring(plan), moves)


def _last_state(lanes: LanesModel, positions: list[tuple[int, int]], measuring: list[bool], moves: int) -> int:
    for m in range(min(moves, len(positions)), 0, -1):
        row, col = positions[m - 1]
        if measuring[m - 1] or _edge_side(lanes, row, col) is not None:
            return m
    return 0


def track_measuring(lanes: LanesModel, track: list[tuple[int, int]]) -> list[bool]:
    """Per cell of a flown ``track`` after its start (the mission start): whether the vehicle measured
    it, the track decoded into passes (docs/planning.md "Which poses measure"). A track may stop
    anywhere, also within an edge step: its last cells up to one step and a U-turn are then read as
    moves between passes. A track no reading of which follows the lanes measures, on the whole
    rectangle, at every grid cell after the start (on an area: nowhere)."""
    longest = 2 * (lanes.cols + 3)  # a U-turn's or an edge step's moves, at most
    for end in dict.fromkeys((lanes.end, None)):
        for cut in range(len(track), max(len(track) - longest, 1) - 1, -1):
            flags = measuring_moves(lanes.area, track[:cut], end)
            if flags is not None:
                return flags[1:] + [False] * (len(track) - cut)
    if lanes.area.is_full:
        return [0 <= c < lanes.cols for _, c in track[1:]]
    return [False] * (len(track) - 1)


def state_from_track(lanes: LanesModel, track: list[tuple[int, int]], visits: np.ndarray | None = None) -> LaneState:
    """The state of a vehicle that has flown ``track`` (every cell it reported from the mission start,
    the start first; docs/bags.md "Offline replay"). Its past visits are the track's measured cells,
    raised to ``visits`` (the counts in the evidence) and capped at ``max_visits``, as a planner in
    flight counts them."""
    cells = [tuple(c) for c in track]
    measuring = track_measuring(lanes, cells)
    moves = _last_state(lanes, cells[1:], measuring, len(cells) - 1)
    state = state_on_path(lanes, LanePlan(), moves, positions=cells[1:], measuring=measuring)
    counted = state.visits if visits is None else np.maximum(state.visits, visits)
    return replace(state, visits=np.minimum(counted, lanes.max_visits))


def mission_start(lanes: LanesModel, visits: np.ndarray) -> LaneState | None:
    """The start of a first plan: None (a fresh mission), or, where ``visits`` (the evidence's counts
    of this vehicle's measurements: another sender, a restart) holds some, the start with those
    visits, at most ``max_visits`` a cell."""
    if not np.asarray(visits).any():
        return None
    return replace(initial_state(lanes), visits=np.minimum(visits, lanes.max_visits))


def same_position(a: LaneState, b: LaneState) -> bool:
    """Equal ``used``, position and heading (and ``last_pass_row`` for outside positions)."""
    if (a.used, a.row, a.col, a.side) != (b.used, b.row, b.col, b.side):
        return False
    return a.col is not None or a.last_pass_row == b.last_pass_row


def describe(state: LaneState) -> str:
    side = "east" if state.side == EAST else "west"
    if state.col is None:
        return f"used {state.used}, outside cell row {state.row} {side}, last_pass_row {state.last_pass_row}"
    return f"used {state.used}, cell ({state.row}, {state.col}) heading {side}"
