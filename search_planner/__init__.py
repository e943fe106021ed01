"""search_planner: environment-aware search and characterization planning for AUVs.

Subpackages by concern: ``model`` (scenario, sensors, posteriors, values), ``planning`` (motion
models, optimiser, objectives), ``evaluation`` (Monte Carlo study, reports, figures), ``io``
(bags), ``cli`` and ``nodes`` (the only place that imports rclpy). The names users import most
are re-exported here, lazily, so ``import search_planner`` stays cheap.
"""

from __future__ import annotations

from search_planner.lazy_exports import lazy_exports

__version__ = "0.1.0"

__getattr__, __all__ = lazy_exports(__name__, {
    "model": ("Scenario", "ScenarioError", "load_scenario", "SensorModel", "BeliefState", "CellEvidence"),
    "planning": ("Planner", "PlanResult", "LanesModel"), "evaluation": ("Evaluation", "EvaluationResult"),
})
