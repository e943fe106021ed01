"""A real local Dask cluster (a scheduler and workers, each its own process, on 127.0.0.1 with free
ports): map_chunks and ``evaluate --scheduler`` give the ``--jobs 1`` results exactly, also when a
worker is killed (SIGKILL) mid-study (docs/cluster.md)."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from search_planner.evaluation import monte_carlo
from search_planner.evaluation.monte_carlo import MODES, Evaluation
from search_planner.model.scenario import load_scenario
from search_planner.parallel import map_chunks
from test.optional import need
from test.test_parallel import CHUNKS, seeded_sum

ROOT = Path(__file__).resolve().parents[1]
START_TIMEOUT_S = 60.0


@contextlib.contextmanager
def local_cluster(tmp: Path, workers: int):
    """Yield ``(address, client, {worker address: worker process})``; everything is stopped at the end."""
    distributed = need("distributed")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    file = tmp / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env, "cwd": ROOT}
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(file)], **quiet)]
    client = None
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not file.exists() or not file.read_text().strip():
            assert time.monotonic() < deadline and procs[0].poll() is None, "scheduler did not start"
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        procs += [subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                                    "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
                                    "--name", f"w{i}", "--death-timeout", "60"], **quiet)
                  for i in range(workers)]
        client = distributed.Client(address, timeout=START_TIMEOUT_S, set_as_default=False)
        client.wait_for_workers(workers, timeout=START_TIMEOUT_S)
        pids = client.run(os.getpid)  # {worker address: pid}
        by_pid = {p.pid: p for p in procs[1:]}
        yield address, client, {addr: by_pid[pid] for addr, pid in pids.items()}
    finally:
        if client is not None:
            client.close()
        for proc in reversed(procs):
            if proc.poll() is None:
                proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with local_cluster(tmp_path_factory.mktemp("dask"), workers=2) as running:
        yield running


def _evaluate_json(*argv):
    run = subprocess.run([sys.executable, "-m", "search_planner", "evaluate", *argv, "--json"],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert isinstance(out.pop("seconds"), float)
    return out


def test_map_chunks_on_the_cluster_gives_the_in_process_results(cluster):
    address, _, _ = cluster
    calls = []
    got = map_chunks(seeded_sum, CHUNKS, scheduler=address, progress=lambda d, n: calls.append((d, n)))
    assert got == map_chunks(seeded_sum, CHUNKS)  # bit for bit, in chunk order
    assert calls == [(d, len(CHUNKS)) for d in range(1, len(CHUNKS) + 1)]


@pytest.mark.parametrize("mode", ["separate", "combined"])
def test_evaluate_on_the_cluster_prints_the_jobs_1_json(cluster, mode):
    address, _, _ = cluster
    argv = ("small", "--mode", mode, "--trials", "650", "--seed", "3")
    assert _evaluate_json(*argv, "--scheduler", address) == _evaluate_json(*argv, "--jobs", "1")


def test_a_worker_killed_mid_study_loses_and_duplicates_no_trial(tmp_path, monkeypatch):
    monkeypatch.setattr(monte_carlo, "CHUNK", 40)  # 30 chunks: the kill lands mid-study
    evaluation = Evaluation(load_scenario("small"), "separate")
    trials, seed = 1200, 11
    expected = evaluation.run(trials, seed, jobs=1)
    with local_cluster(tmp_path, workers=2) as (address, client, workers):
        killed = []

        def kill_a_busy_worker(done: int, total: int) -> None:
            if killed:
                return
            busy = [addr for addr, keys in client.processing().items() if keys and addr in workers]
            if busy:
                workers[busy[0]].send_signal(signal.SIGKILL)
                workers[busy[0]].wait(timeout=10)
                killed.append((busy[0], done))

        result = evaluation.run(trials, seed, progress=kill_a_busy_worker, scheduler=address)
        assert killed and killed[0][1] < trials, "no worker was killed mid-study"
        assert list(client.scheduler_info()["workers"]) == [a for a in workers if a != killed[0][0]]
    for method in MODES["separate"]:
        assert result.error[method].tolist() == expected.error[method].tolist()
        assert result.performance[method].tolist() == expected.performance[method].tolist()
    assert result.summary() == expected.summary()
