"""Every node's parameters in one table per executable: what the nodes declare (default,
description, range) and what ``<executable> --help`` prints without starting ROS (docs/ros.md
"Parameters"). Validators stay with the nodes; this module imports no rclpy."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from search_planner.model.detection_window import DEFAULT_CAPACITY


@dataclass(frozen=True)
class Param:
    default: Any
    description: str
    read_only: bool = False
    low: float | None = None
    high: float | None = None
    shown: str | None = None  # the default as --help shows it, where the node takes it from the scenario


SEED_RANGE = {"low": 0, "high": 2**63 - 1}
SCENARIO = {"scenario": Param("paper", "path to a scenario YAML file or a packaged scenario's name", read_only=True)}
MANAGED = {"autostart": Param(True, "configure and activate at start; false: wait for a lifecycle manager "
                              "(<node>/change_state, docs/ros.md \"Managed nodes\")", read_only=True)}

BELIEF_SERVER = {
    **SCENARIO,
    **MANAGED,
    "state_file": Param("", "where the belief is persisted (atomically, after each batch) and restored from at "
                        "start; empty: not persisted", read_only=True),
    "publish_period": Param(0.02, "seconds between publications of a batch of detections", read_only=True,
                            low=0.001, high=10.0),
    "reset_state": Param(False, "start from the prior even if state_file holds a belief; the old file is kept as "
                         "<state_file>.<UTC time>.bak", read_only=True),
    "dedup_window": Param(DEFAULT_CAPACITY, "identities of applied detections remembered per topic (the latest by "
                          "stamp) to recognise resent ones (docs/reliability.md)", read_only=True, low=1,
                          high=10_000_000),
}


def _planner(prefix: str) -> dict[str, Param]:
    return {
        **SCENARIO,
        **MANAGED,
        "state_file": Param("", "where the planner's flight (published path, moves flown, progress) is persisted "
                            "after every change and resumed from at start; empty: not persisted", read_only=True),
        "method": Param("proposed", "planning method: proposed, entropy, lawnmower, no-env or calibrated"),
        "replan_on_update": Param(False, "re-plan in flight whenever the belief changes or the vehicle completes "
                                  f"a pass (otherwise only on {prefix}/plan); never before the first {prefix}/plan "
                                  "call unless plan_on_start"),
        "plan_on_start": Param(False, f"count as triggered from the start: with replan_on_update, plan as soon as "
                               f"the belief arrives instead of waiting for the first {prefix}/plan call"),
    }


CHARACTERIZATION_PLANNER = {
    **_planner("characterization"),
    "seed": Param(None, "seed of the sampled characterization gain (Pbar)", shown="the scenario's seed",
                  **SEED_RANGE),
    "exact": Param(False, "characterization gain with exact Pbar (enumeration) instead of sampling"),
}

SEARCH_PLANNER = {
    **_planner("search"),
    "mode": Param("separate", "separate: the search vehicle measures z only; combined: z and y, planned with the "
                  "combined objective"),
}

SIMULATED_SENSOR = {
    **SCENARIO,
    **MANAGED,
    "seed": Param(None, "seed of the ground truth and of every detection", read_only=True,
                  shown="the scenario's seed", **SEED_RANGE),
    "mode": Param("separate", "separate: a search path yields z; combined: z and y at each cell"),
    "rate": Param(0.0, "with speed 0: detections per second; 0 = as fast as possible (set at start)",
                  read_only=True, low=0.0, high=1e6),
    "speed": Param(0.0, "moves (cells) per second each vehicle flies; 0 = every path at once (set at start)",
                   read_only=True, low=0.0, high=1e6),
}

BRINGUP = {
    "mode": Param("separate", "separate (characterization then search vehicle) or combined"),
    "figure": Param("out/mission.png", "where to write the PNG of beliefs and paths; empty: none"),
    "timeout": Param(120.0, "seconds to wait for each step", low=1.0, high=1e5),
    "speed": Param(20.0, "cells per second the simulated vehicles fly; 0 = each path at once", low=0.0, high=1e6),
    "replan": Param("pass", "pass: re-plan each vehicle's rest of mission in flight after every completed pass; "
                    "never: fly the open-loop plans"),
    "record": Param("", "record the mission's topics to this rosbag2 folder; empty: no bag"),
    "storage": Param("mcap", "bag storage format: mcap or sqlite3"),
}

TABLES = {"belief_server": BELIEF_SERVER, "characterization_planner": CHARACTERIZATION_PLANNER,
          "search_planner": SEARCH_PLANNER, "simulated_sensor": SIMULATED_SENSOR, "bringup": BRINGUP}
SUMMARIES = {
    "belief_server": "per-cell beliefs from detections",
    "characterization_planner": "plans and re-plans the characterization vehicle's path",
    "search_planner": "plans and re-plans the search vehicle's path",
    "simulated_sensor": "seeded ground truth; flies the published paths and publishes detections and poses",
    "bringup": "the four nodes in one process flying a simulated mission",
}


def wants_help(args: Sequence[str] | None) -> bool:
    """``-h`` / ``--help`` among the arguments before ``--ros-args``."""
    import sys

    args = list(sys.argv[1:] if args is None else args)
    own = args[: args.index("--ros-args")] if "--ros-args" in args else args
    return "-h" in own or "--help" in own


def _rows(table: dict[str, Param]) -> list[str]:
    width = max(len(name) for name in table)
    lines = []
    for name, p in table.items():
        default = p.shown if p.shown is not None else repr(p.default)
        limits = f" [{p.low:g}, {p.high:g}]" if p.low is not None else ""
        lines.append(f"  {name.ljust(width)}  default {default}{limits}{', read-only' if p.read_only else ''}")
        lines.append(f"  {' ' * width}  {p.description}")
    return lines


def help_text(executable: str) -> str:
    """The usage and parameter table of one executable."""
    lines = [f"{executable}: {SUMMARIES[executable]} (docs/ros.md)", "",
             f"usage: {executable} [--ros-args -p NAME:=VALUE ... | --params-file FILE]", "", "parameters:",
             *_rows(TABLES[executable])]
    if executable == "bringup":
        lines += ["", "the nodes it runs take their own parameters too (-p applies to every node):"]
        for node in ("belief_server", "characterization_planner", "search_planner", "simulated_sensor"):
            lines += ["", f"{node}:", *_rows(TABLES[node])]
    return "\n".join(lines)
