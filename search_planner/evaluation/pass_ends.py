"""Where a planned path completes its first pass: the points at which a vehicle re-plans in flight
(docs/replanning.md "Monte Carlo with re-planning")."""

from __future__ import annotations

from search_planner.planning.path_tracking import path_measures
from search_planner.planning.planner import PlanResult


def first_pass_end(result: PlanResult, positions: list[tuple[int, int]] | None = None) -> int:
    """Moves up to the end of the first completed pass of ``result``'s path (its ``positions``):
    the move that steps off the run onto the far edge cell, the path going on; the whole path if it
    completes no pass before its last (which the recovery route, if any, follows)."""
    positions = result.positions if positions is None else positions
    measuring = path_measures(result.lanes, result.plan)
    last = max((t for t, m in enumerate(measuring) if m), default=0)
    return next((t for t in range(1, last) if measuring[t - 1] and not measuring[t]), len(positions))
