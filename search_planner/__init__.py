"""search_planner: environment-aware search and characterization planning for AUVs.

Subpackages by concern: ``model`` (scenario, sensors, posteriors, values), ``planning`` (motion
models, optimiser, objectives), ``evaluation`` (Monte Carlo study, reports, figures), ``io``
(bags), ``cli`` and ``nodes`` (the only place that imports rclpy). The names users import most
are re-exported here, lazily, so ``import search_planner`` stays cheap.
"""

from __future__ import annotations

from search_planner.lazy_exports import lazy_exports

__version__ = "0.1.0"

_EXPORTS = {
    "Scenario": "search_planner.model", "ScenarioError": "search_planner.model",
    "load_scenario": "search_planner.model", "SensorModel": "search_planner.model",
    "BeliefState": "search_planner.model", "CellEvidence": "search_planner.model",
    "Planner": "search_planner.planning", "PlanResult": "search_planner.planning",
    "LanesModel": "search_planner.planning", "Evaluation": "search_planner.evaluation",
    "EvaluationResult": "search_planner.evaluation",
}
__all__ = sorted(_EXPORTS)
__getattr__ = lazy_exports(__name__, _EXPORTS)
