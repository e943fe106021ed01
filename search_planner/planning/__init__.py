"""Planning (docs/planning.md): motion models, the exact optimiser, objectives, characterization gain."""

from search_planner.lazy_exports import lazy_exports

_EXPORTS = {
    "LanePlan": "search_planner.planning.base", "MotionModel": "search_planner.planning.base",
    "Pass": "search_planner.planning.base", "PlanError": "search_planner.planning.base",
    "plan_value": "search_planner.planning.base", "LanesModel": "search_planner.planning.lanes",
    "METHODS_OF": "search_planner.planning.planner", "MethodError": "search_planner.planning.planner",
    "Planner": "search_planner.planning.planner", "PlanResult": "search_planner.planning.planner",
}
__all__ = sorted(_EXPORTS)
__getattr__ = lazy_exports(__name__, _EXPORTS)
