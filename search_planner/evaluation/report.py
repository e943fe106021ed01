"""Readable output of ``search-planner evaluate``."""

from __future__ import annotations

from pathlib import Path

from search_planner.evaluation.monte_carlo import BASELINE, EvaluationResult
from search_planner.model.scenario import Scenario


def format_evaluation(scenario: Scenario, result: EvaluationResult, figures: list[Path]) -> str:
    summary, quantiles = result.summary(), result.quantiles()
    lines = [f"{scenario.name}, {result.mode} mode: {result.trials} trials, seed {result.seed}, "
             f"{result.seconds:.1f} s; error reduction against '{BASELINE[result.mode]}'", "",
             f"{'method':<10s} {'error mean':>10s} {'median':>8s} {'q10..q90':>15s}   {'perf mean':>9s} "
             f"{'median':>8s} {'q10..q90':>15s}   {'error reduction':>15s}"]
    for method, row in summary.items():
        q = quantiles[method]
        lines.append(f"{method:<10s} {row['error_mean']:>10.4f} {row['error_median']:>8.4f} "
                     f"{q['error'][0]:>7.3f}..{q['error'][3]:<6.3f}   {row['perf_mean']:>9.3f} "
                     f"{row['perf_median']:>8.3f} {q['perf'][0]:>7.2f}..{q['perf'][3]:<6.2f}   "
                     f"{row['error_reduction']:>14.1%}")
    if figures:
        lines += ["", "figures:", *[f"  {p}" for p in figures]]
    return "\n".join(lines)
