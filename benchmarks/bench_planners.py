"""Targets (issue 3), measured against baselines in the same run:

- paper search and combined plans proven optimal in <= 10 ms each and >= 50x faster than a
  general-purpose solver (the same problem as a MILP, solved by HiGHS through scipy);
- paper characterization with Nbar = 20 in <= 5 s, with exact Pbar in <= 60 s;
- the 40x40 / budget-400 search plan proven optimal in <= 2 s.
Exhaustive enumeration is the other baseline, stopped after a time limit where it cannot finish.
"""

from __future__ import annotations

import time

import numpy as np

from search_planner.model.scenario import load_scenario
from search_planner.planning.base import plan_value
from search_planner.planning.exhaustive import enumerate_plans
from search_planner.planning.lane_optimizer import optimise_lanes
from search_planner.planning.planner import Planner

from . import bench_survey
from .milp_baseline import solve_milp
from .timing import best_of, table

EXHAUSTIVE_LIMIT_S = 30.0


def exhaustive(lanes, values, limit: float) -> tuple[float | None, float, int]:
    """(best objective or None if stopped, seconds, plans enumerated)."""
    start, best, count = time.perf_counter(), -np.inf, 0
    for plan in enumerate_plans(lanes):
        best = max(best, plan_value(lanes, values, plan))
        count += 1
        if count % 1000 == 0 and time.perf_counter() - start > limit:
            return None, time.perf_counter() - start, count
    return best, time.perf_counter() - start, count


def _optimiser_case(label, planner, vehicle, target_ms, milp_limit, rows):
    scenario = planner.scenario
    lanes = planner.lanes(vehicle)
    values = planner.cell_values(vehicle, "proposed", scenario.env_prior).reshape(
        scenario.rows, scenario.cols, lanes.max_visits + 1)
    optimise_lanes(lanes, values)  # warm-up
    solution = optimise_lanes(lanes, values)
    ours = best_of(lambda: optimise_lanes(lanes, values), repeat=20 if target_ms < 100 else 3)
    start = time.perf_counter()
    milp_value, milp_proven = solve_milp(lanes, values, time_limit=milp_limit)
    milp_s = time.perf_counter() - start
    ex_value, ex_s, ex_count = exhaustive(lanes, values, EXHAUSTIVE_LIMIT_S)
    agree = abs(milp_value - solution.value) < 1e-6 and (ex_value is None or abs(ex_value - solution.value) < 1e-6)
    ratio = milp_s / ours
    met = ours * 1e3 <= target_ms and (ratio >= 50 if target_ms <= 10 else True) and solution.optimal
    rows.append([
        label, f"{ours * 1e3:.2f} ms", "yes" if solution.optimal else "no",
        f"{milp_s * 1e3:.0f} ms{'' if milp_proven else ' (not proven)'}", f"{ratio:.0f}x",
        f"{ex_s:.1f} s, {ex_count} plans" if ex_value is not None else f"stopped at {ex_s:.0f} s ({ex_count} plans)",
        f"<= {target_ms:g} ms" + (", >= 50x" if target_ms <= 10 else ""), "yes" if met else "NO",
        "yes" if agree else "NO",
    ])


def main() -> None:
    paper = Planner(load_scenario("paper"))
    rows: list[list[str]] = []
    _optimiser_case("paper search/proposed", paper, "search", 10, 600, rows)
    _optimiser_case("paper combined/proposed", paper, "combined", 10, 600, rows)
    _optimiser_case("paper40 search (40x40, budget 400)", Planner(load_scenario("paper40")), "search", 2000, 600, rows)
    print(table("benchmark: exact lane optimiser (issue 3)",
                ["case", "ours", "proven", "HiGHS MILP", "HiGHS/ours", "exhaustive", "target", "met",
                 "same optimum"], rows))

    char_rows = []
    for exact, target in ((False, 5.0), (True, 60.0)):
        paper.plan("characterization", "proposed", exact=exact)  # warm-up
        seconds = best_of(lambda exact=exact: paper.plan("characterization", "proposed", exact=exact), repeat=2)
        char_rows.append([f"paper characterization/proposed, {'exact Pbar' if exact else 'Nbar = 20'}",
                          f"{seconds:.2f} s", f"<= {target:g} s", "yes" if seconds <= target else "NO"])
    print(table("benchmark: characterization planning (issue 3)", ["case", "ours", "target", "met"], char_rows))
    bench_survey.main()  # issue 10: survey scale, side by side with 4bc3659
