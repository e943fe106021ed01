"""In-process ROS 2 test helpers: a fresh context per test, spinning until a condition holds."""

from __future__ import annotations

import itertools
import os
import threading
from collections.abc import Callable

from test.optional import need

rclpy = need("rclpy")
from rclpy.context import Context  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

from search_planner.nodes.common import DETECTION_QOS, LATCHED_QOS, wait_until  # noqa: E402

# What a probe listens with: the publishers' QoS, but deep enough to keep every message that
# arrives while the test process stalls (a depth of 1 keeps only the newest of those: a path
# published just before a re-plan was lost that way under load, docs/reliability.md).
PROBE_LATCHED_QOS = QoSProfile(depth=100, history=LATCHED_QOS.history, reliability=LATCHED_QOS.reliability,
                               durability=LATCHED_QOS.durability)
PROBE_QOS = DETECTION_QOS

_NAMESPACES = itertools.count()


class RosHarness:
    """Nodes of one test on one context and a background executor."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=4, context=self.context)
        self.nodes: list[Node] = []
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._started = False

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        if not self._started:
            self._thread.start()
            self._started = True
        return node

    def remove(self, node: Node) -> None:
        self.executor.remove_node(node)
        self.nodes.remove(node)
        node.destroy_node()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        for node in self.nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def unique_namespace(label: str) -> str:
    """A namespace no other test (or run) uses: ``/<label>_<pid>_<n>``."""
    return f"/{label}_{os.getpid()}_{next(_NAMESPACES)}"


def wait_for(condition: Callable[[], bool], timeout: float = 10.0, what: str = "condition") -> None:
    if not wait_until(condition, timeout, poll=0.01):
        raise AssertionError(f"timed out waiting for {what}")


class Probe(Node):
    """Publishes detections and records every message on the topics it is asked to listen to."""

    def __init__(self, context: Context, name: str = "probe", namespace: str = "") -> None:
        super().__init__(name, context=context, namespace=namespace)
        self.received: dict[str, list] = {}
        self._pubs = {}

    def listen(self, msg_type, topic: str, latched: bool = True) -> list:
        self.received[topic] = []
        qos = PROBE_LATCHED_QOS if latched else PROBE_QOS
        self.create_subscription(msg_type, topic, self.received[topic].append, qos)
        return self.received[topic]

    def publish(self, msg_type, topic: str, msg, latched: bool = False) -> None:
        if topic not in self._pubs:
            self._pubs[topic] = self.create_publisher(msg_type, topic, LATCHED_QOS if latched else DETECTION_QOS)
        self._pubs[topic].publish(msg)

    def call(self, srv_type, name: str, request=None, timeout: float = 10.0):
        client = self.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=timeout), f"{name} not available"
        future = client.call_async(request or srv_type.Request())
        wait_for(future.done, timeout, name)
        return future.result()
