"""Per-cell value tables ``g[i, k]`` of the planning objectives of docs/planning.md §Objectives.

Each objective is a sum over cells of a function of the cell's visit count, so one optimiser
serves them all: it maximises ``sum_i g[i, k_i]``.
"""

from __future__ import annotations

import numpy as np

from search_planner.model.sensor_model import SensorModel

LOG_FLOOR = 1e-300


def search_values(model: SensorModel, env_belief: np.ndarray, max_visits: int) -> np.ndarray:
    """``log A_i(k)`` (eq. pathutility), ``k = 0..max_visits``."""
    return np.log(np.maximum(model.anticipated_accuracy(env_belief)[:, : max_visits + 1], LOG_FLOOR))


def combined_values(model: SensorModel, env_belief: np.ndarray, max_visits: int) -> np.ndarray:
    """``log C_i(k)`` (eq. expUtilPathCompound)."""
    return np.log(np.maximum(model.combined_accuracy(env_belief, max_visits), LOG_FLOOR))


def combined_entropy_values(model: SensorModel, env_belief: np.ndarray, max_visits: int, beta: float) -> np.ndarray:
    """``J^X_i(k) + beta J^E_i(k)`` (paper §VII, the entropy baseline of the combined vehicle)."""
    columns = [model.object_entropy_gain(env_belief, k) + beta * model.environment_entropy_gain(env_belief, k)
               for k in range(max_visits + 1)]
    return np.stack(columns, axis=1)


def once_values(cell_value: np.ndarray, max_visits: int) -> np.ndarray:
    """``g[i, k] = value_i`` for ``k >= 1``, 0 otherwise: objectives that count a cell once."""
    table = np.zeros((cell_value.size, max_visits + 1))
    table[:, 1:] = cell_value[:, None]
    return table
