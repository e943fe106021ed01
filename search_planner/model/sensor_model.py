"""The per-scenario sensor model: the tables every planner and evaluator reuses."""

from __future__ import annotations

from collections.abc import Callable, Sequence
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
    conditioned_object_entropy_gain,
    environment_entropy_gains_of_parts,
    environment_entropy_parts,
)
from search_planner.model.forecast_error import expected_forecast_error
from search_planner.model.likelihood import class_likelihood, search_likelihood, truncation_point
from search_planner.model.scenario import Scenario
from search_planner.model.state_tables import StateTables

STATE_CACHE_SIZE = 100_000  # evidence states whose conditioned rows are kept
SHARED_MODELS = 8  # sensor models whose row caches a process keeps
_shared_state_tables: dict[bytes, StateTables] = {}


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

    def forecast_error(self, env_belief: np.ndarray, k_max: int, combined: bool, moment: str = "abs") -> np.ndarray:
        """``E_i(k)`` ``[K, k_max+1]`` (:mod:`forecast_error`; ``moment``: ``E|d|``, ``E[d]`` or
        ``E[d²]``) at mission start, for the search vehicle (``combined=False``) or the combined one."""
        s = self.scenario
        belief = np.asarray(env_belief, dtype=float)
        nothing = CellEvidence(np.zeros((*belief.shape, s.max_count + 1)), np.zeros(belief.shape))
        groups = self.evidence_groups(nothing, belief)
        return groups.expand(expected_forecast_error(groups, self.class_lik, s.env_sensor, k_max, s.over, s.under,
                                                     combined, moment))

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

    @cached_property
    def _state_tables(self) -> StateTables:
        """Conditioned table rows by evidence state (:mod:`state_tables`): re-plans and trials
        that meet a state again reuse its rows. Shared by the models of the same sensors in this
        process (a Monte Carlo worker unpickles a model with every chunk of trials)."""
        s = self.scenario
        sensors = (self.class_lik, s.object_prior, s.env_sensor, np.array([s.over, s.under, self.k_max], dtype=float))
        key = b"|".join(repr(np.shape(a)).encode() + np.asarray(a, dtype=float).tobytes() for a in sensors)
        tables = _shared_state_tables.get(key)
        if tables is None:
            if len(_shared_state_tables) >= SHARED_MODELS:
                _shared_state_tables.clear()
            tables = _shared_state_tables[key] = StateTables(STATE_CACHE_SIZE)
        return tables

    def __getstate__(self) -> dict:
        """Pickled without the shared row cache (the unpickled model finds its process's own)."""
        state = dict(self.__dict__)
        state.pop("_state_tables", None)
        return state

    def _state_rows(self, groups: EvidenceGroups, key: tuple, states: np.ndarray,
                    compute: Callable[[EvidenceGroups], np.ndarray]) -> np.ndarray:
        """Rows ``[len(states), ...]`` of a table computed state by state (``compute(groups)`` gives
        one row per state of ``groups``), computed only for the states no earlier call has met."""
        return self._state_tables.rows(key, [groups.keys[u] for u in states],
                                       lambda missing: compute(groups.subset(states[missing])))

    def _merge(self, groups: EvidenceGroups, general: np.ndarray, key: tuple, env_belief: np.ndarray,
               today: Callable[[], np.ndarray], states: np.ndarray | None = None) -> np.ndarray:
        """Per-cell table: ``general`` (rows of ``states``, default all) for the cells with
        evidence, today's table where a cell has none."""
        if groups.empty.any():
            start_key = (*key, np.asarray(env_belief, dtype=float).tobytes())
            table = self._start_tables.get(start_key)
            if table is None:
                if len(self._start_tables) > 256:
                    self._start_tables.clear()
                table = self._start_tables[start_key] = today()
            out = table.copy()
        else:
            out = np.empty((groups.inverse.size, *general.shape[1:]))
        position = np.arange(len(groups.keys))
        if states is not None:
            position[states] = np.arange(len(states))
        informed = ~groups.empty
        if informed.any():
            out[informed] = general[position[groups.inverse[informed]]]
        return out

    def _conditioned(self, groups: EvidenceGroups, key: tuple, env_belief: np.ndarray,
                     general: Callable[[EvidenceGroups], np.ndarray], today: Callable[[], np.ndarray]) -> np.ndarray:
        """Per-cell table of a row-by-row ``general`` computation, run only on the states with
        evidence that no earlier call has met."""
        states = groups.informed_states
        rows = self._state_rows(groups, key, states, general) if states.size else np.empty((0,))
        return self._merge(groups, rows, key, env_belief, today, states)

    def anticipated_accuracy_given(self, groups: EvidenceGroups, env_belief: np.ndarray) -> np.ndarray:
        """``A_i(k | Z, Y)`` ``[K, k_max+1]``."""
        return self._conditioned(groups, ("A",), env_belief,
                                 lambda g: conditioned_anticipated_accuracy(g, self.class_lik, self.k_max),
                                 lambda: self.anticipated_accuracy(env_belief))

    def combined_accuracy_given(self, groups: EvidenceGroups, env_belief: np.ndarray, k_max: int) -> np.ndarray:
        """``C_i(k | Z, Y)`` ``[K, k_max+1]``."""
        s = self.scenario
        return self._conditioned(
            groups, ("C", k_max), env_belief,
            lambda g: conditioned_combined_accuracy(g, self.class_lik, s.env_sensor, k_max, s.over, s.under),
            lambda: self.combined_accuracy(env_belief, k_max))

    def forecast_error_given(self, groups: EvidenceGroups, env_belief: np.ndarray, k_max: int,
                             combined: bool) -> np.ndarray:
        """``E_i(k | Z, Y)`` ``[K, k_max+1]``."""
        s = self.scenario
        return self._conditioned(
            groups, ("E", k_max, combined), env_belief,
            lambda g: expected_forecast_error(g, self.class_lik, s.env_sensor, k_max, s.over, s.under, combined),
            lambda: self.forecast_error(env_belief, k_max, combined))

    def object_entropy_gain_given(self, groups: EvidenceGroups, env_belief: np.ndarray, k: int) -> np.ndarray:
        """``J^X(k | Z, Y)`` per cell ``[K]``."""
        return self.object_entropy_table_given(groups, env_belief, [k])[:, 0]

    def object_entropy_table_given(self, groups: EvidenceGroups, env_belief: np.ndarray,
                                   ks: Sequence[int]) -> np.ndarray:
        """``J^X(k | Z, Y)`` ``[K, len(ks)]`` for each ``k`` of ``ks``."""
        s, ks = self.scenario, tuple(ks)
        return self._conditioned(
            groups, ("JX", ks), env_belief,
            lambda g: np.stack([conditioned_object_entropy_gain(g, self.class_lik, s.object_prior, s.env_sensor, k)
                                for k in ks], axis=1),
            lambda: np.stack([self.object_entropy_gain(env_belief, k) for k in ks], axis=1))

    def environment_entropy_gain_given(self, groups: EvidenceGroups, env_belief: np.ndarray, k: int) -> np.ndarray:
        """``J^E(k | Y)`` per cell ``[K]`` (expectation over ``P(y^k | Z, Y)``)."""
        return self.environment_entropy_table_given(groups, env_belief, [k])[:, 0]

    def environment_entropy_table_given(self, groups: EvidenceGroups, env_belief: np.ndarray,
                                        ks: Sequence[int]) -> np.ndarray:
        """``J^E(k | Y)`` ``[K, len(ks)]`` for each ``k`` of ``ks``: the parts are cached per state,
        the prediction is one product over all states (as uncached)."""
        env_sensor, ks = self.scenario.env_sensor, tuple(ks)
        positive = tuple(k for k in ks if k > 0)
        general = np.zeros((len(groups.keys), len(ks)))
        if positive:
            parts = self._state_rows(groups, ("JE parts", positive), np.arange(len(groups.keys)),
                                     lambda g: environment_entropy_parts(g, env_sensor, positive))
            general[:, [i for i, k in enumerate(ks) if k > 0]] = environment_entropy_gains_of_parts(
                parts, env_sensor, positive)
        return self._merge(groups, general, ("JE", ks), env_belief,
                           lambda: np.stack([self.environment_entropy_gain(env_belief, k) for k in ks], axis=1))
