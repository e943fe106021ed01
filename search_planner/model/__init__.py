"""The model of the paper (docs/model.md): scenario, sensors, posteriors, values, beliefs.

Pure numpy; one module per concept, named after what it computes.
"""

from search_planner.model.belief import BeliefState, DetectionError
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import Mission, Scenario, ScenarioError, load_scenario, packaged_scenarios
from search_planner.model.sensor_model import SensorModel

__all__ = [
    "BeliefState", "CellEvidence", "DetectionError", "Mission", "Scenario", "ScenarioError", "SensorModel",
    "load_scenario", "packaged_scenarios",
]
