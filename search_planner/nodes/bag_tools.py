"""``search-planner record | play``: the ROS 2 side of the bag commands (docs/bags.md)."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from search_planner.io.bags import BagError, detection_messages
from search_planner.model.scenario import load_scenario, scenario_text
from search_planner.nodes.common import DETECTION_QOS, RCLError
from search_planner.nodes.recorder import BagRecorder


def _ros_args(argv_ros: list[str]) -> list[str]:
    return ["search-planner", "--ros-args", *argv_ros] if argv_ros else ["search-planner"]


def record_bag(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    text = None
    if args.scenario:
        load_scenario(args.scenario)  # validate
        text = scenario_text(args.scenario)
    rclpy.init(args=_ros_args(args.ros_args))
    try:
        recorder = BagRecorder(args.bag, args.storage, text, args.mode)
    except RCLError as exc:
        rclpy.try_shutdown()
        raise BagError(f"record {args.bag}: ROS 2 error: {exc}") from None
    executor = SingleThreadedExecutor()
    executor.add_node(recorder)
    start = time.monotonic()
    try:
        while rclpy.ok() and (args.duration is None or time.monotonic() - start < args.duration):
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        counts = recorder.close()
        publishers = sum(recorder.count_publishers(topic) for topic in counts) if rclpy.ok() else None
        recorder.destroy_node()
        rclpy.try_shutdown()
    total = sum(counts.values())
    if total == 0:
        _nothing_recorded(args.bag, publishers, time.monotonic() - start)
    return ({"bag": str(args.bag), "messages": counts, "total": total, "seconds": time.monotonic() - start},
            f"recorded {total} messages to {args.bag}: " + ", ".join(f"{t} {n}" for t, n in counts.items() if n))


def _nothing_recorded(bag: str, publishers: int | None, seconds: float) -> None:
    """An empty recording is an error (exit 2): the empty bag it created is removed, and the reason given."""
    import shutil

    shutil.rmtree(bag, ignore_errors=True)
    why = ("no node publishes any of the mission topics (is the graph running, in this ROS_DOMAIN_ID and "
           "namespace?)" if publishers == 0 else "no message arrived on the mission topics")
    raise BagError(f"record {bag}: 0 messages in {seconds:.1f} s: {why}; no bag written")


def _publish(publisher, raw: bytes, topic: str, patience: float = 1.0) -> None:
    """Publish, waiting up to ``patience`` s while the reliable writer's history is full."""
    deadline = time.monotonic() + patience
    while True:
        try:
            publisher.publish(raw)
            return
        except RCLError as exc:
            if time.monotonic() > deadline:
                raise BagError(f"cannot publish on {topic}: the subscribers are not keeping up ({exc})") from None
            time.sleep(0.01)


def sleep_until(due: float, clock: Callable[[], float] = time.monotonic,
                sleep: Callable[[float], None] = time.sleep) -> None:
    """Sleep in steps of at most 5 ms until ``clock()`` reaches ``due``; one clock read per step, so
    a step never asks for a negative time when ``due`` passes between two reads."""
    while (left := due - clock()) > 0:
        sleep(min(0.005, left))


def play_bag(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    if args.rate < 0:
        raise BagError(f"--rate = {args.rate}: must be >= 0 (0: as fast as possible)")
    messages = detection_messages(args.bag)
    rclpy.init(args=_ros_args(args.ros_args))
    node = rclpy.create_node("bag_player")
    try:
        publishers = {t: node.create_publisher(PointStamped, t, DETECTION_QOS) for t in {t for t, _, _ in messages}}
        deadline = time.monotonic() + args.wait
        while time.monotonic() < deadline and not all(p.get_subscription_count() for p in publishers.values()):
            time.sleep(0.01)
        time.sleep(0.2)  # let the subscribers' side of discovery finish too
        first, start = messages[0][1], time.monotonic()
        for topic, stamp, raw in messages:
            if args.rate > 0:
                due = start + (stamp - first) / 1e9 / args.rate
                sleep_until(due)
            _publish(publishers[topic], raw, topic)
        time.sleep(0.2)
    except RCLError as exc:
        raise BagError(f"play {args.bag}: ROS 2 error: {exc}") from None
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    seconds = time.monotonic() - start
    return ({"bag": str(args.bag), "published": len(messages), "seconds": seconds},
            f"published {len(messages)} detections from {args.bag} in {seconds:.2f} s")
