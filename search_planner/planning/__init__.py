"""Planning (docs/planning.md): motion models, the exact optimiser, objectives, characterization gain."""

from search_planner.planning.base import LanePlan, MotionModel, Pass, PlanError, plan_value
from search_planner.planning.lanes import LanesModel
from search_planner.planning.planner import METHODS_OF, MethodError, Planner, PlanResult

__all__ = [
    "METHODS_OF", "LanePlan", "LanesModel", "MethodError", "MotionModel", "Pass", "PlanError", "PlanResult",
    "Planner", "plan_value",
]
