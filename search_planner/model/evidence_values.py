"""Evidence-conditioned value tables of a mission in flight (docs/replanning.md §Values).

Each cell's past measurements ``Z_i``, ``Y_i`` (a :class:`CellEvidence`) give the joint posterior
``P(x, w_j | Z, Y) ∝ P(x) p_j(i) P(Z | x, w_j) P(Y | w_j)``; the further visits are predicted by
pushing it through the sensor models. The tables generalise paper eqs. estimationaccuracy,
EEAgZY and the entropy baselines: ``A_i(k|Z,Y)``, ``C_i(k|Z,Y)``, ``J^X(k|Z,Y)``, ``J^E(k|Y)``.

Cells with the same evidence and prior share one computation (:class:`EvidenceGroups`); cells
without evidence take today's tables, so an empty :class:`CellEvidence` reproduces them bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from search_planner.model.accuracy import estimated_accuracy_combined
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.entropy import entropy
from search_planner.model.evidence import environment_evidence, search_evidence
from search_planner.model.posterior import bayes_update, mixture_object_posterior


def _log_evidence(log_likelihood: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """``log sum_h P(e|h) P(h)`` over the last axis (``-inf`` for impossible evidence)."""
    with np.errstate(divide="ignore"):
        log_joint = log_likelihood + np.log(prior)
    peak = np.max(log_joint, axis=-1, keepdims=True)
    safe = np.where(np.isfinite(peak), peak, 0.0)
    with np.errstate(divide="ignore"):
        return (np.log(np.exp(log_joint - safe).sum(axis=-1, keepdims=True)) + safe)[..., 0]


@dataclass(frozen=True, eq=False)
class EvidenceGroups:
    """The distinct (evidence, prior) states of the cells and each state's posteriors.

    ``log_z[u]``, ``log_y[u]``, ``prior[u]`` define state ``u`` (``keys[u]``: their bytes, what a
    cache of per-state tables is keyed by); ``inverse[i]`` is cell ``i``'s state and ``empty``
    marks the cells without any evidence. Posteriors (computed on first use, per state):
    ``object_given_env[u, j, x] = P(x | Z, w_j)`` (0 for impossible ``Z``), ``env_given_y[u, j] =
    P(w_j | Y)``, ``env_given_zy[u, j] = P(w_j | Z, Y)``.
    """

    log_z: np.ndarray  # [U, m, X]
    log_y: np.ndarray  # [U, m]
    prior: np.ndarray  # [U, m]
    keys: tuple[bytes, ...]  # [U]
    inverse: np.ndarray  # [K]
    empty: np.ndarray  # [K] bool
    object_prior: np.ndarray  # [X] P(x)

    @classmethod
    def build(cls, evidence: CellEvidence, env_prior: np.ndarray, object_prior: np.ndarray) -> EvidenceGroups:
        k = evidence.log_lik_z.shape[0]
        env_prior = np.broadcast_to(np.asarray(env_prior, dtype=float), evidence.log_lik_y.shape)
        key = np.concatenate([evidence.log_lik_z.reshape(k, -1), evidence.log_lik_y, env_prior], axis=1)
        width = key.dtype.itemsize * key.shape[1]
        unique, first, inverse = np.unique(key.view(np.dtype((np.void, width)))[:, 0], return_index=True,
                                           return_inverse=True)
        inverse = inverse.reshape(-1)
        measured = key.shape[1] - env_prior.shape[1]  # the log-likelihood columns
        empty = ~np.any(key[first, :measured] != 0.0, axis=1)[inverse]
        raw = unique.tobytes()
        keys = tuple(raw[u * width : (u + 1) * width] for u in range(unique.size))
        return cls(evidence.log_lik_z[first], evidence.log_lik_y[first], env_prior[first], keys, inverse, empty,
                   object_prior)

    def subset(self, states: np.ndarray) -> EvidenceGroups:
        """The states ``states`` alone, one cell each (their rows of every posterior and table
        are the rows of the full groups' exactly: every computation here is row by row)."""
        states = np.asarray(states, dtype=np.int64)
        return EvidenceGroups(self.log_z[states], self.log_y[states], self.prior[states],
                              tuple(self.keys[u] for u in states), np.arange(states.size),
                              np.zeros(states.size, dtype=bool), self.object_prior)

    @cached_property
    def informed_states(self) -> np.ndarray:
        """The states of the cells with evidence, ascending."""
        return np.unique(self.inverse[~self.empty])

    @cached_property
    def object_given_env(self) -> np.ndarray:  # [U, m, X]
        return bayes_update(self.log_z, self.object_prior)[0]

    @cached_property
    def env_given_y(self) -> np.ndarray:  # [U, m]
        return bayes_update(self.log_y, self.prior)[0]

    @cached_property
    def env_given_zy(self) -> np.ndarray:  # [U, m]
        return bayes_update(self.log_y + _log_evidence(self.log_z, self.object_prior), self.prior)[0]

    def expand(self, table: np.ndarray) -> np.ndarray:
        """Per-state rows ``[U, ...]`` -> per-cell rows ``[K, ...]``."""
        return table[self.inverse]


def _search_predictive(groups: EvidenceGroups, class_lik: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """For ``k`` further visits: ``P(z^k | Z, w_j)`` ``[U, m, N_s]`` and ``P(x | Z∪z^k, w_j)`` ``[U, N_s, m, X]``."""
    joint = groups.object_given_env[..., None] * search_evidence(class_lik, k)[None]  # [U, m, X, N_s]
    p_s = joint.sum(axis=2)
    post = np.divide(joint, p_s[:, :, None, :], out=np.zeros_like(joint), where=p_s[:, :, None, :] > 0)
    return p_s, post.transpose(0, 3, 1, 2)


def _environment_predictive(belief: np.ndarray, env_sensor: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``P(y^k | w_j)`` ``[m, N_t]`` and ``P(w | Y∪y^k)`` ``[U, N_t, m]`` from ``P(w | Y)`` ``[U, m]``."""
    p_t = environment_evidence(env_sensor, k)
    joint = belief[:, :, None] * p_t[None]  # [U, m, N_t]
    total = joint.sum(axis=1, keepdims=True)
    post = np.divide(joint, total, out=np.zeros_like(joint), where=total > 0)
    return p_t, post.transpose(0, 2, 1)


def conditioned_accuracy_given_environment(groups: EvidenceGroups, class_lik: np.ndarray, k_max: int) -> np.ndarray:
    """``V_k(w_j | Z) = sum_{z^k} max_x P(z^k|x,w_j) P(x|Z,w_j)`` ``[U, m, k_max+1]``; ``V_0 = max_x P(x|Z,w_j)``."""
    q = groups.object_given_env
    table = np.empty(q.shape[:2] + (k_max + 1,))
    table[..., 0] = q.max(axis=-1)
    for k in range(1, k_max + 1):
        table[..., k] = (q[..., None] * search_evidence(class_lik, k)[None]).max(axis=2).sum(axis=-1)
    return table


def conditioned_anticipated_accuracy(groups: EvidenceGroups, class_lik: np.ndarray, k_max: int) -> np.ndarray:
    """``A_i(k | Z, Y) = sum_j P(w_j | Y) V_k(w_j | Z)`` ``[U, k_max+1]``."""
    return np.einsum("um,umk->uk", groups.env_given_y, conditioned_accuracy_given_environment(groups, class_lik, k_max))


def conditioned_combined_accuracy(groups: EvidenceGroups, class_lik: np.ndarray, env_sensor: np.ndarray,
                                  k_max: int, over: float, under: float) -> np.ndarray:
    """``C_i(k | Z, Y) = sum_{z^k,y^k} P(z^k,y^k | Z,Y) max_x P(x | Z∪z^k, delta*_W)`` ``[U, k_max+1]``.

    ``delta*_W`` is the Bayes estimate for ``P(. | Y∪y^k)`` with ``W(w) = max_x P(x | Z∪z^k, w)``.
    """
    table = np.empty((groups.env_given_y.shape[0], k_max + 1))
    table[:, 0] = estimated_accuracy_combined(groups.object_given_env, groups.env_given_y, over, under)
    for k in range(1, k_max + 1):
        p_s, post_s = _search_predictive(groups, class_lik, k)
        p_t, env_post = _environment_predictive(groups.env_given_y, env_sensor, k)
        joint = np.einsum("um,ums,mt->ust", groups.env_given_zy, p_s, p_t)
        acc = estimated_accuracy_combined(post_s[:, :, None], env_post[:, None], over, under)
        table[:, k] = np.sum(joint * acc, axis=(1, 2))
    return table


def _mixture_entropy(post_given_env: np.ndarray, evidence_given_env: np.ndarray, env_belief: np.ndarray,
                     object_prior: np.ndarray) -> np.ndarray:
    """``H(P(x | z, y))`` with ``P(x|z,y) = sum_j P(x|z,w_j) P(w_j|y)`` (impossible-evidence rule)."""
    return entropy(mixture_object_posterior(post_given_env, evidence_given_env, env_belief, object_prior))


def conditioned_object_entropy_gain(groups: EvidenceGroups, class_lik: np.ndarray, object_prior: np.ndarray,
                                    env_sensor: np.ndarray, k: int) -> np.ndarray:
    """``J^X(k | Z, Y) = H(P(x|Z,Y)) - E[H(P(x | Z∪z^k, Y∪y^k))]`` ``[U]``, over ``P(z^k, y^k | Z, Y)``."""
    if k == 0:
        return np.zeros(groups.env_given_y.shape[0])
    q = groups.object_given_env
    now = _mixture_entropy(q, np.where(q.sum(axis=-1) > 0, 1.0, 0.0), groups.env_given_y, object_prior)
    p_s, post_s = _search_predictive(groups, class_lik, k)  # [U, m, N_s], [U, N_s, m, X]
    p_t, env_post = _environment_predictive(groups.env_given_y, env_sensor, k)  # [m, N_t], [U, N_t, m]
    joint = np.einsum("um,ums,mt->ust", groups.env_given_zy, p_s, p_t)
    after = _mixture_entropy(post_s[:, :, None], p_s.transpose(0, 2, 1)[:, :, None, :], env_post[:, None],
                             object_prior)  # [U, N_s, N_t]
    return now - np.sum(joint * after, axis=(1, 2))


def conditioned_environment_entropy_gain(groups: EvidenceGroups, env_sensor: np.ndarray, k: int) -> np.ndarray:
    """``J^E(k | Y) = H(P(.|Y)) - E[H(P(. | Y∪y^k))]`` ``[U]``, the ``y^k`` drawn from ``P(y^k | Z, Y)``."""
    if k == 0:
        return np.zeros(groups.env_given_y.shape[0])
    return environment_entropy_gains_of_parts(environment_entropy_parts(groups, env_sensor, [k]), env_sensor, [k])[:, 0]


def environment_entropy_parts(groups: EvidenceGroups, env_sensor: np.ndarray, ks: Sequence[int]) -> np.ndarray:
    """The per-state parts of ``J^E(k | Y)`` for each ``k >= 1`` of ``ks``, row by row: ``[U, m + 1 +
    sum_k N_t(k)]`` = ``P(w_j | Z, Y)``, ``H(P(.|Y))``, then ``H(P(. | Y∪y^k))`` per ``y^k`` multiset."""
    after = [entropy(_environment_predictive(groups.env_given_y, env_sensor, k)[1]) for k in ks]
    return np.concatenate([groups.env_given_zy, entropy(groups.env_given_y)[:, None], *after], axis=1)


def environment_entropy_gains_of_parts(parts: np.ndarray, env_sensor: np.ndarray, ks: Sequence[int]) -> np.ndarray:
    """``J^E(k | Y)`` ``[U, len(ks)]`` from :func:`environment_entropy_parts`. The prediction
    ``P(y^k | Z, Y)`` is one matrix product over all the states, whose rounding may depend on the
    other rows."""
    m = np.shape(env_sensor)[1]
    given_zy, now = np.ascontiguousarray(parts[:, :m]), parts[:, m]
    gains, start = [], m + 1
    for k in ks:
        p_t = environment_evidence(env_sensor, k)
        p_y = given_zy @ p_t  # [U, N_t]
        gains.append(now - np.sum(p_y * parts[:, start : start + p_t.shape[1]], axis=-1))
        start += p_t.shape[1]
    return np.stack(gains, axis=1)
