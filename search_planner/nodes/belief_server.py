"""belief_server: per-cell beliefs from detections (docs/ros.md).

Subscribes ``detections/search`` and ``detections/environment``; publishes ``belief/environment``,
``belief/objects`` and ``belief/evidence`` (the per-cell sufficient statistics the planners
re-plan on; Float64MultiArray), ``belief/environment/<name>`` and
``belief/object_certainty`` (OccupancyGrid) and ``diagnostics`` after each batch of detections;
serves ``belief/reset`` (std_srvs/Trigger) and ``belief/get_object_certainty`` (nav_msgs/GetMap).
Each detection is applied at most once, also across restarts, and the state file is never
overwritten unless it was read (docs/reliability.md).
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
from rclpy.qos import QoSProfile
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from msg_adapters.arrays import to_multiarray
from msg_adapters.diagnostics import counters_status
from msg_adapters.evidence import evidence_to_multiarray
from msg_adapters.grids import probability_grid
from search_planner.io.belief_file import BackgroundWriter, StateFileError, StateLock, back_up, leftover_writes
from search_planner.model.belief import ENVIRONMENT, SEARCH, BeliefState, DetectionError
from search_planner.model.detection_window import DUPLICATE, NEW

from .common import DETECTION_QOS, LATCHED_QOS, ManagedNode, Throttle, at_least, run, topic_token
from .parameters import BELIEF_SERVER

# Detections as senders publish them, with a deep queue on this side: a burst (a resend after a fault,
# `search-planner play`) waits here instead of overwriting detections not yet taken (docs/reliability.md).
INBOX_QOS = QoSProfile(depth=20_000, history=DETECTION_QOS.history, reliability=DETECTION_QOS.reliability,
                       durability=DETECTION_QOS.durability)


def _distinct_topics(names: Sequence[str]) -> None:
    """A ValueError naming two environments whose ``belief/environment/<name>`` topics would be one."""
    seen: dict[str, str] = {}
    for name in names:
        token = topic_token(name)
        if token in seen:
            raise ValueError(f"environments {seen[token]!r} and {name!r} would both publish on "
                             f"belief/environment/{token}: rename one (docs/ros.md \"Nodes\")")
        seen[token] = name


class BeliefServer(ManagedNode):
    executable, parameters = "belief_server", BELIEF_SERVER

    def __init__(self, name: str = "belief_server", **kwargs) -> None:
        # set before anything can fail: rclpy destroys a node that failed to start (_release below)
        self._writer: BackgroundWriter | None = None
        self._state_lock: StateLock | None = None
        super().__init__(name, **kwargs)

    def _configure(self) -> None:
        self.scenario = self.declare_scenario()
        _distinct_topics(self.scenario.env_names)
        self.state_file = self.declare("state_file")
        period = self.declare("publish_period", validator=at_least(0.001))
        reset = self.declare("reset_state")
        window = self.declare("dedup_window", validator=at_least(1))
        self.state = BeliefState(self.scenario, window=window)
        self.lock = threading.Lock()
        self._dirty = True
        self._warning_due = Throttle(1.0)
        self._unsaved = False
        if self.state_file:
            self._open_state(Path(self.state_file), reset)
        s = self.scenario
        self.pub_env = self.create_publisher(Float64MultiArray, "belief/environment", LATCHED_QOS)
        self.pub_obj = self.create_publisher(Float64MultiArray, "belief/objects", LATCHED_QOS)
        self.pub_evidence = self.create_publisher(Float64MultiArray, "belief/evidence", LATCHED_QOS)
        self.pub_env_grids = [self.create_publisher(OccupancyGrid, f"belief/environment/{topic_token(n)}",
                                                    LATCHED_QOS) for n in s.env_names]
        self.pub_certainty = self.create_publisher(OccupancyGrid, "belief/object_certainty", LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.create_subscription(PointStamped, "detections/search", lambda m: self._on_detection(SEARCH, m),
                                 INBOX_QOS)
        self.create_subscription(PointStamped, "detections/environment",
                                 lambda m: self._on_detection(ENVIRONMENT, m), INBOX_QOS)
        services = MutuallyExclusiveCallbackGroup()
        self.create_service(Trigger, "belief/reset", self._on_reset, callback_group=services)
        self.create_service(GetMap, "belief/get_object_certainty", self._on_get_map, callback_group=services)
        self.create_timer(period, self._publish_if_changed, callback_group=MutuallyExclusiveCallbackGroup())

    def _activate(self) -> None:
        self._publish()  # the prior (or the restored belief, or what arrived while inactive), at once
        self.log_ready()

    def _open_state(self, path: Path, reset: bool) -> None:
        """Lock the state file, then restore it, or back it up on ``reset_state``; a file that cannot
        be used stops the node (StateFileError) and stays untouched."""
        self._state_lock = StateLock(path)
        try:
            for leftover in leftover_writes(path):  # a write of ours cut short by a crash (we hold the lock)
                leftover.unlink(missing_ok=True)
            if reset:
                backup = back_up(path)
                if backup:
                    self.get_logger().warning(f"reset_state: {path} kept as {backup}; starting from the prior")
            elif path.exists():
                self.state.load(path)
                c = self.state.counters
                self.get_logger().info(f"restored {c.applied} applied detections ({len(self.state.window)} "
                                       f"identities) from {path}")
            self.state.save(path)
        except (StateFileError, OSError) as exc:
            self._state_lock.release()
            raise StateFileError(f"{exc}; the file is left untouched: fix or move it, or start over with "
                                 "-p reset_state:=true (the old file is kept as a backup)") from None
        self._writer = BackgroundWriter(path, self.state.fingerprint, self._on_save_error)

    def _on_save_error(self, exc: Exception) -> None:
        self.get_logger().error(f"could not save the belief to {self.state_file}: {exc}",
                                throttle_duration_sec=5.0)

    def _release(self) -> None:
        if self._writer:  # the final state reaches the disk before the lock is released
            self._writer.flush()
            with self.lock:
                snapshot = self.state.to_arrays()
            self._writer.submit(snapshot)
            self._writer.close()
        if self._state_lock:
            self._state_lock.release()
        self._writer = self._state_lock = None

    # ------------------------------------------------------------------ callbacks

    def _on_detection(self, kind: str, msg: PointStamped) -> None:
        stamp = msg.header.stamp
        with self.lock:
            try:
                p = msg.point
                verdict = self.state.receive(kind, stamp.sec * 1_000_000_000 + stamp.nanosec, msg.header.frame_id,
                                             p.x, p.y, p.z)  # counts a drop or a duplicate itself
            except DetectionError as exc:
                self._warn(f"dropped a {kind} detection: {exc}")
            else:
                if verdict != NEW:
                    self._warn(f"ignored a {kind} detection: " + ("already applied" if verdict == DUPLICATE else
                                                                  "older than the identity window, presumed applied"))
            self._dirty = True

    def _warn(self, what: str) -> None:
        """At most one warning a second."""
        if self._warning_due():
            c = self.state.counters
            self.get_logger().warning(f"{what} ({c.dropped} dropped, {c.duplicates} duplicates so far)")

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
        self._save_if_idle()

    def _save_if_idle(self) -> None:
        """Snapshot the state for the writer unless a write is under way (then the next snapshot,
        one period later, holds everything since): a save follows every batch, or covers it."""
        if self._writer and self._unsaved and self._writer.idle:
            with self.lock:
                self._unsaved = False
                snapshot = self.state.to_arrays()
            self._writer.submit(snapshot)

    def _publish(self) -> None:
        s = self.scenario
        with self.lock:
            self._dirty = False
            env, objects = self.state.beliefs()
            evidence = evidence_to_multiarray(s, self.state.evidence)
            counters = self.state.counters.as_dict()
            self._unsaved = True
        stamp = self.get_clock().now().to_msg()
        self.pub_env.publish(to_multiarray(env.reshape(s.rows, s.cols, s.n_env), ("rows", "cols", "environments")))
        self.pub_obj.publish(to_multiarray(objects.reshape(s.rows, s.cols, -1), ("rows", "cols", "objects")))
        self.pub_evidence.publish(evidence)
        for j, pub in enumerate(self.pub_env_grids):
            pub.publish(probability_grid(s, env[:, j], stamp))
        self.pub_certainty.publish(probability_grid(s, objects.max(axis=-1), stamp))
        self.pub_diag.publish(counters_status(self.get_name(), counters, stamp=stamp,
                                              message=f"{counters['applied']} applied, {counters['dropped']} dropped, "
                                                      f"{counters['duplicates']} duplicates",
                                              warn=counters["dropped"] > 0))


def main(args: Sequence[str] | None = None) -> int:
    return run(BeliefServer, args)


if __name__ == "__main__":
    raise SystemExit(main())
