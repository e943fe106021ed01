"""Targets (issue 9): evidence-conditioned value tables for 40x40 (``paper40``) <= 20 ms;
``evaluate --replan pass``, 10,000 trials, ``paper``, combined, 2 jobs <= 60 s.

Baselines measured in the same run: the mission-start tables (no evidence) and the open-loop
evaluation of the same trials. Table times are the best of 5 calls, each on evidence states met
for the first time (the per-state cache emptied before each call; the mission-start tables that
cells without evidence take are cached after the first call, as in a sequence of re-plans), and
again with every state cached (a re-plan, or a trial, that meets states seen before).
``python -m benchmarks replan``; ``BENCH_REPLAN_TRIALS=N`` runs N trials of the combined evaluation
instead of 10,000 and scales the time; the separate evaluation (no target, dominated by the sampled
characterization gain of each characterization re-plan) runs ``BENCH_REPLAN_SEPARATE_TRIALS``
(default 1,000) trials, scaled to 10,000.
"""

from __future__ import annotations

import os
import time

import numpy as np

from search_planner.evaluation.monte_carlo import Evaluation
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import load_scenario
from search_planner.planning.planner import Planner

from .timing import best_of, table

TABLES_TARGET_S = 0.020
EVALUATE_TARGET_S = 60.0


def _mid_mission_evidence(scenario, seed: int = 0) -> CellEvidence:
    """Half the rows measured once or twice (z and y), as after a long combined mission."""
    rng = np.random.default_rng(seed)
    evidence = CellEvidence.empty(scenario)
    cells = np.arange(scenario.n_cells // 2)
    cells = np.concatenate([cells, cells[rng.random(cells.size) < 0.3]])
    evidence.add_search(scenario, cells, rng.geometric(0.6, cells.size) - 1)
    evidence.add_environment(scenario, cells, rng.integers(0, scenario.n_env, cells.size))
    return evidence


def tables_rows() -> list[list[str]]:
    scenario = load_scenario("paper40")
    planner = Planner(scenario)
    evidence = _mid_mission_evidence(scenario)
    states = planner.model._state_tables
    rows = []
    for vehicle, method in (("search", "proposed"), ("combined", "proposed"), ("combined", "entropy")):
        def given(v=vehicle, m=method, cold=True):
            if cold:
                states.clear()
            planner.cell_values(v, m, scenario.env_prior, evidence=evidence)

        start = best_of(lambda v=vehicle, m=method: planner.cell_values(v, m, scenario.env_prior), 5)
        new = best_of(given, 5)
        cached = best_of(lambda v=vehicle, m=method: given(v, m, cold=False), 5)
        what = f"tables {vehicle}/{method}, paper40 (1600 cells, 800 with evidence)"
        rows.append([what, f"{new * 1e3:.1f} ms", f"{start * 1e3:.1f} ms (no evidence)", f"{new / start:.2f}x",
                     f"<= {TABLES_TARGET_S * 1e3:g} ms", "yes" if new <= TABLES_TARGET_S else "NO"])
        rows.append(["  the same, every state cached", f"{cached * 1e3:.1f} ms", f"{start * 1e3:.1f} ms (no evidence)",
                     f"{cached / start:.2f}x", "-", "-"])
    return rows


def _evaluate(mode: str, replan: str, trials: int) -> float:
    scenario = load_scenario("paper")
    start = time.perf_counter()
    Evaluation(scenario, mode, replan=replan).run(trials, seed=0, jobs=2)
    return time.perf_counter() - start


def evaluate_row(trials: int) -> list[str]:
    replan, never = _evaluate("combined", "pass", trials), _evaluate("combined", "never", trials)
    scaled = replan * 10_000 / trials
    note = "" if trials == 10_000 else f" (scaled from {trials:,})"
    return [f"evaluate --replan pass, paper, combined, 2 jobs, 10,000 trials{note}", f"{scaled:.1f} s",
            f"{never * 10_000 / trials:.1f} s (--replan never)", f"{replan / never:.1f}x",
            f"<= {EVALUATE_TARGET_S:g} s", "yes" if scaled <= EVALUATE_TARGET_S else "NO"]


def separate_row(trials: int) -> list[str]:
    replan, never = _evaluate("separate", "pass", trials), _evaluate("separate", "never", trials)
    note = "" if trials == 10_000 else f" (scaled from {trials:,})"
    return [f"evaluate --replan pass, paper, separate, 2 jobs, 10,000 trials{note}",
            f"{replan * 10_000 / trials:.1f} s", f"{never * 10_000 / trials:.1f} s (--replan never)",
            f"{replan / never:.1f}x", "-", "-"]


def main() -> None:
    trials = int(os.environ.get("BENCH_REPLAN_TRIALS", "10000"))
    separate = int(os.environ.get("BENCH_REPLAN_SEPARATE_TRIALS", "1000"))
    rows = [*tables_rows(), evaluate_row(trials), separate_row(separate)]
    print(table("benchmark: re-planning in flight (issue 9)", ["what", "time", "baseline", "ratio", "target", "met"],
                rows))
