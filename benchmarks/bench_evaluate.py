"""Monte Carlo evaluation of the paper scenario, 10,000 trials, on this 2-core machine.

Targets: ``evaluate paper --mode separate`` (re-plans the search path every trial) with 2 jobs
>= 3x faster than commit 4bc3659 run side by side in the same benchmark (issue 10), with the same
results; combined <= 30 s and separate <= 120 s with 2 jobs, memory flat in the number of trials
(issue 4). Also measured in the same run: one job (the parallel speed-up), and 2 jobs through a
local 2-worker Dask cluster (``--scheduler``: the cost of the cluster path).
"""

from __future__ import annotations

import json
import time
import tracemalloc

from search_planner.evaluation.monte_carlo import Evaluation
from search_planner.model.scenario import load_scenario

from .baseline import COMMIT, time_cli
from .timing import table

TRIALS = 10_000
TARGET_S = {"combined": 30.0, "separate": 120.0}
TARGET_RATIO = {"separate": 3.0}
REPEAT = {"separate": 2, "combined": 1}


def _peak_mib(evaluation: Evaluation, trials: int) -> float:
    tracemalloc.start()
    evaluation.run(trials, seed=0, jobs=1)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def _cli(mode: str, *extra: str, baseline: bool = False) -> tuple[float, dict]:
    seconds, out = time_cli(["evaluate", "paper", "--mode", mode, "--trials", str(TRIALS), "--seed", "0", "--json",
                             *extra], baseline=baseline)
    result = json.loads(out)
    result.pop("seconds")
    return seconds, result


def _same_as_baseline(old: dict, new: dict) -> bool:
    """Every number the baseline reports is equal (the JSON has gained fields since: intervals...)."""
    return old["trials"] == new["trials"] and all(
        new["methods"][m].get(k) == v for m, row in old["methods"].items() for k, v in row.items())


def _cluster_seconds(mode: str) -> tuple[float, dict] | None:
    try:
        from search_planner.local_cluster import local_cluster

        with local_cluster(workers=2) as cluster:
            return _cli(mode, "--scheduler", cluster.address)
    except ImportError:
        return None


def main() -> None:
    scenario = load_scenario("paper")
    side_rows, rows = [], []
    for mode in ("separate", "combined"):
        old = two = float("inf")
        for _ in range(REPEAT[mode]):  # interleaved, best of: both sides see the same load drift
            seconds, old_json = _cli(mode, "--jobs", "2", baseline=True)
            old = min(old, seconds)
            seconds, new_json = _cli(mode, "--jobs", "2")
            two = min(two, seconds)
        cluster = _cluster_seconds(mode)
        ratio = old / two
        target = TARGET_RATIO.get(mode)
        met = ratio >= target if target else None
        side_rows.append([mode, f"{old:.1f} s", f"{two:.1f} s", f"{ratio:.2f}x",
                          f">= {target:g}x" if target else "-", {True: "yes", False: "NO", None: "-"}[met],
                          "yes" if _same_as_baseline(old_json, new_json) else "NO",
                          "-" if cluster is None else f"{cluster[0]:.1f} s"
                          + ("" if cluster[1] == new_json else " (DIFFERENT)")])
        print(f"  measured {mode}: {COMMIT} {old:.1f} s, now {two:.1f} s ({ratio:.2f}x)", flush=True)

        evaluation = Evaluation(scenario, mode)
        sample = TRIALS if mode == "combined" else 2_000
        start = time.perf_counter()
        evaluation.run(sample, seed=0, jobs=1)
        one = (time.perf_counter() - start) * TRIALS / sample
        small, large = _peak_mib(evaluation, 250), _peak_mib(evaluation, 1000)
        rows.append([mode, f"{two:.1f} s", f"{one:.1f} s" + ("" if sample == TRIALS else f" (from {sample:,})"),
                     f"{one / two:.2f}x", f"{small:.2f} / {large:.2f} MiB", f"{large / small:.2f}",
                     f"<= {TARGET_S[mode]:g} s", "yes" if two <= TARGET_S[mode] else "NO"])
    print(table(f"benchmark: evaluate paper, {TRIALS:,} trials, 2 jobs, against {COMMIT} run side by side "
                "(wall time of the CLI, best of interleaved runs; issue 10)",
                ["mode", COMMIT, "now", "speed-up", "target", "met", "same results", "now on 2 Dask workers"],
                side_rows))
    print(table(f"benchmark: Monte Carlo evaluation, paper scenario, {TRIALS:,} trials (issue 4)",
                ["mode", "2 jobs", "1 job", "speed-up", "peak mem 250 / 1000 trials", "mem ratio", "target", "met"],
                rows))
