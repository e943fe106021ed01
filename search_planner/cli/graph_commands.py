"""``search-planner trigger search|characterization`` and ``search-planner status``: commanding and
inspecting a running graph (docs/cli.md). rclpy is imported only when one of them runs."""

from __future__ import annotations

import argparse
import time
from typing import Any

from search_planner.cli.common import UsageError, add_command, emit


def _graph_client():
    try:
        from search_planner.nodes import graph_client
    except ImportError as exc:
        raise UsageError(f"this command needs ROS 2 (rclpy) installed: {exc}") from None
    return graph_client


def run_trigger(args: argparse.Namespace) -> int:
    client = _graph_client()
    if args.wait <= 0:
        raise UsageError(f"--wait = {args.wait}: must be > 0")
    try:
        success, message = client.trigger(args.vehicle, args.wait, args.ros_args)
    except client.GraphError as exc:
        raise UsageError(str(exc)) from None
    emit(args, {"vehicle": args.vehicle, "success": success, "message": message},
         lambda: ("" if success else "refused: ") + message)
    return 0 if success else 1


def format_status(report: dict[str, Any]) -> str:
    lines = ["nodes:"] + [f"  {name}: {state}" for name, state in report["nodes"].items()]
    lines.append(f"diagnostics heard in {report['window_s']:g} s:")
    for name, d in report["diagnostics"].items():
        values = ", ".join(f"{k} {v}" for k, v in d["values"].items())
        lines.append(f"  {name}: {['OK', 'WARN', 'ERROR', 'STALE'][min(d['level'], 3)]} ({values})")
    if not report["diagnostics"]:
        lines.append("  none (the belief server publishes after each batch of detections; planners only when "
                     "they ignore an input)")
    lines.append("last plans:")
    for vehicle in ("characterization", "search"):
        path = report["paths"].get(vehicle)
        if path is None:
            lines.append(f"  {vehicle}/path: none published")
        else:
            when = time.strftime("%H:%M:%S", time.gmtime(path["stamp"]))
            lines.append(f"  {vehicle}/path: {path['waypoints']} waypoints ({max(path['waypoints'] - 1, 0)} moves "
                         f"ahead of the vehicle), published {when} UTC")
    if report["log_accuracy"] is not None:
        lines.append(f"  search/anticipated_log_accuracy: {report['log_accuracy']:.4f}")
    return "\n".join(lines)


def run_status(args: argparse.Namespace) -> int:
    client = _graph_client()
    if args.wait <= 0:
        raise UsageError(f"--wait = {args.wait}: must be > 0")
    found = client.status(args.wait, args.ros_args)
    report = {"window_s": args.wait, "nodes": found.nodes, "diagnostics": found.diagnostics, "paths": found.paths,
              "log_accuracy": found.log_accuracy}
    emit(args, report, lambda: format_status(report))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "trigger", "ask a running planner for a plan (calls <vehicle>/plan); exit 1 if refused",
                    run_trigger, scenario=False)
    p.add_argument("vehicle", choices=("search", "characterization"), help="which planner")
    p.add_argument("--wait", type=float, default=5.0, help="seconds to wait for the service and its answer (5)")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                   help="ROS arguments, e.g. --ros-args -r __ns:=/auv1")
    p = add_command(sub, "status", "the running graph: nodes, diagnostics counters, the last plan of each planner",
                    run_status, scenario=False)
    p.add_argument("--wait", type=float, default=2.0, help="seconds to listen for diagnostics (2)")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                   help="ROS arguments, e.g. --ros-args -r __ns:=/auv1")
