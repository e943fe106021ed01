"""search_planner.parallel.map_chunks in this process and on local processes (docs/cluster.md);
the Dask backend against a real cluster is in test_dask_cluster.py."""

import math
import socket
import subprocess
import sys

import numpy as np
import pytest

from search_planner import parallel
from search_planner.parallel import ClusterError, map_chunks


def seeded_sum(chunk: tuple[int, int]) -> float:
    """A chunk's result that depends only on the chunk (its seed travels inside it)."""
    seed, size = chunk
    return float(np.random.default_rng(seed).standard_normal(size).sum())


def fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("chunk 3 is bad")
    return x


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


CHUNKS = [(seed, 50 + 7 * seed) for seed in range(9)]


def test_in_process_results_in_chunk_order_with_progress():
    calls = []
    assert map_chunks(math.factorial, [5, 0, 3, 10], progress=lambda d, n: calls.append((d, n))) == [
        120, 1, 6, 3628800]
    assert calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert map_chunks(math.factorial, []) == []


@pytest.mark.parametrize("jobs", [2, 3])
def test_processes_give_the_in_process_results(jobs):
    expected = [float(np.random.default_rng(s).standard_normal(n).sum()) for s, n in CHUNKS]
    calls = []
    got = map_chunks(seeded_sum, CHUNKS, jobs=jobs, progress=lambda d, n: calls.append((d, n)))
    assert got == expected  # bit for bit, in chunk order
    assert calls == [(d, len(CHUNKS)) for d in range(1, len(CHUNKS) + 1)]


def test_more_jobs_than_chunks_and_a_single_chunk():
    assert map_chunks(math.factorial, [4, 6], jobs=8) == [24, 720]
    assert map_chunks(math.factorial, [7], jobs=2) == [5040]


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_chunk_raises_its_error(jobs):
    with pytest.raises(ValueError, match="chunk 3 is bad"):
        map_chunks(fail_on_three, range(6), jobs=jobs)


def test_jobs_must_be_positive():
    with pytest.raises(ValueError, match="jobs = 0"):
        map_chunks(math.factorial, [1], jobs=0)


def test_no_scheduler_at_the_address_is_a_cluster_error(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 1.0)
    address = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(ClusterError, match="cannot connect"):
        map_chunks(math.factorial, [1, 2], scheduler=address)


def test_without_distributed_a_cluster_error_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(ClusterError, match=r"search_planner\[cluster\]"):
        map_chunks(math.factorial, [1], scheduler="tcp://127.0.0.1:1")


@pytest.mark.parametrize("address", ["bogus::", "tcp://host-without-port"])
def test_evaluate_with_a_malformed_scheduler_address_exits_2(address):
    run = subprocess.run([sys.executable, "-m", "search_planner", "evaluate", "small", "--mode", "combined",
                          "--trials", "5", "--scheduler", address], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and f"scheduler = {address!r}" in run.stderr
    assert "Traceback" not in run.stderr


@pytest.mark.parametrize("jobs", [1, 2])
def test_evaluation_reports_trials_done_and_matches_one_job(monkeypatch, jobs):
    from search_planner.evaluation import monte_carlo
    from search_planner.model.scenario import load_scenario

    monkeypatch.setattr(monte_carlo, "CHUNK", 30)  # 95 trials: chunks of 30, 30, 30, 5
    evaluation = monte_carlo.Evaluation(load_scenario("small"), "combined")
    calls = []
    result = evaluation.run(95, seed=4, jobs=jobs, progress=lambda d, n: calls.append((d, n)))
    assert calls == [(30, 95), (60, 95), (90, 95), (95, 95)]
    monkeypatch.setattr(monte_carlo, "CHUNK", 200)  # one chunk, in process
    reference = evaluation.run(95, seed=4)
    for method in monte_carlo.MODES["combined"]:
        assert result.error[method].tolist() == reference.error[method].tolist()
        assert result.performance[method].tolist() == reference.performance[method].tolist()
