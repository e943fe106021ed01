"""``search-planner record | replay | play``: recording, offline replay and live replay of mission bags."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from .bags import BagError, ReplayResult, detection_messages, replay_bag
from .scenario import load_scenario, scenario_text


def replay(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    scenario = load_scenario(args.scenario) if args.scenario else None
    result = replay_bag(args.bag, scenario)
    if args.figures:
        from .figures import plot_mission

        plot_mission(result.scenario, result.state.environment(), result.state.objects(), None,
                     {"search (re-planned)": result.search_plan}, Path(args.figures) / "replay.png")
    return result.to_json(), format_replay(args.bag, result)


def format_replay(bag: str, result: ReplayResult) -> str:
    s, state, plan = result.scenario, result.state, result.search_plan
    certainty = state.object_certainty()
    lines = [f"replay of {bag} on scenario {s.name}: {state.counters.applied} detections applied, "
             f"{state.counters.dropped} dropped",
             f"final belief: mean object certainty {certainty.mean():.4f} (prior {s.object_prior.max():.4f}), "
             f"cells with a detection {int((state.evidence.log_lik_z != 0).any(axis=(1, 2)).sum())}",
             f"search plan on the final belief: cost {plan.cost}, objective {plan.objective:.6f}, "
             f"{len(plan.measured)} measurements"]
    for path in result.recorded_paths:
        lines.append(f"recorded {path.topic}: {len(path.measured)} measured cells; re-planned at that point: "
                     f"{'identical' if path.matches else 'DIFFERENT'}")
    return "\n".join(lines)


def _ros_args(argv_ros: list[str]) -> list[str]:
    return ["search-planner", "--ros-args", *argv_ros] if argv_ros else ["search-planner"]


def record(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from .nodes.recorder import BagRecorder

    text = None
    if args.scenario:
        load_scenario(args.scenario)  # validate
        text = scenario_text(args.scenario)
    from .nodes.common import RCLError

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
        recorder.destroy_node()
        rclpy.try_shutdown()
    total = sum(counts.values())
    return ({"bag": str(args.bag), "messages": counts, "total": total, "seconds": time.monotonic() - start},
            f"recorded {total} messages to {args.bag}: " + ", ".join(f"{t} {n}" for t, n in counts.items() if n))


def _publish(publisher, raw: bytes, topic: str, patience: float = 1.0) -> None:
    """Publish, waiting up to ``patience`` s while the reliable writer's history is full."""
    from .nodes.common import RCLError

    deadline = time.monotonic() + patience
    while True:
        try:
            publisher.publish(raw)
            return
        except RCLError as exc:
            if time.monotonic() > deadline:
                raise BagError(f"cannot publish on {topic}: the subscribers are not keeping up ({exc})") from None
            time.sleep(0.01)


def play(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    import rclpy
    from geometry_msgs.msg import PointStamped

    from .nodes.common import DETECTION_QOS, RCLError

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
                while time.monotonic() < due:
                    time.sleep(min(0.005, due - time.monotonic()))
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
