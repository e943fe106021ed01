"""Simulated truth and measurements (paper §VII).

Shared by the Monte Carlo evaluation and the simulated sensor: draw the true environment and
object count of every cell, and ``z ~ P(z | x, e)`` and ``y ~ a[., e]`` at visits. The beliefs
they produce are folded into :class:`search_planner.model.cell_evidence.CellEvidence`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from search_planner.model.scenario import Scenario


@dataclass(frozen=True)
class Truth:
    """True environment index ``[K]`` and object count ``[K]`` of every cell."""

    environment: np.ndarray
    objects: np.ndarray


def categorical(rng: np.random.Generator, probabilities: np.ndarray) -> np.ndarray:
    """One draw per row of ``probabilities[..., n]`` (inverse CDF)."""
    cdf = np.cumsum(probabilities, axis=-1)
    u = rng.random(cdf.shape[:-1])
    return np.minimum(np.sum(u[..., None] > cdf, axis=-1), cdf.shape[-1] - 1)


def draw_truth(rng: np.random.Generator, scenario: Scenario) -> Truth:
    """``e_i ~ p(i)``, ``x_i ~ P(X)``."""
    env = categorical(rng, scenario.env_prior)
    objects = categorical(rng, np.broadcast_to(scenario.object_prior, (scenario.n_cells, scenario.max_count + 1)))
    return Truth(env, objects)


def draw_search(rng: np.random.Generator, scenario: Scenario, truth: Truth, cells: np.ndarray) -> np.ndarray:
    """``z`` at each visited cell (with repeats): binomial detections plus geometric false alarms."""
    env = truth.environment[cells]
    hits = rng.binomial(truth.objects[cells], scenario.detection[env])
    false_alarms = rng.geometric(1.0 - scenario.false_alarm[env]) - 1
    return hits + false_alarms


def draw_environment(rng: np.random.Generator, scenario: Scenario, truth: Truth, cells: np.ndarray) -> np.ndarray:
    """0-based ``y`` at each visited cell (with repeats): ``y ~ a[., e]``."""
    return categorical(rng, scenario.env_sensor[:, truth.environment[cells]].T)


def visit_cells(counts: np.ndarray) -> np.ndarray:
    """Flat cell index of every visit, from visit counts ``[K]``."""
    return np.repeat(np.arange(counts.size), counts)


@dataclass(frozen=True)
class MeasurementTables:
    """The measurement each visit would give: ``z[i, v]``, ``y[i, v]`` for the ``v``-th visit to cell ``i``.

    Drawn once per trial, so that every method reads the same measurement for the same visit
    (common random numbers): methods differ only by their paths and estimators.
    """

    z: np.ndarray  # [K, V]
    y: np.ndarray  # [K, V]

    @classmethod
    def draw(cls, rng: np.random.Generator, scenario: Scenario, truth: Truth, visits: int) -> MeasurementTables:
        cells = np.repeat(np.arange(scenario.n_cells), visits)
        z = draw_search(rng, scenario, truth, cells).reshape(scenario.n_cells, visits)
        y = draw_environment(rng, scenario, truth, cells).reshape(scenario.n_cells, visits)
        return cls(z, y)

    def visits(self, counts: np.ndarray, table: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(cells, values) of the visits given by ``counts``: the first ``counts[i]`` entries of row ``i``."""
        cells = visit_cells(counts)
        order = np.arange(cells.size) - np.repeat(np.cumsum(counts) - counts, counts)
        return cells, table[cells, order]
