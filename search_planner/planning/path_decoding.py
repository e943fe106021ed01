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

from collections.abc import Sequence

from search_planner.model.lane_geometry import EAST, WEST, LaneGeometry

Cell = tuple[int, int]


def measuring_moves(area: LaneGeometry, cells: Sequence[Cell], end: Cell | None = None,
                    after_pass: bool = False) -> list[bool] | None:
    """Per cell of ``cells`` (the start first): whether the move into it measures it (the start:
    False); None when no reading of the cells follows the lanes. ``after_pass``: the start is the
    edge cell at which the vehicle has just ended a pass over its row (a re-plan in flight).

    The readings of the path from each edge cell on it are worked out from the path's end backwards
    (each needs only later ones), then the first reading is followed from the start: linear in
    the path's length times the rows a move between passes can span."""
    path = [tuple(c) for c in cells]
    if not path:
        return None
    return _Decoder(area, path, end).flags(after_pass)


class _Decoder:
    def __init__(self, area: LaneGeometry, path: list[Cell], end: Cell | None) -> None:
        self.area, self.path, self.n = area, path, len(path)
        # home[i]: the rest of the path after path[i] is the recovery route (or nothing, without end)
        self.home = [False] * self.n
        if end is None:
            self.home[-1] = True
        elif path[-1] == tuple(end):
            self.home[-1] = True
            for i in range(self.n - 2, -1, -1):
                if not self.home[i + 1] or area.recovery_step(path[i], end) != path[i + 1]:
                    break
                self.home[i] = True
        self.edge: dict[int, tuple | None] = {}  # the reading from edge cell path[i] just after a pass
        for i in range(self.n - 1, -1, -1):
            side = self._edge_side(i)
            if side is not None:
                self.edge[i] = self._at_edge(i, side, True)

    def _edge_side(self, i: int) -> int | None:
        row, col = self.path[i]
        if not self.area.has_run(row):
            return None
        return next((side for side in (WEST, EAST) if self.area.edge_col(row, side) == col), None)

    def _matches(self, i: int, route: list[Cell]) -> bool:
        return self.path[i + 1: i + 1 + len(route)] == route

    def _routes(self, i: int, side: int, after_pass: bool):
        """(route, row) of the moves between passes from edge cell ``path[i]`` that the path follows,
        longest first, then a pass straight from here."""
        area, row = self.area, self.path[i][0]
        first, last = area.run_rows
        found = []
        if after_pass and self._matches(i, area.uturn_route(row, side)):
            found.append((area.uturn_route(row, side), row))
        for step in (1, -1):
            route: list[Cell] = []
            to = row
            while first <= to + step <= last:
                route = route + area.step_route(to, to + step, side)
                to += step
                if not self._matches(i, route):
                    break
                found.append((route, to))
        found.sort(key=lambda option: -len(option[0]))
        if not after_pass:
            found.append(([], row))
        return found

    def _at_edge(self, i: int, side: int, after_pass: bool) -> tuple | None:
        """The reading from edge cell ``path[i]`` on ``side``: ``(moves, row, cells, exits)`` of the
        moves to the next pass, its row and length and whether it exits onto the far edge cell;
        ``("home",)`` for the recovery route (or the path's end); None if there is none."""
        for route, to in self._routes(i, side, after_pass):
            found = self._pass(i + len(route), to, side, least=1)
            if found is not None:
                return (len(route), to, *found)
        return ("home",) if self.home[i] else None

    def _pass(self, i: int, row: int, side: int, least: int, cells: list[Cell] | None = None) -> tuple | None:
        """``(cells, exits)`` of a pass over ``row`` entering from ``side`` after ``path[i]``: a full
        pass going on from the far edge cell, else the longest that the recovery route follows."""
        cells = self.area.pass_cells(row, side) if cells is None else cells
        length = 0
        while length < len(cells) and i + 1 + length < self.n and self.path[i + 1 + length] == cells[length]:
            length += 1
        exit_at = i + 1 + len(cells)
        if length == len(cells) and exit_at < self.n and self.edge.get(exit_at) is not None \
                and self.path[exit_at] == (row, self.area.edge_col(row, 1 - side)):
            return len(cells), True
        for p in range(length, least - 1, -1):
            if self.home[i + p]:
                return p, False
        return None

    def flags(self, after_pass: bool) -> list[bool] | None:
        start, area = self.path[0], self.area
        row = start[0]
        if not area.has_run(row):
            return None
        side = self._edge_side(0)
        if side is not None:
            reading = self._at_edge(0, side, after_pass)
            i = 0
        elif 0 <= start[1] < area.cols and area.survey[row, start[1]]:
            # an in-grid start (a vehicle in flight): the lead goes on in the heading of its first move
            if self.n == 1:
                return [False]
            heading = EAST if self.path[1][1] > start[1] else WEST
            ahead = [(row, c) for c in (range(start[1] + 1, int(area.run_end[row]) + 1) if heading == EAST
                                        else range(start[1] - 1, int(area.run_start[row]) - 1, -1))]
            lead = self._pass(0, row, 1 - heading, 0, ahead)
            if lead is None:
                return None
            reading, i, side = (0, row, *lead), 0, 1 - heading
        else:
            return None
        out = [False]
        while reading is not None and reading != ("home",):
            moves, row, cells, exits = reading
            out += [False] * moves + [True] * cells
            i += moves + cells
            if not exits:
                break
            out.append(False)
            i += 1
            side = 1 - side
            reading = self.edge[i]
        if reading is None:
            return None
        return out + [False] * (self.n - len(out))


def measured_along(area: LaneGeometry, cells: Sequence[Cell], end: Cell | None = None,
                   after_pass: bool | None = None) -> list[Cell] | None:
    """The cells a path (the start first) measures, in order (None: no reading follows the lanes).
    ``after_pass`` None: not known, a start just after a pass is tried second."""
    path = [tuple(c) for c in cells]
    for flag in (False, True) if after_pass is None else (after_pass,):
        flags = measuring_moves(area, path, end, flag)
        if flags is not None:
            return [cell for cell, measures in zip(path, flags, strict=True) if measures]
    return None
