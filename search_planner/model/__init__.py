"""The model of the paper (docs/model.md): scenario, sensors, posteriors, values, beliefs.

Pure numpy; one module per concept, named after what it computes.
"""

from search_planner.lazy_exports import lazy_exports

__getattr__, __all__ = lazy_exports(__name__, {
    "belief": ("BeliefState", "DetectionError"), "cell_evidence": ("CellEvidence",),
    "scenario": ("Mission", "Scenario", "ScenarioError", "load_scenario", "packaged_scenarios"),
    "sensor_model": ("SensorModel",),
})
