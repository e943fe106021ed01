"""Simulated truth and measurements, and the cell beliefs they produce (paper §VII).

Shared by the Monte Carlo evaluation and the simulated sensor: draw the true environment and
object count of every cell, draw ``z ~ P(z | x, e)`` and ``y ~ a[., e]`` at visits, and fold
measurements into per-cell log-likelihoods from which the posteriors follow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .likelihood import search_likelihood
from .posterior import environment_posterior, mixture_object_posterior, object_posterior_given_environment
from .scenario import Scenario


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


@dataclass
class CellEvidence:
    """Per-cell log-likelihoods of all measurements so far: ``log P(z^k | x, w)`` ``[K, m, X]``
    and ``log P(y^k | w)`` ``[K, m]``. Order-free and exact, so beliefs can be rebuilt from them."""

    log_lik_z: np.ndarray
    log_lik_y: np.ndarray

    @classmethod
    def empty(cls, scenario: Scenario) -> CellEvidence:
        k, m = scenario.n_cells, scenario.n_env
        return cls(np.zeros((k, m, scenario.max_count + 1)), np.zeros((k, m)))

    def add_search(self, scenario: Scenario, cells: np.ndarray, z: np.ndarray) -> None:
        lik = search_likelihood(np.asarray(z), scenario.detection, scenario.false_alarm, scenario.max_count)
        with np.errstate(divide="ignore"):
            np.add.at(self.log_lik_z, np.asarray(cells), np.log(lik).transpose(2, 0, 1))

    def add_environment(self, scenario: Scenario, cells: np.ndarray, y: np.ndarray) -> None:
        with np.errstate(divide="ignore"):
            np.add.at(self.log_lik_y, np.asarray(cells), np.log(scenario.env_sensor[np.asarray(y)]))

    def environment_belief(self, scenario: Scenario) -> np.ndarray:
        """``P(E | y^k)`` ``[K, m]`` (eq. updated_environment)."""
        return environment_posterior(self.log_lik_y, scenario.env_prior)[0]

    def object_posteriors(self, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
        """``P(x | z^k, w_j)`` ``[K, m, X]`` and ``P(z^k | w_j)`` ``[K, m]`` (eq. updated_search)."""
        return object_posterior_given_environment(self.log_lik_z, scenario.object_prior)

    def beliefs(self, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
        """``P(E | y^k)`` ``[K, m]`` and ``P(x | z^k, y^k) = sum_j P(x|z^k,w_j) P(w_j|y^k)`` ``[K, X]``
        (impossible-evidence rule), computed together."""
        environment = self.environment_belief(scenario)
        post, evidence = self.object_posteriors(scenario)
        return environment, mixture_object_posterior(post, evidence, environment, scenario.object_prior)

    def object_belief(self, scenario: Scenario) -> np.ndarray:
        """``P(x | z^k, y^k)`` ``[K, X]`` (see :meth:`beliefs`)."""
        return self.beliefs(scenario)[1]
