"""search_planner: environment-aware search and characterization planning for AUVs.

Subpackages by concern: ``model`` (scenario, sensors, posteriors, values), ``planning`` (motion
models, optimiser, objectives), ``evaluation`` (Monte Carlo study, reports, figures), ``io``
(bags), ``cli`` and ``nodes`` (the only place that imports rclpy). The names users import most
are re-exported here, lazily, so ``import search_planner`` stays cheap.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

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


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'search_planner' has no attribute {name!r}")
