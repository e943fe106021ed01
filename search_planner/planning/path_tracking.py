"""How far a vehicle has flown along a published path, from the poses it reports (docs/ros.md "Poses").

A path is its start position then one position per move. The vehicle's progress is the latest
waypoint it has reached: each pose advances it to the first later waypoint at the pose's cell
(a path may pass an outside cell twice, e.g. on a U-turn, so progress only moves forward).
"""

from __future__ import annotations

from collections.abc import Sequence

Cell = tuple[int, int]


def path_measures(lanes, plan) -> list[bool]:
    """Per waypoint of a plan's path (the start first): whether the move into it measures. The start
    of a continuation from a cell just measured on a pass counts as measured (the move into it, on the
    path before, measured it), so stepping off the run from there completes that pass."""
    start = lanes.state is not None and lanes.state.col is not None
    return [start, *lanes.measuring(plan)]


class PathTracker:
    """Progress of one vehicle along ``cells`` (the start first); ``measures[i]``: whether the move
    into ``cells[i]`` measures it (only moves along a pass do, docs/planning.md "Which poses measure")."""

    def __init__(self, cells: Sequence[Cell], measures: Sequence[bool]) -> None:
        if not cells:
            raise ValueError("a path holds at least its start position")
        if len(measures) != len(cells):
            raise ValueError(f"{len(measures)} measuring flags for {len(cells)} cells")
        self.cells = [tuple(c) for c in cells]
        self.measures = list(measures)
        self.reached = 0  # index of the latest waypoint reached = moves flown on this path

    def locate(self, cell: Cell) -> int | None:
        """The first waypoint at or after the current one at ``cell``, or None (not on the rest of the path)."""
        for index in range(self.reached, len(self.cells)):
            if self.cells[index] == tuple(cell):
                return index
        return None

    def advance(self, cell: Cell) -> int | None:
        """Move on to the vehicle's pose at ``cell``; the number of passes it completed on the way
        (a pass is complete when the vehicle steps from a measured cell onto one it does not measure), or
        None when the pose is not on the rest of the path (progress unchanged)."""
        index = self.locate(cell)
        if index is None:
            return None
        completed = sum(1 for i in range(self.reached + 1, index + 1)
                        if self.measures[i - 1] and not self.measures[i])
        self.reached = index
        return completed

    @property
    def finished(self) -> bool:
        return self.reached == len(self.cells) - 1

    @property
    def remaining(self) -> int:
        """Moves of the path not flown yet."""
        return len(self.cells) - 1 - self.reached


def resume_index(flown: Sequence[Cell], path: Sequence[Cell]) -> int | None:
    """Where a vehicle that has flown ``flown`` (its current path up to where it is, the start
    first) is on a new ``path``: the path must start at a waypoint it has passed and agree with
    every move it made since; the index of its position on ``path``, or None (it has left the
    path's start behind on another way, or the path starts elsewhere). The latest match wins."""
    flown, path = [tuple(c) for c in flown], [tuple(c) for c in path]
    if not path:
        return None
    for start in range(len(flown) - 1, -1, -1):
        since = flown[start:]
        if len(since) <= len(path) and path[: len(since)] == since:
            return len(since) - 1
    return None
