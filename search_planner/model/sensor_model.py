"""The per-scenario sensor model: the tables every planner and evaluator reuses."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from search_planner.model.accuracy import accuracy_given_environment, anticipated_accuracy, combined_accuracy
from search_planner.model.entropy import environment_entropy_gain, object_entropy_gain
from search_planner.model.environment_loss import bayes_environment_estimate, uncertainty_reduction
from search_planner.model.likelihood import class_likelihood, search_likelihood, truncation_point
from search_planner.model.scenario import Scenario


@dataclass(frozen=True, eq=False)
class SensorModel:
    """Tables of one scenario, computed once; ``k_max`` is the largest visit count needed."""

    scenario: Scenario
    k_max: int

    @classmethod
    def for_scenario(cls, scenario: Scenario) -> SensorModel:
        return cls(scenario, max(m.max_visits for m in scenario.missions.values()))

    @cached_property
    def class_lik(self) -> np.ndarray:
        """``P(class | x, w_j)`` ``[m, L+1, L+2]`` (see :mod:`likelihood`)."""
        s = self.scenario
        return class_likelihood(s.detection, s.false_alarm, s.max_count)

    @cached_property
    def truncated_likelihood(self) -> np.ndarray:
        """``P(z | x, w_j)`` for ``z = 0..Z``, ``Z`` dropping <= 1e-12 for every ``(x, w)``."""
        s = self.scenario
        z_max = truncation_point(s.detection, s.false_alarm, s.max_count)
        return search_likelihood(np.arange(z_max + 1), s.detection, s.false_alarm, s.max_count)

    @cached_property
    def v_table(self) -> np.ndarray:
        """``V_k(w_j)`` ``[m, k_max+1]``."""
        return accuracy_given_environment(self.class_lik, self.scenario.object_prior, self.k_max)

    @property
    def v1(self) -> np.ndarray:
        """``V_1(w_j)``: the values that order the environments for ``L_V``."""
        return self.v_table[:, 1]

    def anticipated_accuracy(self, env_belief: np.ndarray) -> np.ndarray:
        """``A_i(k)`` ``[K, k_max+1]`` for environment beliefs ``[K, m]``."""
        return anticipated_accuracy(env_belief, self.v_table)

    def combined_accuracy(self, env_belief: np.ndarray, k_max: int | None = None) -> np.ndarray:
        """``C_i(k)`` ``[K, k_max+1]`` for environment beliefs ``[K, m]``."""
        s = self.scenario
        return combined_accuracy(env_belief, self.class_lik, s.object_prior, s.env_sensor,
                                 self.k_max if k_max is None else k_max, s.over, s.under)

    def uncertainty_reduction(self, env_belief: np.ndarray) -> np.ndarray:
        """``R_i(y)`` ``[K, m]``."""
        s = self.scenario
        return uncertainty_reduction(env_belief, s.env_sensor, self.v1, s.over, s.under)

    def bayes_estimate(self, env_belief: np.ndarray) -> np.ndarray:
        """``delta*`` of each cell's belief in ``V_1`` order ``[K]``."""
        s = self.scenario
        return bayes_environment_estimate(env_belief, self.v1, s.over, s.under)

    def environment_entropy_gain(self, env_belief: np.ndarray, k: int = 1) -> np.ndarray:
        """``J^E(k)`` per cell ``[K]``."""
        return environment_entropy_gain(env_belief, self.scenario.env_sensor, k)

    def object_entropy_gain(self, env_belief: np.ndarray, k: int) -> np.ndarray:
        """``J^X(k)`` per cell ``[K]``."""
        s = self.scenario
        return object_entropy_gain(env_belief, self.class_lik, s.object_prior, s.env_sensor, k)
