"""A planner node's ``state_file`` (docs/reliability.md "Planner state files"): its flight,
persisted after every change and restored at start, so that a planner killed mid-mission resumes
from the vehicle's next pose with the budget left.

A resumed node re-publishes its path from the latest waypoint it had saved, and re-plans on
update only once a pose of the vehicle has placed it on its paths (the vehicle flew on while the
node was down; a plan from the saved progress would start behind it); that first pose re-plans.

The node calls :meth:`FlightStore.save` (with its lock held, so snapshots are queued in the
order they were taken) whenever its flights or the vehicle's progress change, and
:meth:`FlightStore.flush` before it publishes a new path: a path is on disk before any vehicle
can fly it. Progress is written in the background (coalesced), so a restarted planner may have
the vehicle a few waypoints behind; its next pose moves it on, as in flight.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from msg_adapters.paths import waypoints_to_path
from search_planner.io.belief_file import BackgroundWriter, StateFileError, StateLock, leftover_writes
from search_planner.io.planner_state import (
    FORMAT,
    VERSION,
    PlannerState,
    SavedFlight,
    read_planner_state,
    state_arrays,
    write_planner_state,
)
from search_planner.model.fingerprint import model_fingerprint
from search_planner.planning.path_tracking import PathTracker, path_measures
from search_planner.planning.planner import PlanResult

if TYPE_CHECKING:
    from .planners import PlannerNode


def path_cells_of(result: PlanResult, scenario) -> list[tuple[int, int]]:
    """The cells of ``result``'s published path, the start first (what the node tracks)."""
    return [scenario.cell_of(x, y) for x, y, _ in result.lanes.waypoints(result.plan, scenario)]


class FlightStore:
    """The ``state_file`` parameter of a planner node: declared, locked, restored and written."""

    def __init__(self, node: PlannerNode, flight: Callable[[PlanResult, PathTracker], Any]) -> None:
        self.node, self._flight = node, flight  # flight: the node's Flight(result, tracker)
        self.path = node.declare("state_file")
        self._lock: StateLock | None = None
        self._writer: BackgroundWriter | None = None
        self.restored = False
        self.waiting = False  # resumed, and no pose of the vehicle placed on its paths yet
        if self.path:
            self._open(Path(self.path))

    def _open(self, path: Path) -> None:
        """Lock the file, restore it if it exists, write it at once; a file that cannot be used
        stops the node (StateFileError naming it) and stays untouched."""
        node = self.node
        self._lock = StateLock(path)
        try:
            for leftover in leftover_writes(path):  # a write of ours cut short by a crash (we hold the lock)
                leftover.unlink(missing_ok=True)
            if path.exists():
                self._restore(read_planner_state(path, node.scenario, node.vehicle()))
            write_planner_state(path, node.scenario, self.snapshot())
        except (StateFileError, OSError) as exc:
            self._lock.release()
            raise StateFileError(f"{exc}; the file is left untouched: fix, move or delete it") from None
        self._writer = BackgroundWriter(path, model_fingerprint(node.scenario), self._on_error, FORMAT, VERSION)

    def _restore(self, state: PlannerState) -> None:
        node = self.node

        def flight(saved: SavedFlight | None) -> Any:
            if saved is None:
                return None
            result = saved.result
            tracker = PathTracker(path_cells_of(result, node.scenario), path_measures(result.lanes, result.plan))
            tracker.reached = saved.reached
            return self._flight(saved.result, tracker)

        node.flight, node.previous, node.passes = flight(state.flight), flight(state.previous), state.passes
        if node.flight is not None:
            node.last = node.flight.result
            self.restored = self.waiting = True
            at = node.flight.tracker
            node.get_logger().info(f"resumed from {self.path}: at waypoint {at.reached} of its path (cell "
                                   f"{at.cells[at.reached]}), {at.remaining} moves ahead, {state.passes} passes "
                                   "completed")

    def placed(self) -> bool:
        """A pose of the vehicle was placed on the node's paths: True the first time after a resume
        (the saved progress may be behind the vehicle, so on-update re-plans waited for it)."""
        first, self.waiting = self.waiting, False
        return first

    def snapshot(self) -> PlannerState:
        """The node's flights now (the caller holds the node's lock, or nothing else runs yet)."""
        node = self.node

        def saved(flight) -> SavedFlight | None:
            return None if flight is None else SavedFlight(flight.result, flight.tracker.reached)

        return PlannerState(node.vehicle(), node.passes, saved(node.flight), saved(node.previous))

    def save(self) -> None:
        """Queue the node's flights for writing (call with the node's lock held)."""
        if self._writer:
            self._writer.submit(state_arrays(self.snapshot(), self.node.scenario))

    def flush(self) -> None:
        """Wait until everything queued is on disk."""
        if self._writer and not self._writer.flush():
            self.node.get_logger().error(f"state file {self.path}: the write did not finish in time")

    def resume(self) -> None:
        """Re-publish a restored path from the latest waypoint the vehicle had reached."""
        node = self.node
        if not self.restored:
            return
        with node._lock:
            flight = node.flight
            waypoints = flight.result.lanes.waypoints(flight.result.plan, node.scenario)[flight.tracker.reached:]
        node.pub_path.publish(waypoints_to_path(waypoints, node.scenario.frame_id, node.get_clock().now().to_msg()))

    def _on_error(self, exc: Exception) -> None:
        self.node.get_logger().error(f"could not save the flight to {self.path}: {exc}", throttle_duration_sec=5.0)

    def close(self) -> None:
        """Write the final flight, then release the lock."""
        if self._writer:
            with self.node._lock:
                self.save()
            self._writer.close()
            self._writer = None
        if self._lock:
            self._lock.release()
            self._lock = None
