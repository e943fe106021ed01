"""A throwaway Dask cluster on this machine: a scheduler and workers, each its own process, on
127.0.0.1 with free ports (docs/cluster.md "Trying it locally"). For tests, benchmarks and trying
``--scheduler`` out; a real cluster is started with the ``dask scheduler`` / ``dask worker`` commands."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from search_planner.parallel import connect

START_TIMEOUT_S = 60.0


@dataclass
class LocalCluster:
    """The running cluster: its address, a client, and each worker's process by worker address."""

    address: str
    client: Any
    workers: dict[str, subprocess.Popen] = field(default_factory=dict)


def _stop(procs: list[subprocess.Popen]) -> None:
    for proc in reversed(procs):
        if proc.poll() is None:
            proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@contextlib.contextmanager
def local_cluster(workers: int = 2, threads: int = 1, env: dict[str, str] | None = None) -> Iterator[LocalCluster]:
    """Start a scheduler and ``workers`` single-process workers (no nanny: a killed worker stays
    dead); yield once all have joined; stop every process at the end. If the calling process is
    itself killed (SIGKILL) the cluster outlives it: stop the scheduler by hand, and its workers
    exit on their own 60 s later."""
    env = {**os.environ, **(env or {})}
    quiet: dict[str, Any] = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    procs: list[subprocess.Popen] = []
    client = None
    with tempfile.TemporaryDirectory(prefix="search-planner-dask-") as tmp:
        file = Path(tmp) / "scheduler.json"
        try:
            procs.append(subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
                                           "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
                                          **quiet))
            deadline = time.monotonic() + START_TIMEOUT_S
            while not file.exists() or not file.read_text().strip():
                if time.monotonic() > deadline or procs[0].poll() is not None:
                    raise RuntimeError("the Dask scheduler did not start")
                time.sleep(0.1)
            address = json.loads(file.read_text())["address"]
            procs += [subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nthreads", str(threads),
                                        "--no-nanny", "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{i}",
                                        "--death-timeout", str(START_TIMEOUT_S)], **quiet)
                      for i in range(workers)]
            client = connect(address)
            client.wait_for_workers(workers, timeout=START_TIMEOUT_S)
            by_pid = {p.pid: p for p in procs[1:]}
            pids = client.run(os.getpid)  # {worker address: pid}
            yield LocalCluster(address, client, {addr: by_pid[pid] for addr, pid in pids.items()})
        finally:
            if client is not None:
                client.close()
            _stop(procs)
