"""The model of the paper (docs/model.md): scenario, sensors, posteriors, values, beliefs.

Pure numpy; one module per concept, named after what it computes.
"""

from search_planner.lazy_exports import lazy_exports

_EXPORTS = {
    "BeliefState": "search_planner.model.belief", "DetectionError": "search_planner.model.belief",
    "CellEvidence": "search_planner.model.cell_evidence", "Mission": "search_planner.model.scenario",
    "Scenario": "search_planner.model.scenario", "ScenarioError": "search_planner.model.scenario",
    "load_scenario": "search_planner.model.scenario", "packaged_scenarios": "search_planner.model.scenario",
    "SensorModel": "search_planner.model.sensor_model",
}
__all__ = sorted(_EXPORTS)
__getattr__ = lazy_exports(__name__, _EXPORTS)
