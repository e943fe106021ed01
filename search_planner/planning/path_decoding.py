"""Which moves of a published path measure (docs/planning.md "Which poses measure").

A path message carries cells, not passes, and on a survey area an edge step re-routed through the
other row, or the recovery route, crosses survey cells without measuring them. The path is decoded
with the motion model: read as (lead,) passes, edge moves and a recovery route. Without blocked
cells next to the runs and without a recovery cell the reading is unique. Otherwise two readings
may give the same cells (a re-routed step through a one-cell run, or a short last pass whose
recovery route runs on along the run); then, deterministically, at an edge cell the longest edge
move that leads to a reading wins, and a last pass is read as long as the cells allow.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

from search_planner.model.lane_geometry import EAST, WEST, LaneGeometry

Cell = tuple[int, int]


def measuring_moves(area: LaneGeometry, cells: Sequence[Cell], end: Cell | None = None,
                    after_pass: bool = False) -> list[bool] | None:
    """Per cell of ``cells`` (the start first): whether the move into it measures it (the start:
    False); None when no reading of the cells follows the lanes. ``after_pass``: the start is the
    edge cell at which the vehicle has just ended a pass over its row (a re-plan in flight)."""
    path = [tuple(c) for c in cells]
    if not path:
        return None
    n = len(path)

    def matches(i: int, route: list[Cell]) -> bool:
        return path[i + 1: i + 1 + len(route)] == route

    def recovery(i: int) -> bool:
        if end is None:
            return i == n - 1
        try:
            route = area.recovery_route(path[i], end)
        except ValueError:
            return False
        return path[i + 1:] == route

    @functools.cache
    def at_edge(i: int, row: int, side: int, after_pass: bool) -> tuple[bool, ...] | None:
        """Flags for path[i + 1:], the vehicle on ``row``'s edge cell on ``side`` at ``path[i]``
        (``after_pass``: it has just ended a pass over ``row``, so re-running it needs the U-turn)."""
        first, last = area.run_rows
        options = []
        for to in range(first, last + 1):
            if to == row:
                if after_pass:  # only a vehicle that has just flown this row turns to re-run it
                    options.append((to, area.uturn_route(row, side)))
            else:
                options.append((to, area.transit_route(row, to, side)))
        options.sort(key=lambda o: -len(o[1]))
        if not after_pass:
            options.append((row, []))  # a pass straight from here
        for to, route in options:
            if not matches(i, route):
                continue
            rest = along(i + len(route), to, side)
            if rest is not None:
                return (False,) * len(route) + rest
        return (False,) * (n - 1 - i) if recovery(i) else None

    def along(i: int, row: int, side: int) -> tuple[bool, ...] | None:
        """Flags for path[i + 1:], a pass over ``row`` entering from ``side`` after ``path[i]``."""
        cells = area.pass_cells(row, side)
        length = 0
        while length < len(cells) and i + 1 + length < n and path[i + 1 + length] == cells[length]:
            length += 1
        return finish(i, row, side, length, len(cells))

    def finish(i: int, row: int, side: int, length: int, run: int, least: int = 1) -> tuple[bool, ...] | None:
        """A pass that can measure up to ``length`` cells after ``path[i]`` (``run`` in all), at
        least ``least``."""
        if length == run and i + 1 + run < n:
            far = 1 - side
            if path[i + 1 + run] == (row, area.edge_col(row, far)):
                rest = at_edge(i + 1 + run, row, far, True)
                if rest is not None:
                    return (True,) * run + (False,) + rest
        for p in range(length, least - 1, -1):
            if recovery(i + p):
                return (True,) * p + (False,) * (n - 1 - i - p)
        return None

    start = path[0]
    row = start[0]
    if not area.has_run(row):
        return None
    for side in (WEST, EAST):
        if start[1] == area.edge_col(row, side):
            flags = at_edge(0, row, side, after_pass)
            return None if flags is None else [False, *flags]
    if not (0 <= start[1] < area.cols and area.survey[row, start[1]]):
        return None
    # an in-grid start (a vehicle in flight): the lead goes on in the heading of the first move
    if n == 1:
        return [False]
    side = EAST if path[1][1] > start[1] else WEST
    ahead = [(row, c) for c in (range(start[1] + 1, int(area.run_end[row]) + 1) if side == EAST
                                else range(start[1] - 1, int(area.run_start[row]) - 1, -1))]
    length = 0
    while length < len(ahead) and 1 + length < n and path[1 + length] == ahead[length]:
        length += 1
    entering = WEST if side == EAST else EAST
    flags = finish(0, row, entering, length, len(ahead), least=0)
    return None if flags is None else [False, *flags]
