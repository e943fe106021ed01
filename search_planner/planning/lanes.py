"""The ``lanes`` motion model of a side-scan AUV (docs/planning.md §Motion, paper §VII).

A plan is a sequence of passes over rows. A full pass enters a row from the side the vehicle is
on, measures every cell once and steps onto the far outside cell; between passes the vehicle
moves along the outside column (``|r - r'|`` moves; a U-turn of 2 to re-run the same row). Only
the last pass may be partial, and a path ends at its last measured cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from search_planner.model.scenario import Mission, Scenario
from search_planner.planning.base import LanePlan, MotionModel, Pass, PlanError, plan_value
from search_planner.planning.lane_optimizer import Solution, optimise_lanes

__all__ = ["EAST", "WEST", "LanePlan", "LanesModel", "MotionModel", "Pass", "PlanError", "plan_value"]

WEST, EAST = 0, 1
SIDE_INDEX = {"west": WEST, "east": EAST}


@dataclass(frozen=True)
class LanesModel:
    """§4 for one mission: grid size, start outside cell, budget and visit cap."""

    rows: int
    cols: int
    start_row: int
    start_side: int
    budget: int
    max_visits: int

    @classmethod
    def for_mission(cls, scenario: Scenario, mission: Mission) -> LanesModel:
        return cls(scenario.rows, scenario.cols, mission.start_row, SIDE_INDEX[mission.start_side],
                   mission.budget, mission.max_visits)

    # ------------------------------------------------------------------ geometry

    def outside_col(self, side: int) -> int:
        return -1 if side == WEST else self.cols

    def entering_sides(self, plan: LanePlan) -> list[int]:
        """The side each pass enters from: full passes alternate the side."""
        sides, side = [], self.start_side
        for p in plan.passes:
            sides.append(side)
            if p.cells == self.cols:
                side = 1 - side
        return sides

    def pass_cells(self, row: int, side: int, cells: int) -> list[tuple[int, int]]:
        """The cells a pass entering ``row`` from ``side`` measures, in order."""
        cols = range(cells) if side == WEST else range(self.cols - 1, self.cols - 1 - cells, -1)
        return [(row, c) for c in cols]

    def _transit(self, row: int, to_row: int, side: int, first: bool) -> list[tuple[int, int]]:
        """Outside-column moves from ``row`` to ``to_row``: direct, or a U-turn of 2 to re-run a row."""
        col = self.outside_col(side)
        if row == to_row:
            if first:
                return []
            if self.rows == 1:
                return [(row, col), (row, col)]
            via = row + 1 if row + 1 < self.rows else row - 1
            return [(via, col), (row, col)]
        step = 1 if to_row > row else -1
        return [(r, col) for r in range(row + step, to_row + step, step)]

    def positions(self, plan: LanePlan) -> list[tuple[int, int]]:
        """Every position after the start, outside cells included (docs/cli.md ``positions``)."""
        out: list[tuple[int, int]] = []
        row, side = self.start_row, self.start_side
        for index, p in enumerate(plan.passes):
            out += self._transit(row, p.row, side, first=index == 0)
            out += self.pass_cells(p.row, side, p.cells)
            row = p.row
            if p.cells == self.cols and index < len(plan.passes) - 1:
                side = 1 - side
                out.append((row, self.outside_col(side)))
        return out

    def measured(self, plan: LanePlan) -> list[tuple[int, int]]:
        """The measured cells in order, with repeats."""
        out: list[tuple[int, int]] = []
        for p, side in zip(plan.passes, self.entering_sides(plan), strict=True):
            out += self.pass_cells(p.row, side, p.cells)
        return out

    def visit_counts(self, plan: LanePlan) -> np.ndarray:
        counts = np.zeros((self.rows, self.cols), dtype=np.int64)
        for r, c in self.measured(plan):
            counts[r, c] += 1
        return counts

    def cost(self, plan: LanePlan) -> int:
        """Number of moves: every move costs 1."""
        return len(self.positions(plan))

    def validate(self, plan: LanePlan) -> None:
        """Raise :class:`PlanError` unless the plan is feasible for this mission."""
        for index, p in enumerate(plan.passes):
            if not 0 <= p.row < self.rows:
                raise PlanError(f"pass {index}: row {p.row} outside 0..{self.rows - 1}")
            if not 1 <= p.cells <= self.cols:
                raise PlanError(f"pass {index}: {p.cells} cells, must be 1..{self.cols}")
            if p.cells < self.cols and index != len(plan.passes) - 1:
                raise PlanError(f"pass {index}: only the last pass may be partial")
        cost = self.cost(plan)
        if cost > self.budget:
            raise PlanError(f"cost {cost} exceeds the budget {self.budget}")
        most = int(self.visit_counts(plan).max(initial=0))
        if most > self.max_visits:
            raise PlanError(f"a cell is measured {most} times, max_visits = {self.max_visits}")

    def optimise(self, values: np.ndarray) -> Solution:
        """The proven-optimal plan for per-cell values ``values[r, c, k]`` (see :mod:`lane_optimizer`)."""
        return optimise_lanes(self, values)

    # ------------------------------------------------------------------ map frame

    def waypoints(self, plan: LanePlan, scenario: Scenario) -> list[tuple[float, float, float]]:
        """``(x, y, yaw)`` of the start and of every position, at cell centres (docs/ros.md).

        yaw is the heading of the move into the pose (0 east, pi west, +-pi/2 along the outside
        column); a move in place keeps the previous heading; the start takes the first move's.
        """
        cells = [(self.start_row, self.outside_col(self.start_side)), *self.positions(plan)]
        yaws: list[float] = []
        for (r0, c0), (r1, c1) in zip(cells, cells[1:], strict=False):
            if (r0, c0) == (r1, c1):
                yaws.append(yaws[-1] if yaws else self._inward_yaw())
            else:
                yaws.append(math.atan2(r1 - r0, c1 - c0))
        yaws.insert(0, yaws[0] if yaws else self._inward_yaw())
        return [(*scenario.cell_centre(r, c), yaw) for (r, c), yaw in zip(cells, yaws, strict=True)]

    def _inward_yaw(self) -> float:
        return 0.0 if self.start_side == WEST else math.pi
