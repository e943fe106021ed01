"""Per-cell evidence: the log-likelihood of every measurement so far, from which beliefs follow.

Order-free and exact (paper eqs. updated_search, updated_environment): the belief server, the
Monte Carlo evaluation and bag replay all fold measurements into one :class:`CellEvidence`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from search_planner.model.likelihood import search_likelihood
from search_planner.model.posterior import (
    environment_posterior,
    mixture_object_posterior,
    object_posterior_given_environment,
)
from search_planner.model.scenario import Scenario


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
