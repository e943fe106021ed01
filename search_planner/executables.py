"""The package's executables (setup.py console scripts): each takes over SIGINT and SIGTERM, then
imports its program, so that a stop signal in its first second (while numpy, rclpy and the
message types load, or while the node is built) stops it as one later does: exit 0, no traceback
(docs/reliability.md "Signals at start-up"). Before the first line here runs, the signal meets
Python's own start-up (docs/reliability.md says what then happens).
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from importlib import import_module


def _exit_at_once(_signum: int, _frame: object) -> None:
    os._exit(0)  # still importing: nothing is open or half-written yet


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def _run(target: str) -> int:
    """Run ``module:function``. A SIGINT or SIGTERM while its module is imported exits at once (an
    exception raised there would not do: numpy reports one raised inside its own import as an
    ImportError); one later raises KeyboardInterrupt, which the program handles as a stop, or
    which ends it here with exit 0."""
    signal.signal(signal.SIGINT, _exit_at_once)
    signal.signal(signal.SIGTERM, _exit_at_once)
    module, _, function = target.partition(":")
    main = getattr(import_module(module), function)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        code = main()
    except KeyboardInterrupt:
        code = 0
    # done: a signal while the interpreter finishes (rclpy may have put back the default action)
    # ends it with the same code
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda _signum, _frame: os._exit(code))
    return code


def _executable(target: str) -> Callable[[], int]:
    def main() -> int:
        return _run(target)

    main.__doc__ = f"The executable that runs {target}."
    return main


belief_server = _executable("search_planner.nodes.belief_server:main")
characterization_planner = _executable("search_planner.nodes.planners:main_characterization")
search_planner = _executable("search_planner.nodes.planners:main_search")
simulated_sensor = _executable("search_planner.nodes.simulated_sensor:main")
bringup = _executable("search_planner.nodes.bringup:main")
command_line = _executable("search_planner.cli.main:main")
