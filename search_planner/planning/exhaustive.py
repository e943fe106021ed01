"""Exhaustive enumeration of lane plans: the reference the optimiser is tested and benchmarked against."""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np

from search_planner.planning.base import LanePlan, Pass, plan_value

if TYPE_CHECKING:
    from search_planner.planning.lanes import LanesModel


def enumerate_plans(model: LanesModel) -> Iterator[LanePlan]:
    """Every feasible plan of ``model`` (the empty plan first), by depth-first search over passes."""
    yield LanePlan()
    yield from _extend(model, (), np.zeros((model.rows, model.cols), dtype=np.int64))


def _extend(model: LanesModel, passes: tuple[Pass, ...], counts: np.ndarray) -> Iterator[LanePlan]:
    side = model.entering_sides(LanePlan((*passes, Pass(0, model.cols))))[-1]
    for row in range(model.rows):
        cells = model.pass_cells(row, side, model.cols)
        for length in range(1, model.cols + 1):
            plan = LanePlan((*passes, Pass(row, length)))
            if model.cost(plan) > model.budget:
                break
            new_counts = counts.copy()
            for r, c in cells[:length]:
                new_counts[r, c] += 1
            if new_counts.max() > model.max_visits:
                break
            yield plan
            if length == model.cols:
                yield from _extend(model, plan.passes, new_counts)


def best_plan(model: LanesModel, values: np.ndarray) -> tuple[LanePlan, float]:
    """The best plan by brute force (first found on ties)."""
    best: tuple[LanePlan, float] | None = None
    for plan in enumerate_plans(model):
        value = plan_value(model, values, plan)
        if best is None or value > best[1] + 1e-12:
            best = (plan, value)
    assert best is not None
    return best
