"""The mowing-the-lawn baseline (docs/planning.md §Objectives decision): no optimisation.

Full passes over rows ``start, start+1, ..., rows-1``, then ``start-1, ..., 0``, then the same
order again while ``max_visits`` allows; the last pass is partial where the budget runs out. On a
survey area the rows are those with a run, flown with the area's edge moves, and with a recovery
cell the path stops (after a full or a partial pass) where one more cell would leave too little
budget for the route to it (docs/survey-areas.md).
"""

from __future__ import annotations

from search_planner.planning.lanes import LanePlan, LanesModel, LaneState, Pass, PlanError


def lawnmower_plan(model: LanesModel) -> LanePlan:
    first, last = model.area.run_rows
    order = [*range(model.start_row, last + 1), *range(model.start_row - 1, first - 1, -1)] * model.max_visits
    passes: tuple[Pass, ...] = ()
    for row in order:
        full = LanePlan((*passes, Pass(row, model.run_length(row))))
        if model.cost(full) <= model.budget:
            passes = full.passes
            continue
        for cells in range(model.run_length(row) - 1, 0, -1):
            partial = LanePlan((*passes, Pass(row, cells)))
            if model.cost(partial) <= model.budget:
                return partial
        break
    return LanePlan(passes)


def lawnmower_rest(mission: LanesModel, continuation: LanesModel, state: LaneState) -> LanePlan:
    """The rest of ``mission``'s lawnmower path from ``state`` as a plan of ``continuation``
    (docs/replanning.md: the lawnmower is not re-planned); :class:`PlanError` if ``state`` is off it."""
    from search_planner.planning.flight_state import describe, same_position, state_on_path

    full = lawnmower_plan(mission)
    total = mission.cost(full)
    if state.used > total:
        raise PlanError(f"used = {state.used}: the lawnmower path has only {total} moves")
    on_path = state_on_path(mission, full, state.used)
    if not same_position(on_path, state):
        raise PlanError(f"position: the state ({describe(state)}) is not on the lawnmower path, "
                        f"which is at {describe(on_path)}")
    rest = mission.positions(full)[state.used:]
    for first in range(len(full.passes) + 1):
        for lead in range(continuation.cells_left() + 1):
            candidate = LanePlan(full.passes[first:], lead)
            try:
                if continuation.positions(candidate) == rest:
                    return candidate
            except PlanError:
                continue
    raise PlanError(f"position: no continuation from ({describe(state)}) follows the lawnmower path")
