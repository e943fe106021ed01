"""The ROS 2 nodes: thin shells that translate messages (``msg_adapters``) and call the core.

A node executable stopped (SIGINT/SIGTERM) while it is still importing, before ``rclpy.init``
takes the signals over, exits with code 0 and no traceback, like one stopped later (docs/ros.md
"Starting and stopping").
"""

import signal
import sys
from pathlib import Path

EXECUTABLES = frozenset({"belief_server", "characterization_planner", "search_planner", "simulated_sensor",
                         "bringup", "planners"})


def _stopped_while_starting(_signum: int, _frame: object) -> None:
    raise SystemExit(0)


if Path(sys.argv[0]).stem in EXECUTABLES:
    for _signal in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_signal, _stopped_while_starting)
