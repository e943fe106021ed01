"""The mowing-the-lawn baseline (docs/planning.md §Objectives decision): no optimisation.

Full passes over rows ``start, start+1, ..., rows-1``, then ``start-1, ..., 0``, then the same
order again while ``max_visits`` allows; the last pass is partial where the budget runs out.
"""

from __future__ import annotations

from search_planner.planning.lanes import LanePlan, LanesModel, Pass


def lawnmower_plan(model: LanesModel) -> LanePlan:
    order = [*range(model.start_row, model.rows), *range(model.start_row - 1, -1, -1)] * model.max_visits
    passes: tuple[Pass, ...] = ()
    for row in order:
        full = LanePlan((*passes, Pass(row, model.cols)))
        if model.cost(full) <= model.budget:
            passes = full.passes
            continue
        for cells in range(model.cols - 1, 0, -1):
            partial = LanePlan((*passes, Pass(row, cells)))
            if model.cost(partial) <= model.budget:
                return partial
        break
    return LanePlan(passes)
