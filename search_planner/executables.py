"""The package's executables (setup.py console scripts): each takes over SIGINT and SIGTERM, then
imports its program, so that a stop signal in its first second (while numpy, rclpy and the
message types load, or while the node is built) stops it as one later does: exit 0, no traceback
(docs/reliability.md "Signals at start-up"). Before the first line here runs, the signal meets
Python's own start-up (docs/reliability.md says what then happens).
"""

from __future__ import annotations

import os
import signal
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


def belief_server() -> int:
    return _run("search_planner.nodes.belief_server:main")


def characterization_planner() -> int:
    return _run("search_planner.nodes.planners:main_characterization")


def search_planner() -> int:
    return _run("search_planner.nodes.planners:main_search")


def simulated_sensor() -> int:
    return _run("search_planner.nodes.simulated_sensor:main")


def bringup() -> int:
    return _run("search_planner.nodes.bringup:main")


def command_line() -> int:
    return _run("search_planner.cli.main:main")
