"""simulated_sensor: seeded ground truth; flies the vehicles' paths, measuring as it goes (docs/ros.md).

A characterization path yields one environment detection ``y`` per measured cell; a search path
one search detection ``z`` per measured cell (and ``y`` too in ``combined`` mode). With
``speed > 0`` each vehicle flies its path move by move, ``speed`` moves per second, publishing its
pose (``<vehicle>/pose``) after every move and its detections as it measures; a newly published
path is taken up where it starts (the vehicle must have passed that waypoint and made the same
moves since; otherwise the path is refused with a warning). With ``speed = 0`` every new path is
flown at once from its start, poses first, detections emitted at ``rate`` per second (0: all at
once). ``ground_truth/environment`` holds each cell's true environment index (OccupancyGrid data 0..m-1).
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from std_msgs.msg import Header

from msg_adapters.detections import detection_msg
from msg_adapters.grids import probability_grid
from msg_adapters.paths import path_cells
from search_planner.evaluation.simulation import draw_environment, draw_search, draw_truth
from search_planner.planning.path_decoding import measuring_moves
from search_planner.planning.path_tracking import resume_index

from .common import DETECTION_QOS, LATCHED_QOS, POSE_QOS, ManagedNode, at_least, one_of, run
from .parameters import SIMULATED_SENSOR

VEHICLES = ("characterization", "search")


@dataclass
class Vehicle:
    """One vehicle flying one path: its poses and cells (the start first) and where it is on it."""

    poses: list[PoseStamped]
    cells: list[tuple[int, int]]
    measures: list[bool]  # per cell: whether the move into it measures (only moves along a pass do)
    index: int = 0
    moves: int = 0  # moves flown over every path
    trajectory: list[tuple[int, int]] = field(default_factory=list)  # every cell it has been at, in order
    measured: list[tuple[int, int]] = field(default_factory=list)  # every cell it has measured, in order

    @property
    def finished(self) -> bool:
        return self.index == len(self.cells) - 1


class SimulatedSensor(ManagedNode):
    executable, parameters = "simulated_sensor", SIMULATED_SENSOR

    def __init__(self, name: str = "simulated_sensor", **kwargs) -> None:
        super().__init__(name, **kwargs)

    def _configure(self) -> None:
        self.scenario = self.declare_scenario()
        seed = self.declare("seed", self.scenario.seed, validator=at_least(0))
        self.declare("mode", validator=one_of("separate", "combined"))
        rate = self.declare("rate", validator=at_least(0.0))
        self.speed = self.declare("speed", validator=at_least(0.0))
        self.rng = np.random.default_rng(seed)
        self.truth = draw_truth(self.rng, self.scenario)
        self.queue: deque[tuple[str, PointStamped]] = deque()
        self.emitted = {"search": 0, "environment": 0}
        self.paths_flown = 0
        self.paths_refused = 0
        self.vehicles: dict[str, Vehicle] = {}
        self._lock = threading.Lock()
        self._last: dict[str, tuple] = {}
        self.pub = {"search": self.create_publisher(PointStamped, "detections/search", DETECTION_QOS),
                    "environment": self.create_publisher(PointStamped, "detections/environment", DETECTION_QOS)}
        # a fleet's search vehicles fly as search/<name> (docs/fleets.md "Interfaces")
        self.kinds = VEHICLES + tuple(f"search/{name}" for name, _ in self.scenario.fleet)
        self.pub_pose = {v: self.create_publisher(PoseStamped, f"{v}/pose", POSE_QOS) for v in self.kinds}
        self.pub_truth = self.create_publisher(OccupancyGrid, "ground_truth/environment", LATCHED_QOS)
        self._group = group = MutuallyExclusiveCallbackGroup()
        if self.speed > 0:
            self.create_timer(1.0 / self.speed, self._fly, callback_group=group)
        elif rate > 0:
            self.create_timer(1.0 / rate, self._emit, callback_group=group)

    def _activate(self) -> None:
        self.pub_truth.publish(probability_grid(self.scenario, self.truth.environment / 100.0))
        # paths are taken up only while active: subscribed now, so the latest one (latched) arrives
        self._path_subs = [self.create_subscription(Path, f"{kind}/path", lambda m, kind=kind: self._on_path(kind, m),
                                                    LATCHED_QOS, callback_group=self._group) for kind in self.kinds]
        self.log_ready()

    def _deactivate(self) -> None:
        for subscription in self._path_subs:
            self.destroy_subscription(subscription)

    # ------------------------------------------------------------------ paths

    def _on_path(self, kind: str, msg: Path) -> None:
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec, len(msg.poses))
        if self._last.get(kind) == key or not msg.poses:
            return  # already taken up (or empty)
        self._last[kind] = key
        try:
            cells = path_cells(msg, self.scenario)
        except ValueError as exc:  # the vehicle keeps flying the path it has
            self.paths_refused += 1
            self.get_logger().warning(f"{kind}/path refused: {exc} ({self.paths_refused} refused)",
                                      throttle_duration_sec=1.0)
            return
        with self._lock:
            vehicle = self.vehicles.get(kind)
            if self.speed == 0 or vehicle is None:
                index = 0
            else:
                index = resume_index(vehicle.cells[: vehicle.index + 1], cells)
                if index is None:
                    self.paths_refused += 1
                    self.get_logger().warning(f"{kind}/path refused: it starts at {cells[0]}, which the vehicle "
                                              f"(at {vehicle.cells[vehicle.index]}) has not just passed "
                                              f"({self.paths_refused} refused)", throttle_duration_sec=1.0)
                    return
            measures = self._measures(kind, cells, vehicle, index)
            if measures is None:
                self.paths_refused += 1
                self.get_logger().warning(f"{kind}/path refused: its cells do not follow the survey area's lanes "
                                          f"({self.paths_refused} refused)", throttle_duration_sec=1.0)
                return
            fresh = Vehicle(list(msg.poses), cells, measures, index, vehicle.moves if vehicle else 0,
                            vehicle.trajectory if vehicle else [], vehicle.measured if vehicle else [])
            self.vehicles[kind] = fresh
            self.paths_flown += 1
            if vehicle is None or self.speed == 0:
                fresh.trajectory.append(cells[0])
                self._publish_pose(kind, fresh)
            if self.speed == 0:
                while not fresh.finished:
                    self._move(kind, fresh)
        self.get_logger().info(f"flying {kind}/path from waypoint {index}: {len(cells) - 1 - index} moves")
        if self.speed == 0 and self.param("rate") == 0:
            self._emit()

    # ------------------------------------------------------------------ flying

    def _fly(self) -> None:
        if not self.active:  # an inactive vehicle holds its position
            return
        with self._lock:
            for kind, vehicle in self.vehicles.items():
                if not vehicle.finished:
                    self._move(kind, vehicle)
        self._emit()

    def _move(self, kind: str, vehicle: Vehicle) -> None:
        """One move along the path; a measurement where it lands in the grid (lock held)."""
        s = self.scenario
        vehicle.index += 1
        vehicle.moves += 1
        row, col = vehicle.cells[vehicle.index]
        vehicle.trajectory.append((row, col))
        self._publish_pose(kind, vehicle)
        if not vehicle.measures[vehicle.index]:
            return
        vehicle.measured.append((row, col))
        cell = np.array([row * s.cols + col])
        stamp = self.get_clock().now().to_msg()
        if kind.startswith("search"):
            z = int(draw_search(self.rng, s, self.truth, cell)[0])
            self.queue.append(("search", detection_msg(s, row, col, z, stamp)))
        if kind == "characterization" or self.param("mode") == "combined":
            y = int(draw_environment(self.rng, s, self.truth, cell)[0])
            self.queue.append(("environment", detection_msg(s, row, col, y, stamp)))

    def _measures(self, kind: str, cells: list[tuple[int, int]], vehicle: Vehicle | None,
                  index: int) -> list[bool] | None:
        """Which moves of a path measure: decoded into passes with the motion model (docs/planning.md
        "Which poses measure"), knowing whether the vehicle, where the path starts (``index`` moves
        back on its current path), has just ended a pass; on the whole rectangle a path that is no
        lanes path measures at its grid cells, as before survey areas."""
        s = self.scenario
        name = "combined" if kind == "search" and self.param("mode") == "combined" else kind
        mission = s.missions.get(name) or dict(s.fleet).get(kind.removeprefix("search/"))
        start = 0 if vehicle is None else vehicle.index - index
        after_pass = start >= 1 and vehicle.measures[start - 1] and not vehicle.measures[start]
        measures = measuring_moves(s.geometry, cells, None if mission is None else mission.end, after_pass)
        if measures is None and s.geometry.is_full:
            measures = [False, *(s.contains(*cell) for cell in cells[1:])]
        return measures

    def _publish_pose(self, kind: str, vehicle: Vehicle) -> None:
        pose = vehicle.poses[vehicle.index]
        header = Header(frame_id=pose.header.frame_id, stamp=self.get_clock().now().to_msg())
        self.pub_pose[kind].publish(PoseStamped(header=header, pose=pose.pose))

    def _emit(self) -> None:
        if not self.active:  # detections wait in the queue until the node is active again
            return
        with self._lock:
            batch = len(self.queue) if self.speed > 0 or self.param("rate") == 0 else min(1, len(self.queue))
            for _ in range(batch):
                kind, msg = self.queue.popleft()
                self.pub[kind].publish(msg)
                self.emitted[kind] += 1

    def finished(self, kind: str) -> bool:
        """Whether ``kind``'s vehicle has flown to the end of its current path (False before any)."""
        with self._lock:
            vehicle = self.vehicles.get(kind)
            return vehicle is not None and vehicle.finished


def main(args: Sequence[str] | None = None) -> int:
    return run(SimulatedSensor, args)


if __name__ == "__main__":
    raise SystemExit(main())
