"""One trial's beliefs of every cell after its first ``k`` visits, for every ``k`` at once.

A Monte Carlo trial draws the measurement of every possible visit up front (``MeasurementTables``),
and the ``v``-th visit of a cell always reads entry ``v``. So a cell's evidence after ``k`` visits
is the same for every method of the trial: the sum of its first ``k`` log-likelihoods (paper eqs.
updated_search, updated_environment). Computing the posteriors once for ``k = 0..V`` and gathering
them by each method's visit counts gives, bit for bit, what folding the visits into a
:class:`CellEvidence` one by one gives (the sums are accumulated in the same order), at a fraction
of the cost: one likelihood table and two Bayes updates per trial instead of several per method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from search_planner.evaluation.simulation import MeasurementTables
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.likelihood import search_likelihood
from search_planner.model.posterior import environment_posterior, object_posterior_given_environment
from search_planner.model.scenario import Scenario


def _cumulative(log_lik: np.ndarray) -> np.ndarray:
    """``[V, ...]`` per-visit terms -> ``[V + 1, ...]`` sums of the first ``k`` (``k = 0`` exactly 0)."""
    out = np.zeros((log_lik.shape[0] + 1, *log_lik.shape[1:]))
    np.cumsum(log_lik, axis=0, out=out[1:])
    return out


@dataclass(frozen=True)
class VisitBeliefs:
    """``[k, i, ...]``: cell ``i``'s log-likelihoods and posteriors after its first ``k`` visits."""

    log_lik_z: np.ndarray  # [V+1, K, m, X]  log P(z^k | x, w_j)
    log_lik_y: np.ndarray  # [V+1, K, m]     log P(y^k | w_j)
    post: np.ndarray  # [V+1, K, m, X]  P(x | z^k, w_j)
    p_z: np.ndarray  # [V+1, K, m]     P(z^k | w_j)
    environment: np.ndarray  # [V+1, K, m]     P(E = w_j | y^k)

    @classmethod
    def of(cls, scenario: Scenario, tables: MeasurementTables) -> VisitBeliefs:
        s = scenario
        log_z, log_y = _visit_log_likelihoods(s, tables)
        post, p_z = object_posterior_given_environment(log_z, s.object_prior)
        environment = environment_posterior(log_y, s.env_prior)[0]
        return cls(log_z, log_y, post, p_z, environment)

    def search(self, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``P(x | z^k, w_j)`` ``[K, m, X]`` and ``P(z^k | w_j)`` ``[K, m]`` after ``counts[i]`` search visits."""
        cells = np.arange(counts.size)
        return self.post[counts, cells], self.p_z[counts, cells]

    def environment_belief(self, counts: np.ndarray) -> np.ndarray:
        """``P(E | y^k)`` ``[K, m]`` after ``counts[i]`` environment visits."""
        return self.environment[counts, np.arange(counts.size)]

    def evidence(self, search_counts: np.ndarray, environment_counts: np.ndarray) -> CellEvidence:
        """The :class:`CellEvidence` of those visits (equal to adding them one by one)."""
        return _evidence(self.log_lik_z, self.log_lik_y, search_counts, environment_counts)


def visit_evidence(scenario: Scenario, tables: MeasurementTables, search_counts: np.ndarray,
                   environment_counts: np.ndarray) -> CellEvidence:
    """``VisitBeliefs.of(scenario, tables).evidence(search_counts, environment_counts)``, without
    the posteriors."""
    return _evidence(*_visit_log_likelihoods(scenario, tables), search_counts, environment_counts)


def _visit_log_likelihoods(s: Scenario, tables: MeasurementTables) -> tuple[np.ndarray, np.ndarray]:
    """``log P(z^k | x, w_j)`` ``[V+1, K, m, X]`` and ``log P(y^k | w_j)`` ``[V+1, K, m]`` after the first
    ``k`` visits of each cell."""
    # the likelihood of each distinct z once (few: z is a small count), then looked up per visit
    z_values, index = np.unique(tables.z, return_inverse=True)
    by_z = search_likelihood(z_values, s.detection, s.false_alarm, s.max_count)
    with np.errstate(divide="ignore"):
        log_lik = np.log(by_z)[:, :, index.reshape(tables.z.shape)]  # [m, X, K, V]
        log_z = _cumulative(log_lik.transpose(3, 2, 0, 1))  # [V, K, m, X]
        log_y = _cumulative(np.log(s.env_sensor)[tables.y].transpose(1, 0, 2))  # [K, V, m] -> [V, K, m]
    return log_z, log_y


def _evidence(log_z: np.ndarray, log_y: np.ndarray, search_counts: np.ndarray,
              environment_counts: np.ndarray) -> CellEvidence:
    cells = np.arange(search_counts.size)
    return CellEvidence(log_z[search_counts, cells], log_y[environment_counts, cells],
                        np.asarray(search_counts, dtype=np.int64), np.asarray(environment_counts, dtype=np.int64))
