"""Estimation accuracies: ``V_k(w)`` (eqs. estimationaccuracy_wj, V_EEA), the anticipated
accuracy ``A_i(k)`` (eq. estimationaccuracy) and the combined vehicle's expected estimated
accuracy ``C_i(k)`` (eqs. W_EA, EEAgZY, PzyJoint). All sums over ``z`` are exact (evidence classes).
"""

from __future__ import annotations

import numpy as np

from search_planner.model.environment_loss import bayes_environment_estimate
from search_planner.model.evidence import environment_evidence, search_evidence


def search_terms(class_lik: np.ndarray, object_prior: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """For ``k`` visits: ``P(z^k | w_j)`` as ``[m, N_s]`` and ``P(x | z^k, w_j)`` as ``[N_s, m, X]``.

    The posterior is all zeros where ``P(z^k | w_j) = 0`` (impossible evidence).
    """
    joint = search_evidence(class_lik, k) * np.asarray(object_prior)[None, :, None]  # [m, X, N_s]
    p_s = joint.sum(axis=1)
    post = np.divide(joint, p_s[:, None, :], out=np.zeros_like(joint), where=p_s[:, None, :] > 0)
    return p_s, np.transpose(post, (2, 0, 1))


def accuracy_given_environment(class_lik: np.ndarray, object_prior: np.ndarray, k_max: int) -> np.ndarray:
    """``V_k(w_j) = sum_{z^k} max_x P(z^k|x,w_j) P(x)`` as ``[m, k_max+1]``; ``V_0 = max_x P(x)``."""
    m = class_lik.shape[0]
    table = np.empty((m, k_max + 1))
    table[:, 0] = np.max(object_prior)
    for k in range(1, k_max + 1):
        joint = search_evidence(class_lik, k) * np.asarray(object_prior)[None, :, None]
        table[:, k] = joint.max(axis=1).sum(axis=-1)
    return table


def anticipated_accuracy(env_prior: np.ndarray, v_table: np.ndarray) -> np.ndarray:
    """``A_i(k) = sum_j p_j(i) V_k(w_j)`` as ``[K, k_max+1]``."""
    return np.asarray(env_prior) @ v_table


def estimated_accuracy_combined(post_given_env: np.ndarray, env_post: np.ndarray,
                                over: float, under: float) -> np.ndarray:
    """``max_x P(x | z, delta*_W(z, y))`` (eq. estimateAccuracyEstimate).

    ``W(w_j) = max_x P(x|z,w_j)`` (0 for impossible evidence) orders the environments and gives
    the loss values; ``delta*_W`` is the Bayes estimate for ``P(.|y)``. Shapes ``[..., m, X]`` and
    ``[..., m]`` (broadcasting) -> ``[...]``.
    """
    w_values = np.max(post_given_env, axis=-1)
    estimate = bayes_environment_estimate(env_post, w_values, over, under)
    w_values = np.broadcast_to(w_values, np.broadcast_shapes(w_values.shape, np.shape(env_post)))
    return np.take_along_axis(w_values, estimate[..., None], axis=-1)[..., 0]


def combined_accuracy(env_prior: np.ndarray, class_lik: np.ndarray, object_prior: np.ndarray,
                      env_sensor: np.ndarray, k_max: int, over: float, under: float) -> np.ndarray:
    """``C_i(k) = sum_{z^k, y^k} P(z^k, y^k) max_x P(x | z^k, delta*_W(z^k, y^k))`` as ``[K, k_max+1]``."""
    priors, inverse = np.unique(np.asarray(env_prior), axis=0, return_inverse=True)
    table = np.empty((priors.shape[0], k_max + 1))
    table[:, 0] = np.max(object_prior)
    for k in range(1, k_max + 1):
        p_s, post_s = search_terms(class_lik, object_prior, k)  # [m, N_s], [N_s, m, X]
        p_t = environment_evidence(env_sensor, k)  # [m, N_t]
        joint_t = priors[:, :, None] * p_t[None]  # [U, m, N_t]
        joint_st = np.einsum("ms,umt->ust", p_s, joint_t)  # P(z^k, y^k) [U, N_s, N_t]
        p_t_marg = joint_t.sum(axis=1)  # [U, N_t]
        env_post = np.divide(joint_t, p_t_marg[:, None, :], out=np.zeros_like(joint_t),
                             where=p_t_marg[:, None, :] > 0).transpose(0, 2, 1)  # [U, N_t, m]
        acc = estimated_accuracy_combined(post_s[None, :, None], env_post[:, None], over, under)
        table[:, k] = np.sum(joint_st * acc, axis=(1, 2))
    return table[inverse.reshape(-1)]
