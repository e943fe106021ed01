"""Exhaustive enumeration of lane plans: the reference the optimiser is tested and benchmarked against.

With a start state the plans are the continuations from it (docs/replanning.md "Continuations"):
first the cells ahead of an in-grid state (``lead``), then, once its row is finished, passes. On a
survey area every pass is over a row with a run, of 1 up to the run's length cells; the model
adds the edge moves and the recovery route (docs/survey-areas.md), so this is every path the
rules allow, whatever the optimiser assumes about them.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np

from search_planner.planning.base import LanePlan, Pass, PlanError, plan_value

if TYPE_CHECKING:
    from search_planner.planning.lanes import LanesModel


def enumerate_plans(model: LanesModel) -> Iterator[LanePlan]:
    """Every feasible plan of ``model`` (the empty plan first), by depth-first search over passes."""
    counts = model.past_visits().copy()
    if model.cost(LanePlan()) <= model.remaining:
        yield LanePlan()
    left = model.cells_left()
    for lead, (r, c) in enumerate(model.lead_cells(left), start=1):
        counts[r, c] += 1
        if counts[r, c] > model.max_visits:
            return
        if model.cost(LanePlan((), lead)) <= model.remaining:
            yield LanePlan((), lead)
    yield from _extend(model, left, (), counts)


def _extend(model: LanesModel, lead: int, passes: tuple[Pass, ...], counts: np.ndarray) -> Iterator[LanePlan]:
    side = model.side_after(LanePlan(passes, lead))
    for row in range(model.rows):
        run = model.run_length(row)
        cells = model.pass_cells(row, side, run)
        for length in range(1, run + 1):
            plan = LanePlan((*passes, Pass(row, length)), lead)
            if model.cost(plan) > model.remaining:  # moves only grow along a pass (and the recovery
                break  # route shortens by at most one a cell), so no longer plan fits either
            new_counts = counts.copy()
            for r, c in cells[:length]:
                new_counts[r, c] += 1
            if new_counts.max() > model.max_visits:
                break
            yield plan
            if length == run:
                yield from _extend(model, lead, plan.passes, new_counts)


def best_plan(model: LanesModel, values: np.ndarray) -> tuple[LanePlan, float]:
    """The best plan by brute force (first found on ties)."""
    best: tuple[LanePlan, float] | None = None
    for plan in enumerate_plans(model):
        value = plan_value(model, values, plan)
        if best is None or value > best[1] + 1e-12:
            best = (plan, value)
    if best is None:
        raise PlanError(f"no plan fits the {model.remaining} moves left (the recovery cell {model.end} is too far)")
    return best
