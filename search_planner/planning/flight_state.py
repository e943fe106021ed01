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
    if visits is None:
        visits = np.zeros((lanes.rows, lanes.cols), dtype=np.int64) if base.visits is None else base.visits.copy()
        for r, c in flown:
            if 0 <= c < lanes.cols:
                visits[r, c] += 1
    if moves == 0:
        return replace(base, visits=visits)
    row, col = flown[-1]
    if 0 <= col < lanes.cols:
        previous = flown[-2][1] if moves >= 2 else (base.col if base.col is not None else lanes.outside_col(base.side))
        return LaneState(base.used + moves, row, col, EAST if col > previous else WEST, None, visits)
    in_grid = [r for r, c in flown if 0 <= c < lanes.cols]
    last = in_grid[-1] if in_grid else (base.row if base.col is not None else base.last_pass_row)
    return LaneState(base.used + moves, row, None, WEST if col < 0 else EAST, last, visits)


def state_from_track(lanes: LanesModel, track: list[tuple[int, int]], visits: np.ndarray | None = None) -> LaneState:
    """The state of a vehicle that has flown ``track`` (every cell it reported from the mission start,
    the start first; docs/bags.md "Offline replay"). Its past visits are the track's measured cells,
    raised to ``visits`` (the counts in the evidence) and capped at ``max_visits``, as a planner in
    flight counts them."""
    state = state_on_path(lanes, LanePlan(), len(track) - 1, positions=[tuple(c) for c in track[1:]])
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
