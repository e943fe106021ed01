"""simulated_sensor: seeded ground truth; flies every new path as detections (docs/ros.md).

A characterization path yields one environment detection ``y`` per measured cell; a search path
one search detection ``z`` per measured cell (and ``y`` too in ``combined`` mode). Detections are
emitted at ``rate`` per second (0: all at once). ``ground_truth/environment`` holds each cell's
true environment index (OccupancyGrid data 0..m-1).
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup

from msg_adapters.detections import detection_msg
from msg_adapters.grids import probability_grid
from msg_adapters.paths import measured_cells
from search_planner.evaluation.simulation import draw_environment, draw_search, draw_truth

from .common import DETECTION_QOS, LATCHED_QOS, ValidatedNode, at_least, one_of, run


class SimulatedSensor(ValidatedNode):
    def __init__(self, name: str = "simulated_sensor", **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.scenario = self.declare_scenario()
        seed = self.declare("seed", self.scenario.seed, "seed of the ground truth and of every detection",
                            at_least(0), read_only=True, low=0)
        self.declare("mode", "separate", "separate: a search path yields z; combined: z and y at each cell",
                     one_of("separate", "combined"))
        rate = self.declare("rate", 0.0, "detections per second; 0 = as fast as possible (set at start)",
                            at_least(0.0), read_only=True, low=0.0, high=1e6)
        self.rng = np.random.default_rng(seed)
        self.truth = draw_truth(self.rng, self.scenario)
        self.queue: deque[tuple[str, PointStamped]] = deque()
        self.emitted = {"search": 0, "environment": 0}
        self.paths_flown = 0
        self._lock = threading.Lock()
        self._last: dict[str, tuple] = {}
        self.pub = {"search": self.create_publisher(PointStamped, "detections/search", DETECTION_QOS),
                    "environment": self.create_publisher(PointStamped, "detections/environment", DETECTION_QOS)}
        truth_grid = probability_grid(self.scenario, self.truth.environment / 100.0)
        self.create_publisher(OccupancyGrid, "ground_truth/environment", LATCHED_QOS).publish(truth_grid)
        group = MutuallyExclusiveCallbackGroup()
        self.create_subscription(Path, "characterization/path", lambda m: self._on_path("characterization", m),
                                 LATCHED_QOS, callback_group=group)
        self.create_subscription(Path, "search/path", lambda m: self._on_path("search", m), LATCHED_QOS,
                                 callback_group=group)
        if rate > 0:
            self.create_timer(1.0 / rate, self._emit, callback_group=group)

    def _on_path(self, kind: str, msg: Path) -> None:
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec, len(msg.poses))
        if self._last.get(kind) == key:
            return  # already flown
        self._last[kind] = key
        s = self.scenario
        cells = np.array([r * s.cols + c for r, c in measured_cells(msg, s)], dtype=np.int64)
        with self._lock:
            stamp = self.get_clock().now().to_msg()
            if kind == "characterization" or self.param("mode") == "combined":
                ys = draw_environment(self.rng, s, self.truth, cells)
            if kind == "search":
                zs = draw_search(self.rng, s, self.truth, cells)
            for index, cell in enumerate(cells):
                row, col = divmod(int(cell), s.cols)
                if kind == "search":
                    self.queue.append(("search", detection_msg(s, row, col, int(zs[index]), stamp)))
                if kind == "characterization" or self.param("mode") == "combined":
                    self.queue.append(("environment", detection_msg(s, row, col, int(ys[index]), stamp)))
            self.paths_flown += 1
        self.get_logger().info(f"flying {kind}/path: {cells.size} measured cells")
        if self.param("rate") == 0:
            self._emit()

    def _emit(self) -> None:
        with self._lock:
            batch = len(self.queue) if self.param("rate") == 0 else min(1, len(self.queue))
            for _ in range(batch):
                kind, msg = self.queue.popleft()
                self.pub[kind].publish(msg)
                self.emitted[kind] += 1


def main(args: Sequence[str] | None = None) -> int:
    return run(SimulatedSensor, args)


if __name__ == "__main__":
    raise SystemExit(main())
