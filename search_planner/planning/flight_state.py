"""Where a vehicle is on a planned path (docs/replanning.md §Continuations): the state after
``n`` moves, and the past visits a re-plan's visit caps count."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from search_planner.model.cell_evidence import CellEvidence
from search_planner.planning.base import LanePlan, PlanError
from search_planner.planning.lanes import EAST, WEST, LanesModel, LaneState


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
                  positions: list[tuple[int, int]] | None = None) -> LaneState:
    """The state after the first ``moves`` moves of ``plan`` (``lanes`` may itself be a continuation).

    ``visits`` overrides the past visits; by default they are the start state's plus the cells
    measured on the flown part. ``positions``: ``lanes.positions(plan)`` if the caller has them.
    """
    positions = lanes.positions(plan) if positions is None else positions
    if not 0 <= moves <= len(positions):
        raise PlanError(f"moves flown = {moves}: the path has {len(positions)} moves")
    base = initial_state(lanes)
    flown = positions[:moves]
    measuring = lanes.measuring(plan)[:moves]  # only moves along a pass measure (edge cells may be grid cells)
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
    positions = lanes.positions(plan)
    measuring = lanes.measuring(plan)
    for m in range(min(moves, len(positions)), 0, -1):
        row, col = positions[m - 1]
        if measuring[m - 1] or _edge_side(lanes, row, col) is not None:
            return m
    return 0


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
