"""Per-cell evidence: the log-likelihood of every measurement so far, from which beliefs follow.

Order-free and exact (paper eqs. updated_search, updated_environment): the belief server, the
Monte Carlo evaluation and bag replay all fold measurements into one :class:`CellEvidence`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from search_planner.model.likelihood import search_log_likelihood
from search_planner.model.posterior import (
    environment_posterior,
    mixture_object_posterior,
    object_posterior_given_environment,
)
from search_planner.model.scenario import Scenario

LIKELIHOOD_CACHE_SIZE = 20_000  # batches of z whose log-likelihoods are kept (about 1 kB each)
_log_likelihoods: dict[tuple, np.ndarray] = {}


def _log_search_likelihood(scenario: Scenario, z: np.ndarray) -> np.ndarray:
    """``log P(z_t | x, w)`` ``[n, m, X]`` of one batch of ``n`` measurements, computed together
    (:func:`search_likelihood`'s rounding may depend on the batch: a batch met again, e.g. a pass
    of the next Monte Carlo trial, takes the cached result of that same computation)."""
    key = (scenario.detection.tobytes(), scenario.false_alarm.tobytes(), scenario.max_count,
           np.asarray(z, dtype=np.int64).tobytes())
    table = _log_likelihoods.get(key)
    if table is None:
        table = search_log_likelihood(z, scenario.detection, scenario.false_alarm,
                                      scenario.max_count).transpose(2, 0, 1)
        table.setflags(write=False)
        if len(_log_likelihoods) >= LIKELIHOOD_CACHE_SIZE:
            _log_likelihoods.clear()
        _log_likelihoods[key] = table
    return table


@dataclass
class CellEvidence:
    """Per-cell log-likelihoods of all measurements so far: ``log P(z^k | x, w)`` ``[K, m, X]``
    and ``log P(y^k | w)`` ``[K, m]``. Order-free and exact, so beliefs can be rebuilt from them.
    ``search_visits`` / ``environment_visits`` ``[K]`` count the measurements (``|Z_i|``, ``|Y_i|``:
    the past visits a re-plan's visit caps count, docs/replanning.md); zeros when not given."""

    log_lik_z: np.ndarray
    log_lik_y: np.ndarray
    search_visits: np.ndarray = field(default=None)  # type: ignore[assignment]
    environment_visits: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        k = self.log_lik_y.shape[0]
        if self.search_visits is None:
            self.search_visits = np.zeros(k, dtype=np.int64)
        if self.environment_visits is None:
            self.environment_visits = np.zeros(k, dtype=np.int64)

    @classmethod
    def empty(cls, scenario: Scenario) -> CellEvidence:
        k, m = scenario.n_cells, scenario.n_env
        return cls(np.zeros((k, m, scenario.max_count + 1)), np.zeros((k, m)))

    def add_search(self, scenario: Scenario, cells: np.ndarray, z: np.ndarray) -> None:
        np.add.at(self.log_lik_z, np.asarray(cells), _log_search_likelihood(scenario, np.asarray(z)))
        np.add.at(self.search_visits, np.asarray(cells), 1)

    def add_environment(self, scenario: Scenario, cells: np.ndarray, y: np.ndarray) -> None:
        with np.errstate(divide="ignore"):
            np.add.at(self.log_lik_y, np.asarray(cells), np.log(scenario.env_sensor[np.asarray(y)]))
        np.add.at(self.environment_visits, np.asarray(cells), 1)

    def copy(self) -> CellEvidence:
        return CellEvidence(self.log_lik_z.copy(), self.log_lik_y.copy(), self.search_visits.copy(),
                            self.environment_visits.copy())

    def search_only(self) -> CellEvidence:
        """The same search evidence without the environment measurements (the ``no-env`` planner's view)."""
        return CellEvidence(self.log_lik_z, np.zeros_like(self.log_lik_y), self.search_visits,
                            np.zeros_like(self.environment_visits))

    def environment_belief(self, scenario: Scenario) -> np.ndarray:
        """``P(E | y^k)`` ``[K, m]`` (eq. updated_environment)."""
        return environment_posterior(self.log_lik_y, scenario.env_prior)[0]

    def environment_belief_on(self, prior: np.ndarray) -> np.ndarray:
        """``P(E | y^k)`` ``[K, m]`` from the prior ``prior`` ``[K, m]``; cells without environment
        evidence keep ``prior`` exactly."""
        prior = np.asarray(prior, dtype=float)
        informed = np.any(self.log_lik_y != 0.0, axis=1)
        return np.where(informed[:, None], environment_posterior(self.log_lik_y, prior)[0], prior)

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
