"""A real local Dask cluster (a scheduler and workers, each its own process, on 127.0.0.1 with free
ports): map_chunks and ``evaluate --scheduler`` give the ``--jobs 1`` results exactly, also when a
worker is killed (SIGKILL) mid-study (docs/cluster.md)."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from search_planner.evaluation import monte_carlo
from search_planner.evaluation.monte_carlo import MODES, Evaluation
from search_planner.local_cluster import local_cluster
from search_planner.model.scenario import load_scenario
from search_planner.parallel import map_chunks
from test.optional import need
from test.test_parallel import CHUNKS, seeded_sum

ROOT = Path(__file__).resolve().parents[1]


def _cluster(workers: int):
    need("distributed")
    return local_cluster(workers, env={"PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])})


@pytest.fixture(scope="module")
def cluster():
    with _cluster(2) as running:
        yield running


def _evaluate_json(*argv):
    run = subprocess.run([sys.executable, "-m", "search_planner", "evaluate", *argv, "--json"],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert isinstance(out.pop("seconds"), float)
    return out


def test_map_chunks_on_the_cluster_gives_the_in_process_results(cluster):
    address = cluster.address
    calls = []
    got = map_chunks(seeded_sum, CHUNKS, scheduler=address, progress=lambda d, n: calls.append((d, n)))
    assert got == map_chunks(seeded_sum, CHUNKS)  # bit for bit, in chunk order
    assert calls == [(d, len(CHUNKS)) for d in range(1, len(CHUNKS) + 1)]


@pytest.mark.parametrize("mode", ["separate", "combined"])
def test_evaluate_on_the_cluster_prints_the_jobs_1_json(cluster, mode):
    address = cluster.address
    argv = ("small", "--mode", mode, "--trials", "650", "--seed", "3")
    assert _evaluate_json(*argv, "--scheduler", address) == _evaluate_json(*argv, "--jobs", "1")


def test_plan_samples_pbar_on_the_cluster_as_with_jobs_1(cluster, capsys):
    from search_planner.cli.main import main

    argv = ["plan", "small", "--vehicle", "characterization", "--json"]
    assert main(argv) == 0
    local = json.loads(capsys.readouterr().out)
    assert main([*argv, "--scheduler", cluster.address]) == 0
    remote = json.loads(capsys.readouterr().out)
    local.pop("seconds"), remote.pop("seconds")
    assert remote == local and local["measured"]


def test_a_worker_killed_mid_study_loses_and_duplicates_no_trial(monkeypatch):
    monkeypatch.setattr(monte_carlo, "CHUNK", 40)  # 30 chunks: the kill lands mid-study
    evaluation = Evaluation(load_scenario("small"), "separate")
    trials, seed = 1200, 11
    expected = evaluation.run(trials, seed, jobs=1)
    with _cluster(2) as running:
        client, workers, killed = running.client, running.workers, []

        def kill_a_busy_worker(done: int, total: int) -> None:
            if killed:
                return
            busy = [addr for addr, keys in client.processing().items() if keys and addr in workers]
            if busy:
                workers[busy[0]].send_signal(signal.SIGKILL)
                workers[busy[0]].wait(timeout=10)
                killed.append((busy[0], done))

        result = evaluation.run(trials, seed, progress=kill_a_busy_worker, scheduler=running.address)
        assert killed and killed[0][1] < trials, "no worker was killed mid-study"
        assert list(client.scheduler_info()["workers"]) == [a for a in workers if a != killed[0][0]]
    for method in MODES["separate"]:
        assert result.error[method].tolist() == expected.error[method].tolist()
        assert result.performance[method].tolist() == expected.performance[method].tolist()
    assert result.summary() == expected.summary()
