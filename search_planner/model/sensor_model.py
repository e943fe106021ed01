"""The per-scenario sensor model: the tables every planner and evaluator reuses."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from search_planner.model.accuracy import accuracy_given_environment, anticipated_accuracy, combined_accuracy
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.entropy import environment_entropy_gain, object_entropy_gain
from search_planner.model.environment_loss import bayes_environment_estimate, uncertainty_reduction
from search_planner.model.evidence_values import (
    EvidenceGroups,
    conditioned_anticipated_accuracy,
    conditioned_combined_accuracy,
    conditioned_environment_entropy_gain,
    conditioned_object_entropy_gain,
)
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

    # ------------------------------------------------------------ conditioned on evidence
    # docs/replanning.md §Values: the same tables for a mission in flight. Cells without evidence
    # keep today's values exactly; the others are computed once per distinct evidence state.

    def evidence_groups(self, evidence: CellEvidence, env_belief: np.ndarray) -> EvidenceGroups:
        """The distinct evidence states of the cells, ``env_belief`` ``[K, m]`` as the prior ``p(i)``."""
        return EvidenceGroups.build(evidence, env_belief, self.scenario.object_prior)

    @cached_property
    def _start_tables(self) -> dict[tuple, np.ndarray]:
        """Mission-start tables by (name, k, belief bytes): pure functions of their inputs, so a
        cached table is the table; re-plans on the same prior reuse them."""
        return {}

    def _merge(self, groups: EvidenceGroups, general: np.ndarray, key: tuple, env_belief: np.ndarray,
               today: Callable[[], np.ndarray]) -> np.ndarray:
        """Per-cell table: ``general`` per evidence state, today's table where a cell has no evidence."""
        out = groups.expand(general)
        if groups.empty.any():
            key = (*key, np.asarray(env_belief, dtype=float).tobytes())
            table = self._start_tables.get(key)
            if table is None:
                if len(self._start_tables) > 256:
                    self._start_tables.clear()
                table = self._start_tables[key] = today()
            out[groups.empty] = table[groups.empty]
        return out

    def anticipated_accuracy_given(self, groups: EvidenceGroups, env_belief: np.ndarray) -> np.ndarray:
        """``A_i(k | Z, Y)`` ``[K, k_max+1]``."""
        general = conditioned_anticipated_accuracy(groups, self.class_lik, self.k_max)
        return self._merge(groups, general, ("A",), env_belief, lambda: self.anticipated_accuracy(env_belief))

    def combined_accuracy_given(self, groups: EvidenceGroups, env_belief: np.ndarray, k_max: int) -> np.ndarray:
        """``C_i(k | Z, Y)`` ``[K, k_max+1]``."""
        s = self.scenario
        general = conditioned_combined_accuracy(groups, self.class_lik, s.env_sensor, k_max, s.over, s.under)
        return self._merge(groups, general, ("C", k_max), env_belief,
                           lambda: self.combined_accuracy(env_belief, k_max))

    def object_entropy_gain_given(self, groups: EvidenceGroups, env_belief: np.ndarray, k: int) -> np.ndarray:
        """``J^X(k | Z, Y)`` per cell ``[K]``."""
        s = self.scenario
        general = conditioned_object_entropy_gain(groups, self.class_lik, s.object_prior, s.env_sensor, k)
        return self._merge(groups, general, ("JX", k), env_belief, lambda: self.object_entropy_gain(env_belief, k))

    def environment_entropy_gain_given(self, groups: EvidenceGroups, env_belief: np.ndarray, k: int) -> np.ndarray:
        """``J^E(k | Y)`` per cell ``[K]`` (expectation over ``P(y^k | Z, Y)``)."""
        general = conditioned_environment_entropy_gain(groups, self.scenario.env_sensor, k)
        return self._merge(groups, general, ("JE", k), env_belief,
                           lambda: self.environment_entropy_gain(env_belief, k))
