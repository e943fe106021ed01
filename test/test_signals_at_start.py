"""A SIGINT in the first second of any executable stops it as one later does: exit 0, no
traceback (docs/reliability.md "Signals at start-up").

The delays count from the moment the executable's own code has taken over the stop signals
(SIGTERM caught, read from /proc/<pid>/status), not from the fork: before that the process is
still in Python's start-up (tens of milliseconds idle, over 100 ms under load), which no program
can handle (docs/reliability.md)."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time

import pytest

from test.optional import need

need("rclpy")

from search_planner.nodes.common import wait_until  # noqa: E402
from test.processes import BIN, popen  # noqa: E402
from test.ros_helpers import unique_namespace  # noqa: E402

ENV = {**os.environ, "PYTHONFAULTHANDLER": "1"}  # a process that hangs is aborted with its stacks
DELAYS = (0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0)  # seconds after the executable's code started
NODE_ARGS = ["--ros-args", "-p", "scenario:=small"]
EXECUTABLES = {
    "belief_server": NODE_ARGS,
    "characterization_planner": NODE_ARGS,
    "search_planner": NODE_ARGS + ["-p", "replan_on_update:=true"],
    "simulated_sensor": NODE_ARGS + ["-p", "speed:=5.0"],
    "bringup": NODE_ARGS,  # a whole mission takes several seconds
    "search-planner": ["evaluate", "paper", "--mode", "separate", "--trials", "100000"],  # minutes
}


def catches_sigterm(pid: int) -> bool:
    """Whether the process has a handler for SIGTERM (its own code runs: Python's start-up catches
    SIGINT only)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            caught = next(int(line.split()[1], 16) for line in f if line.startswith("SigCgt:"))
    except (OSError, StopIteration):
        return False
    return bool(caught & (1 << (signal.SIGTERM - 1)))


def interrupt(process: subprocess.Popen, delay: float, sent: dict) -> None:
    if wait_until(lambda: catches_sigterm(process.pid) or process.poll() is not None, timeout=60, poll=0.002):
        time.sleep(delay)
        sent[delay] = process.poll() is None
        process.send_signal(signal.SIGINT)


def finish(process: subprocess.Popen) -> tuple[int, str]:
    """Exit code and output; one that has not stopped 60 s after the signal is aborted, with its
    stacks in the output (faulthandler)."""
    try:
        output, _ = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGABRT)
        output, _ = process.communicate(timeout=30)
        output = "did not stop within 60 s:\n" + output
    return process.returncode, output


@pytest.mark.parametrize("executable", list(EXECUTABLES))
def test_sigint_in_the_first_second_exits_0_without_a_traceback(executable):
    processes = {}
    for delay in DELAYS:
        args = list(EXECUTABLES[executable])
        if args[0] == "--ros-args":  # one namespace each: they start side by side, and no other test sees them
            args += ["-r", f"__ns:={unique_namespace('sigint')}"]
        processes[delay] = popen([str(BIN / executable), *args], stdout=subprocess.PIPE,
                                            stderr=subprocess.STDOUT, text=True, env=ENV)
    sent: dict[float, bool] = {}
    threads = [threading.Thread(target=interrupt, args=(p, d, sent)) for d, p in processes.items()]
    try:
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=90)
        outcomes = {delay: finish(process) for delay, process in processes.items()}
    finally:
        for process in processes.values():
            if process.poll() is None:
                process.kill()
                process.wait()
    for delay, (code, output) in outcomes.items():
        assert sent.get(delay), f"{executable} had stopped before the SIGINT at {delay} s: {output}"
        assert code == 0 and "Traceback" not in output and "Fatal Python error" not in output, (delay, code, output)
