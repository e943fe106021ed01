"""Per-cell value tables ``g[i, k]`` of the planning objectives of docs/planning.md §Objectives.

Each objective is a sum over cells of a function of the cell's visit count, so one optimiser
serves them all: it maximises ``sum_i g[i, k_i]``. With ``evidence`` (a mission in flight,
docs/replanning.md §Values) the tables are conditioned on every measurement so far and ``k``
counts the further visits; ``evidence=None`` gives the mission-start tables.
"""

from __future__ import annotations

import numpy as np

from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.sensor_model import SensorModel

LOG_FLOOR = 1e-300


def search_values(model: SensorModel, env_belief: np.ndarray, max_visits: int,
                  evidence: CellEvidence | None = None) -> np.ndarray:
    """``log A_i(k)`` (eq. pathutility), or ``log A_i(k | Z, Y)``, ``k = 0..max_visits``."""
    if evidence is None:
        table = model.anticipated_accuracy(env_belief)
    else:
        table = model.anticipated_accuracy_given(model.evidence_groups(evidence, env_belief), env_belief)
    return np.log(np.maximum(table[:, : max_visits + 1], LOG_FLOOR))


def combined_values(model: SensorModel, env_belief: np.ndarray, max_visits: int,
                    evidence: CellEvidence | None = None) -> np.ndarray:
    """``log C_i(k)`` (eq. expUtilPathCompound), or ``log C_i(k | Z, Y)``."""
    if evidence is None:
        table = model.combined_accuracy(env_belief, max_visits)
    else:
        table = model.combined_accuracy_given(model.evidence_groups(evidence, env_belief), env_belief, max_visits)
    return np.log(np.maximum(table, LOG_FLOOR))


def combined_entropy_values(model: SensorModel, env_belief: np.ndarray, max_visits: int, beta: float,
                            evidence: CellEvidence | None = None) -> np.ndarray:
    """``J^X_i(k) + beta J^E_i(k)`` (paper §VII, the entropy baseline of the combined vehicle), or
    ``J^X(k | Z, Y) + beta J^E(k | Y)``."""
    if evidence is not None:
        groups = model.evidence_groups(evidence, env_belief)
        visits = range(max_visits + 1)
        return (model.object_entropy_table_given(groups, env_belief, visits)
                + beta * model.environment_entropy_table_given(groups, env_belief, visits))
    columns = [model.object_entropy_gain(env_belief, k) + beta * model.environment_entropy_gain(env_belief, k)
               for k in range(max_visits + 1)]
    return np.stack(columns, axis=1)


def once_values(cell_value: np.ndarray, max_visits: int) -> np.ndarray:
    """``g[i, k] = value_i`` for ``k >= 1``, 0 otherwise: objectives that count a cell once."""
    table = np.zeros((cell_value.size, max_visits + 1))
    table[:, 1:] = cell_value[:, None]
    return table


def calibrated_values(model: SensorModel, env_belief: np.ndarray, max_visits: int, weight: float, combined: bool,
                      evidence: CellEvidence | None = None) -> np.ndarray:
    """``g_i(k) − μ E_i(k)`` (docs/planning.md "Calibrated plans"): proposed's value (``log C_i`` for the
    combined vehicle, ``log A_i`` for the search vehicle) less ``μ = weight`` times the expected
    forecast error, or both conditioned on ``evidence``."""
    if combined:
        values = combined_values(model, env_belief, max_visits, evidence)
    else:
        values = search_values(model, env_belief, max_visits, evidence)
    if evidence is None:
        error = model.forecast_error(env_belief, max_visits, combined)
    else:
        groups = model.evidence_groups(evidence, env_belief)
        error = model.forecast_error_given(groups, env_belief, max_visits, combined)
    return values - weight * error
