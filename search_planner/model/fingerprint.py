"""The fingerprint of a scenario's model: what a saved belief depends on (docs/reliability.md).

A SHA-256 over the grid geometry, the sensors and the priors (names, dtypes, shapes and bytes of
the arrays), not over the file's text: reformatting or re-commenting a scenario file, or changing
its missions, keeps the fingerprint; any change to what the belief update uses changes it.
"""

from __future__ import annotations

import numpy as np

from search_planner.io.belief_file import array_digest
from search_planner.model.scenario import Scenario


def model_arrays(scenario: Scenario) -> dict[str, np.ndarray]:
    """Every quantity the per-cell belief update depends on, as arrays."""
    return {
        "grid.shape": np.array([scenario.rows, scenario.cols], dtype=np.int64),
        "grid.geometry": np.array([scenario.resolution, *scenario.origin], dtype=np.float64),
        "grid.frame_id": np.frombuffer(scenario.frame_id.encode(), dtype=np.uint8),
        "objects.prior": scenario.object_prior,
        "sensor.detection": scenario.detection,
        "sensor.false_alarm": scenario.false_alarm,
        "sensor.environment": scenario.env_sensor,
        "environment.prior": scenario.env_prior,
    }


def model_fingerprint(scenario: Scenario) -> str:
    """The fingerprint (hex SHA-256) of ``scenario``'s model; a rotated grid and a survey area add their
    rotation and survey mask (which detections are taken), a whole north-aligned grid keeps its digest."""
    arrays = model_arrays(scenario)
    if scenario.rotation != 0.0:
        arrays["grid.rotation"] = np.array([scenario.rotation], dtype=np.float64)
    if scenario.lanes is not None:
        arrays["grid.survey"] = scenario.lanes.survey.astype(np.uint8)
    return array_digest(arrays)
