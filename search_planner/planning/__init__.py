"""Planning (docs/planning.md): motion models, the exact optimiser, objectives, characterization gain."""

from search_planner.lazy_exports import lazy_exports

__getattr__, __all__ = lazy_exports(__name__, {
    "base": ("LanePlan", "MotionModel", "Pass", "PlanError", "plan_value"), "lanes": ("LanesModel",),
    "planner": ("METHODS_OF", "MethodError", "Planner", "PlanResult"),
})
