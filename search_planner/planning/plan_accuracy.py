"""A path's anticipated accuracy as numbers people can read (docs/planning.md "Accuracy per cell").

The search objective ``sum_i log A_i(k_i)`` (or ``log C_i(k_i)`` in combined mode) is a product
of thousands of probabilities: ``exp`` of it underflows on survey-sized grids. What stays
readable is its geometric mean per cell: over the survey area, and over the cells the mission
searches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import Scenario
from search_planner.model.sensor_model import SensorModel
from search_planner.planning.planner import PlanResult


def cell_accuracy(scenario: Scenario, result: PlanResult, env_belief: np.ndarray,
                  model: SensorModel | None = None, evidence: CellEvidence | None = None) -> np.ndarray | None:
    """Per cell and number of (further) visits the anticipated accuracy of the path's cells:
    ``A_i(k)`` (eq:estimationaccuracy) for a search path and for ``no-env`` (which plans with it),
    ``C_i(k)`` for a combined path, conditioned on ``evidence`` when given (a mission in flight,
    docs/replanning.md); None for characterization (its objective is no accuracy)."""
    model = model or SensorModel.for_scenario(scenario)
    k_max = result.lanes.max_visits
    groups = None if evidence is None else model.evidence_groups(evidence, env_belief)
    if result.vehicle == "search" or result.method == "no-env":
        table = (model.anticipated_accuracy(env_belief) if groups is None
                 else model.anticipated_accuracy_given(groups, env_belief))
        return table[:, : k_max + 1]
    if result.vehicle == "combined":
        return (model.combined_accuracy(env_belief, k_max) if groups is None
                else model.combined_accuracy_given(groups, env_belief, k_max))
    return None


@dataclass(frozen=True)
class MeanAccuracy:
    """Geometric means of the per-cell anticipated accuracy of a path."""

    area: float  # over the survey area's cells
    searched: float | None  # over the cells searched at least once (before or on the path); None: none
    area_cells: int
    searched_cells: int

    def line(self) -> str:
        searched = "-" if self.searched is None else f"{self.searched:.4f}"
        return (f"mean cell accuracy {self.area:.4f} over the area ({self.area_cells} cells), {searched} over "
                f"the {self.searched_cells} searched cells")


def geometric_means(accuracy: np.ndarray, visits: np.ndarray, past_visits: np.ndarray,
                    area: np.ndarray) -> MeanAccuracy:
    """``exp(mean_i log acc[i, k_i])`` over the cells of ``area`` and over those with ``past + k_i >= 1``.

    ``accuracy [K, k_max+1]`` per cell and further visits, ``visits`` and ``past_visits`` per cell
    ``[rows, cols]`` (the path's further visits; the searches made before it), ``area`` a bool mask.
    """
    k = np.asarray(visits).reshape(-1)
    per_cell = np.log(np.maximum(np.asarray(accuracy)[np.arange(k.size), k], 1e-300))
    inside = np.asarray(area, dtype=bool).reshape(-1)
    searched = inside & ((k + np.asarray(past_visits).reshape(-1)) > 0)
    return MeanAccuracy(area=float(np.exp(per_cell[inside].mean())),
                        searched=float(np.exp(per_cell[searched].mean())) if searched.any() else None,
                        area_cells=int(inside.sum()), searched_cells=int(searched.sum()))


def mean_accuracy(scenario: Scenario, result: PlanResult, env_belief: np.ndarray,
                  model: SensorModel | None = None, evidence: CellEvidence | None = None) -> MeanAccuracy | None:
    """The geometric means of ``result``'s path, or None for a characterization path."""
    table = cell_accuracy(scenario, result, env_belief, model, evidence)
    if table is None:
        return None
    return geometric_means(table, result.visit_counts(), result.lanes.past_visits(), scenario.geometry.survey)
