"""Where the lanes run in a survey area: per-row runs of survey cells, the edge cells the vehicle
turns on, the edge-following moves between rows and the recovery route (docs/survey-areas.md).

Cells are ``(row, col)`` with ``col`` in ``-1 .. cols`` (columns ``-1`` and ``cols`` are the outside
cells of the rectangle). The whole rectangle is the special case in which every run is the whole
row and every edge cell is an outside cell; then every route here is the rectangle's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

__all__ = ["EAST", "WEST", "GeometryError", "LaneGeometry"]

WEST, EAST = 0, 1
Cell = tuple[int, int]


class GeometryError(ValueError):
    """Survey geometry the lanes cannot fly; the message says where (the caller names the key)."""


@dataclass(frozen=True, eq=False)
class LaneGeometry:
    """Runs ``run_start[r] .. run_end[r]`` (``-1`` for a row without a run) and the blocked cells
    ``blocked[r, c + 1]`` for ``c`` in ``-1 .. cols``."""

    rows: int
    cols: int
    run_start: np.ndarray  # [rows] int, a_r (-1: no run)
    run_end: np.ndarray  # [rows] int, b_r (-1: no run)
    blocked: np.ndarray  # [rows, cols + 2] bool
    _recovery: dict = field(default_factory=dict, repr=False, compare=False)

    def _key(self) -> tuple:
        return (self.rows, self.cols, np.asarray(self.run_start).tobytes(), np.asarray(self.run_end).tobytes(),
                np.asarray(self.blocked).tobytes())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, LaneGeometry) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    # ------------------------------------------------------------------ construction

    @classmethod
    def full(cls, rows: int, cols: int) -> LaneGeometry:
        """The whole rectangle: every row one run ``0 .. cols - 1``, nothing blocked."""
        return _full(rows, cols)

    @classmethod
    def _rectangle(cls, rows: int, cols: int) -> LaneGeometry:
        return cls(rows, cols, np.zeros(rows, dtype=np.int64), np.full(rows, cols - 1, dtype=np.int64),
                   np.zeros((rows, cols + 2), dtype=bool))

    @classmethod
    def from_masks(cls, survey: np.ndarray, blocked: np.ndarray) -> LaneGeometry:
        """Runs from a ``[rows, cols]`` survey mask and a ``[rows, cols + 2]`` blocked mask: each row's
        survey cells must be one run, rows with a run consecutive; a run whose edge cell is blocked
        gives up that end cell until its edge cell is free. Raises :class:`GeometryError`."""
        survey = np.asarray(survey, dtype=bool)
        blocked = np.asarray(blocked, dtype=bool)
        rows, cols = survey.shape
        if blocked.shape != (rows, cols + 2):
            raise GeometryError(f"blocked mask has shape {blocked.shape}, expected {(rows, cols + 2)}")
        start = np.full(rows, -1, dtype=np.int64)
        end = np.full(rows, -1, dtype=np.int64)
        for r in range(rows):
            cells = np.flatnonzero(survey[r] & ~blocked[r, 1:-1])
            if cells.size == 0:
                continue
            if cells[-1] - cells[0] + 1 != cells.size:
                gap = int(cells[np.flatnonzero(np.diff(cells) > 1)[0]]) + 1
                raise GeometryError(f"row {r} has two runs of survey cells (a gap at column {gap}); "
                                    "a hole or no-go zone across the lanes is not supported")
            a, b = int(cells[0]), int(cells[-1])
            while a <= b and blocked[r, a]:  # west edge cell (r, a - 1) is blocked[r, a]
                a += 1
            while a <= b and blocked[r, b + 2]:  # east edge cell (r, b + 1)
                b -= 1
            if a <= b:
                start[r], end[r] = a, b
        with_run = np.flatnonzero(start >= 0)
        if with_run.size == 0:
            raise GeometryError("no survey cell: the area holds no unblocked cell centre of the grid")
        missing = [r for r in range(int(with_run[0]), int(with_run[-1]) + 1) if start[r] < 0]
        if missing:
            raise GeometryError(f"row {missing[0]} has no survey cell between rows {int(with_run[0])} and "
                                f"{int(with_run[-1])} that do: the rows with a run must be consecutive")
        geometry = cls(rows, cols, start, end, blocked)
        geometry.check_edges()
        return geometry

    # ------------------------------------------------------------------ runs and edges

    @property
    def survey(self) -> np.ndarray:
        """``[rows, cols]`` bool: the cells passes measure."""
        c = np.arange(self.cols)
        return (self.run_start[:, None] >= 0) & (c >= self.run_start[:, None]) & (c <= self.run_end[:, None])

    def blocked_grid(self) -> np.ndarray:
        """``[rows, cols]`` bool: the blocked grid cells (outside columns left out)."""
        return self.blocked[:, 1:-1].copy()

    def is_blocked(self, row: int, col: int) -> bool:
        return bool(self.blocked[row, col + 1])

    def has_run(self, row: int) -> bool:
        return 0 <= row < self.rows and self.run_start[row] >= 0

    @property
    def run_rows(self) -> tuple[int, int]:
        """First and last row with a run."""
        rows = np.flatnonzero(self.run_start >= 0)
        return int(rows[0]), int(rows[-1])

    def run_length(self, row: int) -> int:
        """Cells a full pass over ``row`` measures (0 for a row without a run)."""
        return int(self.run_end[row] - self.run_start[row] + 1) if self.has_run(row) else 0

    def edge_col(self, row: int, side: int) -> int:
        """The edge cell's column of ``row`` on ``side`` (``a_r - 1`` west, ``b_r + 1`` east)."""
        return int(self.run_start[row]) - 1 if side == WEST else int(self.run_end[row]) + 1

    def pass_cells(self, row: int, side: int, cells: int | None = None) -> list[Cell]:
        """The first ``cells`` (default: all) cells a pass entering ``row`` from ``side`` measures."""
        n = self.run_length(row) if cells is None else cells
        a, b = int(self.run_start[row]), int(self.run_end[row])
        cols = range(a, a + n) if side == WEST else range(b, b - n, -1)
        return [(row, c) for c in cols]

    @property
    def is_full(self) -> bool:
        """True for the whole rectangle (every route is then the rectangle's)."""
        return bool((self.run_start == 0).all() and (self.run_end == self.cols - 1).all()
                    and not self.blocked.any())

    # ------------------------------------------------------------------ moves between rows

    def step_route(self, row: int, to_row: int, side: int) -> list[Cell]:
        """The cells entered going from ``row``'s edge cell to the adjacent ``to_row``'s on ``side``
        (``1 + |e_r - e_r'|`` moves): the sideways part in the row whose edge is nearer in, or in the
        other row where that crosses a blocked cell. Raises :class:`GeometryError` if both do."""
        if abs(row - to_row) != 1 or not (self.has_run(row) and self.has_run(to_row)):
            raise GeometryError(f"no edge step from row {row} to row {to_row}")
        e, e2 = self.edge_col(row, side), self.edge_col(to_row, side)
        outward = (e2 >= e) if side == EAST else (e2 <= e)
        along_first = self._along_then_across(row, to_row, e, e2)
        across_first = self._across_then_along(to_row, e, e2)
        routes = (along_first, across_first) if outward else (across_first, along_first)
        for route in routes:
            if not any(self.is_blocked(r, c) for r, c in route):
                return route
        raise GeometryError(f"the edge path on the {('west', 'east')[side]} side between rows {row} and "
                            f"{to_row} crosses a blocked cell in both rows")

    @staticmethod
    def _sideways(e: int, e2: int) -> list[int]:
        step = 1 if e2 > e else -1
        return list(range(e + step, e2 + step, step)) if e2 != e else []

    def _along_then_across(self, row: int, to_row: int, e: int, e2: int) -> list[Cell]:
        return [(row, c) for c in self._sideways(e, e2)] + [(to_row, e2)]

    def _across_then_along(self, to_row: int, e: int, e2: int) -> list[Cell]:
        return [(to_row, e)] + [(to_row, c) for c in self._sideways(e, e2)]

    def step_cost(self, row: int, to_row: int, side: int) -> int:
        """Moves of :meth:`step_route`: ``1 + |e_r - e_r'|``."""
        return 1 + abs(self.edge_col(row, side) - self.edge_col(to_row, side))

    def transit_route(self, row: int, to_row: int, side: int) -> list[Cell]:
        """Edge moves from ``row`` to ``to_row`` on ``side``, row by row (empty for the same row)."""
        step = 1 if to_row > row else -1
        route: list[Cell] = []
        for r in range(row, to_row, step):
            route += self.step_route(r, r + step, side)
        return route

    def transit_cost(self, row: int, to_row: int, side: int) -> int:
        step = 1 if to_row > row else -1
        return sum(self.step_cost(r, r + step, side) for r in range(row, to_row, step))

    def uturn_row(self, row: int) -> int | None:
        """The row a U-turn on ``row`` visits: ``row + 1``, ``row - 1`` on the last row with a run,
        ``None`` (2 moves in place) where ``row`` is the only one."""
        first, last = self.run_rows
        if first == last:
            return None
        return row + 1 if row < last else row - 1

    def uturn_route(self, row: int, side: int) -> list[Cell]:
        """The cells of a U-turn re-running ``row`` from its edge cell on ``side``, back on that cell."""
        via = self.uturn_row(row)
        here = (row, self.edge_col(row, side))
        if via is None:
            return [here, here]
        out = self.step_route(row, via, side)
        return out + out[-2::-1] + [here]

    def uturn_cost(self, row: int, side: int) -> int:
        via = self.uturn_row(row)
        return 2 if via is None else 2 * self.step_cost(row, via, side)

    def check_edges(self) -> None:
        """Raise :class:`GeometryError` where an edge step cannot be flown (blocked in both rows)."""
        first, last = self.run_rows
        for r in range(first, last):
            for side in (WEST, EAST):
                self.step_route(r, r + 1, side)

    # ------------------------------------------------------------------ recovery

    def in_range(self, row: int, col: int) -> bool:
        return 0 <= row < self.rows and -1 <= col <= self.cols

    def recovery_distance(self, end: Cell) -> np.ndarray:
        """``[rows, cols + 2]`` moves of a shortest 4-connected route over unblocked cells to ``end``
        (``-1`` where none); column index ``c + 1``."""
        key = ("distance", end)
        if key not in self._recovery:
            open_water = not self.blocked.any() and self.in_range(*end)
            self._recovery[key] = self._manhattan(end) if open_water else self._bfs(end)
        return self._recovery[key]

    def _manhattan(self, end: Cell) -> np.ndarray:
        """:meth:`_bfs` with nothing blocked: the 4-connected distance over the whole range."""
        rows, cols = np.arange(self.rows)[:, None], np.arange(-1, self.cols + 1)[None, :]
        return (np.abs(rows - end[0]) + np.abs(cols - end[1])).astype(np.int64)

    def _bfs(self, end: Cell) -> np.ndarray:
        """Breadth-first distances over the unblocked cells, one ring of the frontier per step."""
        dist = np.full((self.rows, self.cols + 2), -1, dtype=np.int64)
        if not self.in_range(*end) or self.is_blocked(*end):
            return dist
        free = ~np.asarray(self.blocked, dtype=bool)
        frontier = np.zeros_like(free)
        frontier[end[0], end[1] + 1] = True
        moves = 0
        while frontier.any():
            dist[frontier] = moves
            reached = np.zeros_like(free)
            reached[1:] |= frontier[:-1]
            reached[:-1] |= frontier[1:]
            reached[:, 1:] |= frontier[:, :-1]
            reached[:, :-1] |= frontier[:, 1:]
            frontier = reached & free & (dist < 0)
            moves += 1
        return dist

    def recovery_cost(self, cell: Cell, end: Cell) -> int:
        """Moves from ``cell`` to ``end`` (``-1``: unreachable)."""
        return int(self.recovery_distance(end)[cell[0], cell[1] + 1])

    def recovery_route(self, cell: Cell, end: Cell) -> list[Cell]:
        """The cells entered on a shortest route from ``cell`` to ``end`` (deterministic: at each step
        the first of row - 1, row + 1, col - 1, col + 1 that is one move nearer)."""
        if self.recovery_distance(end)[cell[0], cell[1] + 1] < 0:
            raise GeometryError(f"no route over unblocked cells from {cell} to the recovery cell {end}")
        route: list[Cell] = []
        here = tuple(cell)
        while here != tuple(end):
            here = self.recovery_step(here, end)
            route.append(here)
        return route

    def recovery_step(self, cell: Cell, end: Cell) -> Cell | None:
        """The first cell of :meth:`recovery_route` from ``cell`` (None at ``end`` or where ``end``
        cannot be reached)."""
        dist = self.recovery_distance(end)
        r, c = cell
        here = dist[r, c + 1]
        if here <= 0:
            return None
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if self.in_range(nr, nc) and dist[nr, nc + 1] == here - 1:
                return nr, nc
        return None  # unreachable: a cell nearer by one always neighbours one at distance > 0


@lru_cache(maxsize=16)
def _full(rows: int, cols: int) -> LaneGeometry:
    return LaneGeometry._rectangle(rows, cols)
