"""Recording a mission's topics to a rosbag2 bag (rosbags Writer), from a live graph.

Subscriptions take the serialized (CDR) messages, which go to the bag unchanged, with standard
type names and message definitions; latched topics are subscribed transient-local, so a
recorder started late still gets the latest belief and paths.
"""

from __future__ import annotations

import importlib
import queue
import threading
from pathlib import Path

from rclpy.node import Node

from search_planner.io.bags import RECORDED_TOPICS, bag_qos, open_writer, typestore

from .common import DETECTION_QOS, LATCHED_QOS


def message_class(msgtype: str):
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class BagRecorder(Node):
    """Writes every message on the mission topics (names relative: namespaces work) to ``path``.

    The bag is written on a thread of its own (sqlite3 connections must stay in their thread);
    subscription callbacks only queue the serialized messages.
    """

    def __init__(self, path: str | Path, storage: str = "mcap", scenario_text: str | None = None,
                 mode: str = "separate", name: str = "bag_recorder", **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.path = Path(path)
        self.counts: dict[str, int] = {}
        self._queue: queue.Queue = queue.Queue()
        self._topics = [(self.resolve_topic_name(t), msgtype, latched) for t, msgtype, latched in RECORDED_TOPICS]
        self._ready = threading.Event()
        self._error: Exception | None = None
        self._thread = threading.Thread(target=self._write_loop, args=(storage, scenario_text, mode),
                                        name=f"{name}_writer", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error:
            raise self._error
        for (full, msgtype, latched), (topic, _, _) in zip(self._topics, RECORDED_TOPICS, strict=True):
            self.counts[full] = 0
            self.create_subscription(message_class(msgtype), topic, lambda raw, t=full: self._enqueue(t, raw),
                                     LATCHED_QOS if latched else DETECTION_QOS, raw=True)

    def _enqueue(self, topic: str, raw: bytes) -> None:
        if self._thread.is_alive():
            self._queue.put((topic, self.get_clock().now().nanoseconds, raw))

    def _write_loop(self, storage: str, scenario_text: str | None, mode: str) -> None:
        try:
            writer = open_writer(self.path, storage, scenario_text, mode)
            writer.open()
            store = typestore()
            connections = {full: writer.add_connection(full, msgtype, typestore=store,
                                                       offered_qos_profiles=[bag_qos(latched)])
                           for full, msgtype, latched in self._topics}
        except Exception as exc:  # reported to the constructor
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        while (item := self._queue.get()) is not None:
            topic, stamp, raw = item
            writer.write(connections[topic], stamp, raw)
            self.counts[topic] += 1
        writer.close()

    def close(self) -> dict[str, int]:
        """Finish the bag (writes its metadata); returns the message count per topic."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        return dict(self.counts)

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()
