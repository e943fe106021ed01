"""Evaluation (docs/results.md): simulated truth and measurements, the Monte Carlo study, reports, figures."""

from search_planner.evaluation.monte_carlo import BASELINE, MODES, Evaluation, EvaluationResult

__all__ = ["BASELINE", "MODES", "Evaluation", "EvaluationResult"]
