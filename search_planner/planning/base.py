"""What every motion model shares: plans as passes, the plan error, the motion-model interface.

A new motion model (e.g. 4-connected moves) implements :class:`MotionModel`, including its own
``optimise``; planners and nodes only call these methods (docs/planning.md, "Motion model").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from search_planner.model.scenario import Scenario


class PlanError(ValueError):
    """A plan that breaks the motion model or the mission's limits; the message says which."""


@dataclass(frozen=True)
class Pass:
    """One pass over ``row`` measuring its first ``cells`` cells from the entering side."""

    row: int
    cells: int


@dataclass(frozen=True)
class LanePlan:
    """A sequence of passes; every pass but the last is full.

    ``lead`` is for continuations from an in-grid state only: the cells measured first, going on
    along the pass the vehicle is on (docs/replanning.md, "Continuations").
    """

    passes: tuple[Pass, ...] = ()
    lead: int = 0


class MotionModel(Protocol):
    """What planners and nodes need from a motion model."""

    rows: int
    cols: int
    budget: int
    max_visits: int

    def optimise(self, values: np.ndarray): ...

    def waypoints(self, plan: LanePlan, scenario: Scenario) -> list[tuple[float, float, float]]: ...

    def positions(self, plan: LanePlan) -> list[tuple[int, int]]: ...

    def measured(self, plan: LanePlan) -> list[tuple[int, int]]: ...

    def measuring(self, plan: LanePlan) -> list[bool]: ...

    def start_cell(self) -> tuple[int, int]: ...

    def visit_counts(self, plan: LanePlan) -> np.ndarray: ...

    def cost(self, plan: LanePlan) -> int: ...

    def validate(self, plan: LanePlan) -> None: ...


def plan_value(model: MotionModel, values: np.ndarray, plan: LanePlan) -> float:
    """``sum_i g_i(k_i)`` of a plan."""
    counts = model.visit_counts(plan)
    return float(np.take_along_axis(values, counts[..., None], axis=-1).sum())
