"""Readable output of ``search-planner plan``: the passes and an ASCII map over the prior."""

from __future__ import annotations

from search_planner.model.scenario import Scenario
from search_planner.model.units import moves_text
from search_planner.planning.flight_state import describe
from search_planner.planning.lanes import WEST
from search_planner.planning.plan_accuracy import MeanAccuracy
from search_planner.planning.planner import PlanResult

MAP_CELLS = 25  # the ASCII map up to this many rows and columns, as the figures' per-cell labels
NON_SURVEY, BLOCKED = "-", "#"  # map marks of an unmeasured cell off the survey area (docs/survey-areas.md)


def format_plan(scenario: Scenario, result: PlanResult, accuracy: MeanAccuracy | None = None) -> str:
    if getattr(result, "fleet", None) is not None:
        return format_fleet(scenario, result, accuracy)
    lanes = result.lanes
    lines = [
        f"{result.vehicle} / {result.method} on {scenario.name}: cost {result.cost} of budget {lanes.budget}, "
        f"objective {result.objective:.6f}, {'proven optimal' if result.optimal else 'not optimised'}, "
        f"{result.seconds * 1e3:.1f} ms",
        f"length: {moves_text(scenario, result.cost)} of a budget of {moves_text(scenario, lanes.budget)}",
        f"start: row {lanes.start_row}, {'west' if lanes.start_side == WEST else 'east'} side",
    ]
    if accuracy is not None:
        lines.insert(2, f"anticipated {accuracy.line()}")
    if lanes.state is not None:
        lines.append(f"in flight from {describe(lanes.state)}: {lanes.remaining} moves left; "
                     f"map shows the further visits")
        if result.plan.lead:
            lines.append(f"  first: {result.plan.lead} more cells of the current pass")
    for index, (p, side) in enumerate(zip(result.plan.passes, lanes.entering_sides(result.plan), strict=True), 1):
        heading = "west -> east" if side == WEST else "east -> west"
        kind = "full" if p.cells == scenario.geometry.run_length(p.row) else f"partial, {p.cells} cells"
        lines.append(f"  pass {index}: row {p.row}, {heading} ({kind})")
    if not result.plan.passes:
        lines.append("  (no passes)")
    counts = result.visit_counts()
    lines.append("")
    if _map_left_out(scenario, lines):
        return "\n".join(lines)
    lines.append("map (region:visits, '.' = not measured; row 0 at the bottom, as in the map frame):")
    marks = cell_marks(scenario)
    if scenario.lanes is not None:
        lines[-1] = lines[-1][:-1] + f"; '{NON_SURVEY}' = not a survey cell, '{BLOCKED}' = blocked (no-go)):"
    width = max(len(name) for name in scenario.region_names) + 2
    for r in range(scenario.rows - 1, -1, -1):
        cells = []
        for c in range(scenario.cols):
            label = scenario.region_names[r * scenario.cols + c]
            visits = str(counts[r, c]) if counts[r, c] else marks[r][c]
            cells.append(f"{label}:{visits}".ljust(width))
        lines.append(f"{r:>3d} " + " ".join(cells))
    return "\n".join(lines)


def cell_marks(scenario: Scenario) -> list[list[str]]:
    """Per cell what an unmeasured cell shows on the map: ``.``, or ``-`` / ``#`` off the survey area."""
    geometry = scenario.geometry
    survey, blocked = geometry.survey, geometry.blocked_grid()
    return [[BLOCKED if blocked[r, c] else "." if survey[r, c] else NON_SURVEY for c in range(scenario.cols)]
            for r in range(scenario.rows)]


def format_fleet(scenario: Scenario, result: PlanResult, accuracy: MeanAccuracy | None = None) -> str:
    """A fleet plan (docs/fleets.md): each vehicle's band, cost and passes, and the map with each
    row's vehicle (the band it lies in) on its right."""
    fleet = result.fleet
    lines = [f"fleet of {len(fleet.vehicles)} / {result.method} on {scenario.name}: objective "
             f"{result.objective:.6f}, {'proven optimal' if result.optimal else 'not optimised'}, "
             f"{result.seconds * 1e3:.1f} ms, {fleet.optimisations} band optimisations"]
    if accuracy is not None:
        lines.append(f"anticipated {accuracy.line()}")
    owner = {}
    for v in fleet.vehicles:
        band = "no band" if v.band is None else f"band rows {v.band[0]}..{v.band[1]}"
        start = f"row {v.lanes.start_row}, {'west' if v.lanes.start_side == WEST else 'east'} side"
        lines.append(f"{v.name}: {band}, cost {v.lanes.cost(v.plan)} of budget {v.lanes.budget}, start {start}, "
                     f"{len(v.plan.passes)} passes")
        for p in v.plan.passes:
            lines.append(f"  pass: row {p.row}" + ("" if p.cells == scenario.geometry.run_length(p.row)
                                                   else f" (partial, {p.cells} cells)"))
        if v.band is not None:
            owner.update(dict.fromkeys(range(v.band[0], v.band[1] + 1), v.name))
    if max(scenario.rows, scenario.cols) > MAP_CELLS:
        return "\n".join([*lines, "", _map_left_out_line(scenario)])
    counts, marks = result.visit_counts(), cell_marks(scenario)
    rows = ["".join(str(counts[r, c]) if counts[r, c] else marks[r][c] for c in range(scenario.cols))
            for r in range(scenario.rows)]
    lines += ["", "map (visits, '.' = not measured; the row's vehicle on the right; row 0 at the bottom):"]
    lines += [f"{r:>3d} {rows[r]}  {owner.get(r, '')}" for r in range(scenario.rows - 1, -1, -1)]
    return "\n".join(lines)


def _map_left_out(scenario: Scenario, lines: list[str]) -> bool:
    """Whether the grid is too large for a terminal map (then ``lines`` says so)."""
    if max(scenario.rows, scenario.cols) <= MAP_CELLS:
        return False
    lines.append(_map_left_out_line(scenario))
    return True


def _map_left_out_line(scenario: Scenario) -> str:
    return f"map left out: {scenario.rows}x{scenario.cols} cells do not fit a terminal (--figure FILE draws it)"
