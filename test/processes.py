"""Nodes as real processes in tests: start, stop with SIGINT, SIGKILL with clean-up of exactly the
killed process's Fast DDS shared-memory segments. Every process started here is remembered, so
that one a test leaves running is stopped after it (conftest), and no later test meets its nodes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import IO

BIN = Path(sys.executable).parent
_STARTED: list[subprocess.Popen] = []


def popen(args: list[str], **kwargs) -> subprocess.Popen:
    """``subprocess.Popen``, remembered for :func:`stop_leftovers`."""
    process = subprocess.Popen(args, **kwargs)
    _STARTED.append(process)
    return process


def start(executable: Path | str, *params: str, log: IO | None = None, namespace: str = "") -> subprocess.Popen:
    """``executable --ros-args -p p1 -p p2 … [-r __ns:=namespace]``; output to ``log`` (a file) or a pipe."""
    args = [str(executable), "--ros-args"]
    for p in params:
        args += ["-p", p]
    if namespace:
        args += ["-r", f"__ns:={namespace}"]
    return popen(args, stdout=log or subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(processes: list[subprocess.Popen]) -> list[int]:
    """SIGINT each, then their exit codes (-9 if one had to be killed after 10 s)."""
    for p in processes:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    codes = []
    for p in processes:
        try:
            codes.append(p.wait(timeout=10))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            codes.append(-9)
    return codes


def stop_leftovers() -> list[str]:
    """Stop every remembered process that still runs (:func:`stop`); their command lines."""
    running = [p for p in _STARTED if p.poll() is None]
    _STARTED.clear()
    stop(running)
    return [" ".join(map(str, p.args)) for p in running]


def _mapped_shm(pid: int | str) -> set[str]:
    try:
        with open(f"/proc/{pid}/maps") as f:
            return {line.split(maxsplit=5)[5].strip() for line in f
                    if "/dev/shm/" in line and "fastdds" in line and len(line.split(maxsplit=5)) == 6}
    except OSError:
        return set()


def sigkill(process: subprocess.Popen) -> list[str]:
    """SIGKILL ``process`` and remove the ``/dev/shm/fastdds_*`` segments it mapped that no other
    process maps (never the shared port segments others use); the removed paths."""
    own = _mapped_shm(process.pid)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=10)
    others: set[str] = set()
    for pid in filter(str.isdigit, os.listdir("/proc")):
        others |= _mapped_shm(pid)
    removed = []
    for path in sorted(own - others):
        try:
            os.unlink(path)
            removed.append(path)
        except OSError:
            pass
    return removed
