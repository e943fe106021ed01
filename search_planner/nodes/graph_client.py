"""``search-planner trigger | status``: a short-lived client of a running graph (docs/cli.md).

``trigger`` calls ``<vehicle>/plan``; ``status`` lists the mission's nodes (and their lifecycle
state where they have one), the diagnostics counters heard in a short window and the last path
of each planner (latched, so a late client gets it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
from rclpy.node import Node
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from search_planner.nodes.common import LATCHED_QOS

NODES = ("belief_server", "characterization_planner", "search_planner", "simulated_sensor")
PLANNERS = ("characterization", "search")
DISCOVERY_GRACE = 3.0  # seconds status waits past its window for mission nodes not discovered yet


class GraphError(RuntimeError):
    """The graph did not answer: no such service, or no answer in time."""


def _ros_args(ros_args: list[str]) -> list[str]:
    return ["search-planner", "--ros-args", *ros_args] if ros_args else ["search-planner"]


def _wait_future(node: Node, future, timeout: float):
    deadline = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() > deadline:
            return None
        rclpy.spin_once(node, timeout_sec=0.05)
    return future.result()


def trigger(vehicle: str, timeout: float, ros_args: list[str]) -> tuple[bool, str]:
    """Call ``<vehicle>/plan``: (success, message). GraphError if it is not there or does not answer."""
    rclpy.init(args=_ros_args(ros_args))
    node = rclpy.create_node("search_planner_trigger")
    try:
        client = node.create_client(Trigger, f"{vehicle}/plan")
        name = node.resolve_service_name(f"{vehicle}/plan")
        if not client.wait_for_service(timeout_sec=timeout):
            raise GraphError(f"{name}: no such service after {timeout:g} s (is the {vehicle} planner running, "
                             "in this ROS_DOMAIN_ID and namespace?)")
        answer = _wait_future(node, client.call_async(Trigger.Request()), timeout)
        if answer is None:
            raise GraphError(f"{name}: no answer in {timeout:g} s")
        return answer.success, answer.message
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


@dataclass
class GraphStatus:
    nodes: dict[str, str] = field(default_factory=dict)  # node -> "up", "down" or its lifecycle state
    diagnostics: dict[str, dict[str, Any]] = field(default_factory=dict)  # status name -> level, message, values
    paths: dict[str, dict[str, Any]] = field(default_factory=dict)  # vehicle -> the last path
    log_accuracy: float | None = None  # search/anticipated_log_accuracy


def _lifecycle_state(node: Node, full_name: str, timeout: float) -> str | None:
    """The lifecycle state of a node that has ``<node>/get_state``, else None."""
    from lifecycle_msgs.srv import GetState

    service = f"{full_name}/get_state"
    if not any(name == service for name, _ in node.get_service_names_and_types()):
        return None
    client = node.create_client(GetState, service)
    answer = _wait_future(node, client.call_async(GetState.Request()), timeout) if client.wait_for_service(
        timeout_sec=timeout) else None
    node.destroy_client(client)
    return None if answer is None else answer.current_state.label


def status(window: float, ros_args: list[str]) -> GraphStatus:
    """Listen ``window`` seconds: the nodes up, diagnostics heard, the last paths and log accuracy."""
    rclpy.init(args=_ros_args(ros_args))
    node = rclpy.create_node("search_planner_status")
    out = GraphStatus()

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for s in msg.status:
            out.diagnostics[s.name] = {"level": int.from_bytes(s.level, "little") if isinstance(s.level, bytes)
                                       else int(s.level), "message": s.message,
                                       "values": {kv.key: kv.value for kv in s.values}}

    def on_path(vehicle: str, msg: Path) -> None:
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        out.paths[vehicle] = {"stamp": stamp, "waypoints": len(msg.poses), "frame_id": msg.header.frame_id}

    def on_accuracy(msg: Float64) -> None:
        out.log_accuracy = msg.data

    try:
        node.create_subscription(DiagnosticArray, "diagnostics", on_diagnostics, 10)
        for vehicle in PLANNERS:
            node.create_subscription(Path, f"{vehicle}/path", lambda m, v=vehicle: on_path(v, m), LATCHED_QOS)
        node.create_subscription(Float64, "search/anticipated_log_accuracy", on_accuracy, LATCHED_QOS)
        namespace = node.get_namespace().rstrip("/")

        def present() -> set[str]:
            return {f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()}

        deadline = time.monotonic() + window
        while time.monotonic() < deadline or (  # discovery may take a moment longer than the window
                time.monotonic() < deadline + DISCOVERY_GRACE
                and not {f"{namespace}/{name}" for name in NODES} <= present()):
            rclpy.spin_once(node, timeout_sec=0.05)
        present = present()
        for name in NODES:
            full = f"{namespace}/{name}"
            if full not in present:
                out.nodes[name] = "down"
            else:
                out.nodes[name] = _lifecycle_state(node, full, 2.0) or "up"
        return out
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
