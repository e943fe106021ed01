"""Targets (issue 4): 10,000 trials of the paper scenario on this 2-core machine, combined <= 30 s,
separate (re-plans the search path every trial) <= 120 s; memory flat in the number of trials.

Baselines measured in the same run: one worker process (the parallel speed-up), and the peak
traced memory of a run with 4x fewer trials (flat memory: ratio close to 1).
"""

from __future__ import annotations

import time
import tracemalloc

from search_planner.evaluation.monte_carlo import Evaluation
from search_planner.model.scenario import load_scenario

from .timing import table

TARGET_S = {"combined": 30.0, "separate": 120.0}


def _peak_mib(evaluation: Evaluation, trials: int) -> float:
    tracemalloc.start()
    evaluation.run(trials, seed=0, jobs=1)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def main() -> None:
    scenario = load_scenario("paper")
    rows = []
    for mode in ("combined", "separate"):
        evaluation = Evaluation(scenario, mode)
        start = time.perf_counter()
        evaluation.run(10_000, seed=0, jobs=2)
        two = time.perf_counter() - start
        sample = 10_000 if mode == "combined" else 2_000
        start = time.perf_counter()
        evaluation.run(sample, seed=0, jobs=1)
        one = (time.perf_counter() - start) * 10_000 / sample
        small, large = _peak_mib(evaluation, 250), _peak_mib(evaluation, 1000)
        rows.append([mode, f"{two:.1f} s", f"{one:.1f} s" + ("" if sample == 10_000 else f" (from {sample:,})"),
                     f"{one / two:.2f}x", f"{small:.2f} / {large:.2f} MiB", f"{large / small:.2f}",
                     f"<= {TARGET_S[mode]:g} s", "yes" if two <= TARGET_S[mode] else "NO"])
    print(table("benchmark: Monte Carlo evaluation, paper scenario, 10,000 trials (issue 4)",
                ["mode", "2 jobs", "1 job", "speed-up", "peak mem 250 / 1000 trials", "mem ratio", "target", "met"],
                rows))
