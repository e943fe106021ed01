"""belief_server: per-cell beliefs from detections (docs/ros.md).

Subscribes ``detections/search`` and ``detections/environment``; publishes ``belief/environment``,
``belief/objects`` and ``belief/evidence`` (the per-cell sufficient statistics the planners
re-plan on; Float64MultiArray), ``belief/environment/<name>`` and
``belief/object_certainty`` (OccupancyGrid) and ``diagnostics`` after each batch of detections;
serves ``belief/reset`` (std_srvs/Trigger) and ``belief/get_object_certainty`` (nav_msgs/GetMap).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import OccupancyGrid
from nav_msgs.srv import GetMap
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from msg_adapters.arrays import to_multiarray
from msg_adapters.diagnostics import counters_status
from msg_adapters.evidence import evidence_to_multiarray
from msg_adapters.grids import probability_grid
from search_planner.model.belief import ENVIRONMENT, SEARCH, BeliefState, DetectionError

from .common import DETECTION_QOS, LATCHED_QOS, ValidatedNode, at_least, run, topic_token


class BeliefServer(ValidatedNode):
    def __init__(self, name: str = "belief_server", **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.scenario = self.declare_scenario()
        self.state_file = self.declare("state_file", "", "where the belief is persisted (atomically, after each "
                                       "batch) and restored from at start; empty: not persisted", read_only=True)
        period = self.declare("publish_period", 0.02, "seconds between publications of a batch of detections",
                              at_least(0.001), read_only=True, low=0.001, high=10.0)
        self.state = BeliefState(self.scenario)
        self.lock = threading.Lock()
        self._dirty = True
        if self.state_file and Path(self.state_file).exists():
            try:
                self.state.load(self.state_file)
                self.get_logger().info(f"restored {self.state.counters.applied} applied detections from "
                                       f"{self.state_file}")
            except (ValueError, OSError, KeyError) as exc:
                self.get_logger().error(f"state file not used: {exc}")
        s = self.scenario
        self.pub_env = self.create_publisher(Float64MultiArray, "belief/environment", LATCHED_QOS)
        self.pub_obj = self.create_publisher(Float64MultiArray, "belief/objects", LATCHED_QOS)
        self.pub_evidence = self.create_publisher(Float64MultiArray, "belief/evidence", LATCHED_QOS)
        self.pub_env_grids = [self.create_publisher(OccupancyGrid, f"belief/environment/{topic_token(n)}",
                                                    LATCHED_QOS) for n in s.env_names]
        self.pub_certainty = self.create_publisher(OccupancyGrid, "belief/object_certainty", LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.create_subscription(PointStamped, "detections/search", lambda m: self._on_detection(SEARCH, m),
                                 DETECTION_QOS)
        self.create_subscription(PointStamped, "detections/environment",
                                 lambda m: self._on_detection(ENVIRONMENT, m), DETECTION_QOS)
        services = MutuallyExclusiveCallbackGroup()
        self.create_service(Trigger, "belief/reset", self._on_reset, callback_group=services)
        self.create_service(GetMap, "belief/get_object_certainty", self._on_get_map, callback_group=services)
        self.create_timer(period, self._publish_if_changed, callback_group=MutuallyExclusiveCallbackGroup())
        self._publish()  # the prior (or the restored belief), at once

    # ------------------------------------------------------------------ callbacks

    def _on_detection(self, kind: str, msg: PointStamped) -> None:
        with self.lock:
            try:
                p = msg.point
                self.state.apply_located(kind, msg.header.frame_id, p.x, p.y, p.z)  # counts a drop itself
            except DetectionError as exc:
                self._warn(kind, exc)
            self._dirty = True

    def _warn(self, kind: str, exc: DetectionError) -> None:
        self.get_logger().warning(f"dropped a {kind} detection: {exc} ({self.state.counters.dropped} dropped so "
                                  "far)", throttle_duration_sec=1.0)

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self.lock:
            self.state.reset()
            self._dirty = True
        self._publish_if_changed()
        response.success, response.message = True, "belief reset to the prior"
        return response

    def _on_get_map(self, _request: GetMap.Request, response: GetMap.Response) -> GetMap.Response:
        with self.lock:
            response.map = probability_grid(self.scenario, self.state.object_certainty(),
                                            self.get_clock().now().to_msg())
        return response

    # ------------------------------------------------------------------ publishing

    def _publish_if_changed(self) -> None:
        if self._dirty:
            self._publish()

    def _publish(self) -> None:
        s = self.scenario
        with self.lock:
            self._dirty = False
            env, objects = self.state.beliefs()
            evidence = evidence_to_multiarray(s, self.state.evidence)
            counters = {"applied": self.state.counters.applied, "dropped": self.state.counters.dropped}
            if self.state_file:
                try:
                    self.state.save(self.state_file)
                except OSError as exc:
                    self.get_logger().error(f"could not save the belief to {self.state_file}: {exc}")
        stamp = self.get_clock().now().to_msg()
        self.pub_env.publish(to_multiarray(env.reshape(s.rows, s.cols, s.n_env), ("rows", "cols", "environments")))
        self.pub_obj.publish(to_multiarray(objects.reshape(s.rows, s.cols, -1), ("rows", "cols", "objects")))
        self.pub_evidence.publish(evidence)
        for j, pub in enumerate(self.pub_env_grids):
            pub.publish(probability_grid(s, env[:, j], stamp))
        self.pub_certainty.publish(probability_grid(s, objects.max(axis=-1), stamp))
        self.pub_diag.publish(counters_status(self.get_name(), counters, stamp=stamp,
                                              message=f"{counters['applied']} applied, {counters['dropped']} dropped",
                                              warn=counters["dropped"] > 0))


def main(args: Sequence[str] | None = None) -> int:
    return run(BeliefServer, args)


if __name__ == "__main__":
    raise SystemExit(main())
