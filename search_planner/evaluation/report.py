"""Readable output of ``search-planner evaluate``."""

from __future__ import annotations

from pathlib import Path

from search_planner.evaluation.monte_carlo import BASELINE, EvaluationResult
from search_planner.model.scenario import Scenario


def format_evaluation(scenario: Scenario, result: EvaluationResult, figures: list[Path]) -> str:
    summary, quantiles = result.summary(), result.quantiles()
    lines = [f"{scenario.name}, {result.mode} mode: {result.trials} trials, seed {result.seed}, "
             f"{result.seconds:.1f} s; error reduction against '{BASELINE[result.mode]}'", "",
             f"{'method':<10s} {'error mean [95 % CI]':>26s} {'median':>8s} {'q10..q90':>15s}   "
             f"{'perf mean [95 % CI]':>26s} {'median':>8s} {'q10..q90':>15s}   {'error reduction [95 % CI]':>28s}"]
    for method, row in summary.items():
        q = quantiles[method]
        e_ci, p_ci, r_ci = row["error_mean_ci"], row["perf_mean_ci"], row["error_reduction_ci"]
        lines.append(f"{method:<10s} {row['error_mean']:>8.4f} [{e_ci[0]:.4f}, {e_ci[1]:.4f}] "
                     f"{row['error_median']:>8.4f} {q['error'][0]:>7.3f}..{q['error'][3]:<6.3f}   "
                     f"{row['perf_mean']:>8.3f} [{p_ci[0]:.3f}, {p_ci[1]:.3f}] {row['perf_median']:>8.3f} "
                     f"{q['perf'][0]:>7.2f}..{q['perf'][3]:<6.2f}   "
                     f"{row['error_reduction']:>7.1%} [{r_ci[0]:6.1%}, {r_ci[1]:6.1%}]")
    lines += ["", "95 % intervals: normal for the means, delta method for the error reduction "
              "(paired trials; docs/trade-studies.md)."]
    if figures:
        lines += ["", "figures:", *[f"  {p}" for p in figures]]
    return "\n".join(lines)
