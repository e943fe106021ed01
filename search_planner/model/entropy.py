"""Entropy-change values of the baselines (paper §IV-A and §VII): ``J(E)``, ``J^E(k)``, ``J^X(k)``.

Natural logarithms. docs/model.md §Values decision: ``J(E) = H(p) - sum_y P(y) H(P(.|y))`` (the expectation
the paper means; its formula drops ``P(y)``).
"""

from __future__ import annotations

import numpy as np

from search_planner.model.accuracy import search_terms
from search_planner.model.evidence import environment_evidence
from search_planner.model.posterior import mixture_object_posterior


def entropy(p: np.ndarray, axis: int = -1) -> np.ndarray:
    """Shannon entropy in nats, ``0 log 0 = 0``."""
    p = np.asarray(p, dtype=float)
    logs = np.log(p, out=np.zeros_like(p), where=p > 0)
    return 0.0 - np.sum(p * logs, axis=axis)  # 0.0 - ... turns -0.0 into 0.0


def _environment_posteriors(env_prior: np.ndarray, env_sensor: np.ndarray, k: int
                            ) -> tuple[np.ndarray, np.ndarray]:
    """``P(y^k)`` as ``[K, N_t]`` and ``P(E | y^k)`` as ``[K, N_t, m]`` over the y-multisets."""
    joint = np.asarray(env_prior)[:, :, None] * environment_evidence(env_sensor, k)[None]  # [K, m, N_t]
    p_t = joint.sum(axis=1)
    post = np.divide(joint, p_t[:, None, :], out=np.zeros_like(joint), where=p_t[:, None, :] > 0)
    return p_t, post.transpose(0, 2, 1)


def environment_entropy_gain(env_prior: np.ndarray, env_sensor: np.ndarray, k: int = 1) -> np.ndarray:
    """``J^E(k) = H(p) - E_{y^k} H(P(.|y^k))`` per cell ``[K]``; ``k = 1`` is ``J(E)``."""
    if k == 0:
        return np.zeros(np.shape(env_prior)[0])
    p_t, post = _environment_posteriors(env_prior, env_sensor, k)
    return entropy(env_prior) - np.sum(p_t * entropy(post), axis=-1)


def object_entropy_gain(env_prior: np.ndarray, class_lik: np.ndarray, object_prior: np.ndarray,
                        env_sensor: np.ndarray, k: int) -> np.ndarray:
    """``J^X(k) = H(P(x)) - E_{z^k, y^k} H(P(x | z^k, y^k))`` per cell ``[K]`` (combined vehicle)."""
    if k == 0:
        return np.zeros(np.shape(env_prior)[0])
    priors, inverse = np.unique(np.asarray(env_prior), axis=0, return_inverse=True)  # once per distinct prior
    return _object_entropy_gain(priors, class_lik, object_prior, env_sensor, k)[inverse.reshape(-1)]


def _object_entropy_gain(env_prior: np.ndarray, class_lik: np.ndarray, object_prior: np.ndarray,
                         env_sensor: np.ndarray, k: int) -> np.ndarray:
    p_s, post_s = search_terms(class_lik, object_prior, k)  # [m, N_s], [N_s, m, X]
    p_t_given_w = environment_evidence(env_sensor, k)  # [m, N_t]
    _, env_post = _environment_posteriors(env_prior, env_sensor, k)  # [K, N_t, m]
    joint = np.einsum("km,ms,mt->kst", np.asarray(env_prior), p_s, p_t_given_w)
    mixed = mixture_object_posterior(post_s[None, :, None], p_s.T[None, :, None, :],
                                     env_post[:, None], object_prior)  # [K, N_s, N_t, X]
    return entropy(object_prior) - np.sum(joint * entropy(mixed), axis=(1, 2))
