"""The ``lanes`` motion model of a side-scan AUV (docs/planning.md §Motion, paper §VII), on a
survey area's runs (docs/survey-areas.md; the whole rectangle without an area).

A plan is a sequence of passes over rows. A full pass enters a row's run from the edge cell on the
vehicle's side, measures the run's cells once and steps onto the far edge cell; between passes the
vehicle follows the area's edge (:class:`~search_planner.model.lane_geometry.LaneGeometry`: edge
steps between adjacent rows, a U-turn to re-run the same row). Only the last pass may be partial;
a path ends at its last measured cell, or, with a recovery cell ``end``, flies on to it.

A model may start from a :class:`LaneState` (a vehicle in flight, docs/replanning.md
"Continuations"); every method then speaks of the continuation from that state.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from search_planner.model.lane_geometry import LaneGeometry
from search_planner.model.scenario import Mission, Scenario
from search_planner.planning.base import LanePlan, MotionModel, Pass, PlanError, plan_value
from search_planner.planning.heap import freed_memory_kept
from search_planner.planning.lane_optimizer import Solution, optimise_lanes
from search_planner.planning.threads import THREADED_ROW_WORK

__all__ = ["EAST", "WEST", "LanePlan", "LaneState", "LanesModel", "MotionModel", "Pass", "PlanError",
           "plan_value"]

WEST, EAST = 0, 1
SIDE_INDEX = {"west": WEST, "east": EAST}


@dataclass(frozen=True)
class LaneState:
    """Where a vehicle is mid-mission: after `used` moves, at an outside cell (col is None) on
    `side`, or at in-grid cell (row, col) it has just measured, heading `side` (EAST: towards
    col + 1). `visits[r, c]` = past visits that count against max_visits (None = none)."""

    used: int = 0
    row: int = 0
    col: int | None = None
    side: int = WEST
    last_pass_row: int | None = None  # outside positions only; None before any pass
    visits: np.ndarray | None = None  # [rows, cols] int

    def _key(self) -> tuple:
        visits = None if self.visits is None else (np.shape(self.visits), np.asarray(self.visits).tobytes())
        return self.used, self.row, self.col, self.side, self.last_pass_row, visits

    def __eq__(self, other: object) -> bool:
        return isinstance(other, LaneState) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())


@dataclass(frozen=True)
class LanesModel:
    """The lanes motion model (docs/planning.md §Motion) for one mission: grid size, start edge
    cell, budget and visit cap; with ``state``, the continuation of that mission from a vehicle's
    state (docs/replanning.md "Continuations"); ``geometry`` the survey area's runs (None: the whole
    rectangle) and ``end`` the recovery cell (None: the path ends at its last measured cell).

    Rebuild a model with :func:`dataclasses.replace`, never from its fields by position."""

    rows: int
    cols: int
    start_row: int
    start_side: int
    budget: int
    max_visits: int
    state: LaneState | None = None
    geometry: LaneGeometry | None = None
    end: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        if self.state is not None:
            self._check_state(self.state)

    @classmethod
    def for_mission(cls, scenario: Scenario, mission: Mission) -> LanesModel:
        """The mission's lanes; a visit cap above the budget is the budget (a path of ``budget`` moves
        visits a cell at most that often, so no plan changes, and the DP's visit axis stays small)."""
        return cls(scenario.rows, scenario.cols, mission.start_row, SIDE_INDEX[mission.start_side],
                   mission.budget, min(mission.max_visits, max(mission.budget, 1)), None,
                   None if scenario.lanes is None or scenario.lanes.is_full else scenario.lanes,
                   None if mission.end is None else tuple(mission.end))

    def continuation(self, state: LaneState) -> LanesModel:
        """The same mission, continued from ``state``."""
        return dataclasses.replace(self, state=state)

    @property
    def area(self) -> LaneGeometry:
        """The runs the passes fly (the whole rectangle without a survey area)."""
        return LaneGeometry.full(self.rows, self.cols) if self.geometry is None else self.geometry

    def _check_state(self, state: LaneState) -> None:
        if not 0 <= state.used <= self.budget:
            raise PlanError(f"state: used {state.used} outside 0..{self.budget} (the budget)")
        if not 0 <= state.row < self.rows:
            raise PlanError(f"state: row {state.row} outside 0..{self.rows - 1}")
        if not self.area.has_run(state.row):
            raise PlanError(f"state: row {state.row} has no survey cell (off the lanes)")
        first, last = int(self.area.run_start[state.row]), int(self.area.run_end[state.row])
        if state.col is not None and not first <= state.col <= last:
            raise PlanError(f"state: col {state.col} outside {first}..{last} (row {state.row}'s survey cells)")
        if state.side not in (WEST, EAST):
            raise PlanError(f"state: side {state.side} is neither WEST ({WEST}) nor EAST ({EAST})")
        if state.last_pass_row is not None and not 0 <= state.last_pass_row < self.rows:
            raise PlanError(f"state: last_pass_row {state.last_pass_row} outside 0..{self.rows - 1}")
        if state.visits is not None:
            visits = np.asarray(state.visits)
            if visits.shape != (self.rows, self.cols):
                raise PlanError(f"state: visits has shape {visits.shape}, expected {(self.rows, self.cols)}")
            if visits.min(initial=0) < 0 or visits.max(initial=0) > self.max_visits:
                raise PlanError(f"state: visits must lie in 0..{self.max_visits} (max_visits)")

    # ------------------------------------------------------------------ the state

    @property
    def remaining(self) -> int:
        """Moves left: the budget minus the state's ``used``."""
        return self.budget - (self.state.used if self.state is not None else 0)

    def past_visits(self) -> np.ndarray:
        """Visits before the state that count against ``max_visits`` ``[rows, cols]``."""
        if self.state is None or self.state.visits is None:
            return np.zeros((self.rows, self.cols), dtype=np.int64)
        return np.asarray(self.state.visits, dtype=np.int64)

    @property
    def in_grid(self) -> bool:
        return self.state is not None and self.state.col is not None

    def cells_left(self) -> int:
        """Cells an in-grid state's pass has still ahead of it in its run (0 for outside states)."""
        if not self.in_grid:
            return 0
        row = self.state.row
        if self.state.side == EAST:
            return int(self.area.run_end[row]) - self.state.col
        return self.state.col - int(self.area.run_start[row])

    def lead_cells(self, lead: int) -> list[tuple[int, int]]:
        """The first ``lead`` cells ahead of an in-grid state, in order."""
        if not self.in_grid:
            return []
        step = 1 if self.state.side == EAST else -1
        return [(self.state.row, self.state.col + step * i) for i in range(1, lead + 1)]

    def origin(self) -> tuple[int, int, bool]:
        """(row, side, U-turn needed to re-run that row) of the edge cell the passes start from."""
        if self.state is None:
            return self.start_row, self.start_side, False
        # in-grid: after the lead's exit move the vehicle is on the far edge cell of its row
        row, side = self.state.row, self.state.side
        return row, side, self.in_grid or self.state.last_pass_row == row

    def start_cell(self) -> tuple[int, int]:
        """The cell the plan starts at: the mission's start or the state's position."""
        if self.in_grid:
            return self.state.row, self.state.col
        row, side, _ = self.origin()
        return row, self.edge_col(row, side)

    # ------------------------------------------------------------------ geometry

    def edge_col(self, row: int, side: int) -> int:
        """The column of ``row``'s edge cell on ``side`` (the outside column on the rectangle)."""
        return self.area.edge_col(row, side)

    def run_length(self, row: int) -> int:
        """Cells a full pass over ``row`` measures."""
        return self.area.run_length(row)

    def side_after(self, plan: LanePlan) -> int:
        """The side the vehicle is on after ``plan``'s passes: full passes alternate the side."""
        side = self.origin()[1]
        for p in plan.passes:
            if p.cells == self.run_length(p.row):
                side = 1 - side
        return side

    def entering_sides(self, plan: LanePlan) -> list[int]:
        """The side each pass enters from."""
        return [self.side_after(LanePlan(plan.passes[:i])) for i in range(len(plan.passes))]

    def pass_cells(self, row: int, side: int, cells: int) -> list[tuple[int, int]]:
        """The cells a pass entering ``row`` from ``side`` measures, in order."""
        return self.area.pass_cells(row, side, cells)

    def _transit(self, row: int, to_row: int, side: int, first: bool) -> list[tuple[int, int]]:
        """Edge moves from ``row`` to ``to_row``: row by row, or a U-turn to re-run a row."""
        if row == to_row:
            return [] if first else self.area.uturn_route(row, side)
        return self.area.transit_route(row, to_row, side)

    def _moves(self, plan: LanePlan) -> list[tuple[int, int]]:
        """The positions of the lead and the passes (the recovery route left out)."""
        out: list[tuple[int, int]] = self.lead_cells(plan.lead)
        row, side, uturn = self.origin()
        if plan.passes and self.in_grid:
            out.append((row, self.edge_col(row, side)))  # the lead's exit move
        for index, p in enumerate(plan.passes):
            out += self._transit(row, p.row, side, first=index == 0 and not uturn)
            out += self.pass_cells(p.row, side, p.cells)
            row = p.row
            if p.cells == self.run_length(row) and index < len(plan.passes) - 1:
                side = 1 - side
                out.append((row, self.edge_col(row, side)))
        return out

    def positions(self, plan: LanePlan) -> list[tuple[int, int]]:
        """Every position after the start (or the state's position), edge cells and the recovery
        route to ``end`` included (docs/cli.md ``positions``)."""
        out = self._moves(plan)
        if self.end is not None:
            out += self.area.recovery_route(out[-1] if out else self.start_cell(), self.end)
        return out

    def recovery_moves(self, plan: LanePlan) -> int:
        """Moves of the recovery route that ends ``plan`` (0 without ``end``)."""
        if self.end is None:
            return 0
        moves = self._moves(plan)
        return self.area.recovery_cost(moves[-1] if moves else self.start_cell(), self.end)

    def measured(self, plan: LanePlan) -> list[tuple[int, int]]:
        """The measured cells in order, with repeats (the continuation's only, with a state)."""
        out: list[tuple[int, int]] = self.lead_cells(plan.lead)
        for p, side in zip(plan.passes, self.entering_sides(plan), strict=True):
            out += self.pass_cells(p.row, side, p.cells)
        return out

    def measuring(self, plan: LanePlan) -> list[bool]:
        """Per position of :meth:`positions`: whether the move into it measures that cell (only
        moves along a pass do; edge moves and the recovery route never, docs/planning.md §Motion)."""
        flags = [True] * plan.lead
        row, side, uturn = self.origin()
        if plan.passes and self.in_grid:
            flags.append(False)
        for index, p in enumerate(plan.passes):
            flags += [False] * len(self._transit(row, p.row, side, first=index == 0 and not uturn))
            flags += [True] * p.cells
            row = p.row
            if p.cells == self.run_length(row) and index < len(plan.passes) - 1:
                side = 1 - side
                flags.append(False)
        return flags + [False] * (self.cost(plan) - len(flags))

    def visit_counts(self, plan: LanePlan) -> np.ndarray:
        """New visits per cell ``[rows, cols]`` (past visits of a state not included)."""
        counts = np.zeros((self.rows, self.cols), dtype=np.int64)
        for r, c in self.measured(plan):
            counts[r, c] += 1
        return counts

    def cost(self, plan: LanePlan) -> int:
        """Number of moves: every move costs 1."""
        return len(self.positions(plan))

    def validate(self, plan: LanePlan) -> None:
        """Raise :class:`PlanError` unless the plan is feasible for this mission (or continuation)."""
        left = self.cells_left()
        if not 0 <= plan.lead <= left:
            where = "an outside state" if not self.in_grid else "this state"
            raise PlanError(f"lead {plan.lead} outside 0..{left} (cells left in the row from {where})")
        if plan.passes and plan.lead < left:
            raise PlanError(f"lead {plan.lead} leaves the row unfinished ({left} cells left) before a pass")
        for index, p in enumerate(plan.passes):
            if not 0 <= p.row < self.rows:
                raise PlanError(f"pass {index}: row {p.row} outside 0..{self.rows - 1}")
            if not self.area.has_run(p.row):
                raise PlanError(f"pass {index}: row {p.row} has no survey cell")
            if not 1 <= p.cells <= self.run_length(p.row):
                raise PlanError(f"pass {index}: {p.cells} cells, must be 1..{self.run_length(p.row)}")
            if p.cells < self.run_length(p.row) and index != len(plan.passes) - 1:
                raise PlanError(f"pass {index}: only the last pass may be partial")
        if self.end is not None and self.recovery_moves(plan) < 0:
            raise PlanError(f"end: the recovery cell {self.end} cannot be reached over unblocked cells")
        cost = self.cost(plan)
        if cost > self.remaining:
            left_note = "" if self.state is None else f" left ({self.budget} - {self.state.used} used)"
            raise PlanError(f"cost {cost} exceeds the budget{left_note} {self.remaining}")
        most = int((self.past_visits() + self.visit_counts(plan)).max(initial=0))
        if most > self.max_visits:
            raise PlanError(f"a cell is measured {most} times, max_visits = {self.max_visits}")

    def optimise(self, values: np.ndarray) -> Solution:
        """The proven-optimal plan (or continuation) for per-cell values ``values[r, c, k]``,
        ``k`` = further visits (see :mod:`lane_optimizer`); a large DP keeps the memory it frees
        until it is done (:mod:`.heap`)."""
        with freed_memory_kept(large=self.cols * (self.budget + 1) >= THREADED_ROW_WORK):
            return optimise_lanes(self, values)

    # ------------------------------------------------------------------ map frame

    def waypoints(self, plan: LanePlan, scenario: Scenario) -> list[tuple[float, float, float]]:
        """``(x, y, yaw)`` of the start (or the state's position) and of every position, at the
        (rotated) cell centres, in the map frame (docs/ros.md).

        yaw is the heading of the move into the pose in the map frame (the grid's heading plus the
        grid rotation: 0 along the columns, pi against them, +-pi/2 along the edge); a move in place
        keeps the previous heading; the start takes the first move's.
        """
        cells = [self.start_cell(), *self.positions(plan)]
        yaws: list[float] = []
        for (r0, c0), (r1, c1) in zip(cells, cells[1:], strict=False):
            if (r0, c0) == (r1, c1):
                yaws.append(yaws[-1] if yaws else self._inward_yaw())
            else:
                yaws.append(math.atan2(r1 - r0, c1 - c0))
        yaws.insert(0, yaws[0] if yaws else self._inward_yaw())
        turn = math.radians(scenario.rotation)
        return [(*scenario.cell_centre(r, c), _wrap(yaw + turn)) for (r, c), yaw in zip(cells, yaws, strict=True)]

    def _inward_yaw(self) -> float:
        """Into the run from an edge cell; along the heading from an in-grid state."""
        if self.in_grid:
            return 0.0 if self.state.side == EAST else math.pi
        return 0.0 if self.origin()[1] == WEST else math.pi


def _wrap(angle: float) -> float:
    """``angle`` in ``(-pi, pi]`` (exactly ``angle`` when it already lies there)."""
    if -math.pi < angle <= math.pi:
        return angle
    return math.pi - (math.pi - angle) % (2 * math.pi)
