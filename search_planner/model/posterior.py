"""Bayes updates of the cell beliefs (paper eqs. updated_search, updated_environment, and the
mixture ``P(x|z,y) = sum_j P(x|z,w_j) P(w_j|y)`` of its §III-C), with docs/model.md §Posteriors
impossible-evidence rule.

Beliefs after many visits are kept as log-likelihoods, so the functions here take
``log P(evidence | hypothesis)`` and return normalised posteriors plus the evidence probability.
"""

from __future__ import annotations

import numpy as np

TINY = np.finfo(float).tiny  # 2.2e-308


def bayes_update(log_likelihood: np.ndarray, prior: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Posterior over the last axis and the evidence ``sum_h P(e|h) P(h)``.

    Where the evidence is impossible (probability 0) the posterior is all zeros, which is how
    docs/model.md §Posteriors counts ``max_x P(x|z,w)`` there. Possible evidence whose probability
    underflows (a very large count) is reported as the smallest normal double, so that it is
    never taken for impossible.
    """
    log_lik = np.asarray(log_likelihood, dtype=float)
    with np.errstate(divide="ignore"):
        log_joint = log_lik + np.log(np.asarray(prior, dtype=float))
    peak = np.max(log_joint, axis=-1, keepdims=True)
    possible = np.isfinite(peak)
    shifted = np.exp(log_joint - np.where(possible, peak, 0.0))
    total = shifted.sum(axis=-1, keepdims=True)
    post = np.where(possible, shifted / np.where(possible, total, 1.0), 0.0)
    evidence = np.where(possible, np.maximum(total * np.exp(np.where(possible, peak, 0.0)), TINY), 0.0)
    return post, evidence[..., 0]


def object_posterior_given_environment(log_lik_z: np.ndarray, object_prior: np.ndarray
                                       ) -> tuple[np.ndarray, np.ndarray]:
    """``P(x | z^k, w_j)`` (eq. updated_search) from ``log P(z^k | x, w_j)`` as ``[..., m, L+1]``.

    Returns the posterior ``[..., m, L+1]`` and ``P(z^k | w_j)`` as ``[..., m]``.
    """
    return bayes_update(log_lik_z, object_prior)


def environment_posterior(log_lik_y: np.ndarray, env_prior: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``P(E = w_j | y^k)`` (eq. updated_environment) from ``log P(y^k | w_j)`` as ``[..., m]``."""
    return bayes_update(log_lik_y, env_prior)


def mixture_object_posterior(post_given_env: np.ndarray, evidence_given_env: np.ndarray,
                             env_posterior_: np.ndarray, object_prior: np.ndarray) -> np.ndarray:
    """``P(x | z, y) = sum_j P(x|z,w_j) P(w_j|y)`` with the impossible-evidence rule.

    Terms with ``P(z|w_j) = 0`` are dropped and the remaining weights renormalised; where no
    weight remains the prior ``P(x)`` is returned. Shapes: ``[..., m, X]``, ``[..., m]``,
    ``[..., m]`` -> ``[..., X]``.
    """
    weights = np.where(evidence_given_env > 0.0, env_posterior_, 0.0)
    total = weights.sum(axis=-1, keepdims=True)
    some = total > 0.0
    weights = np.where(some, weights / np.where(some, total, 1.0), 0.0)
    mixed = np.einsum("...j,...jx->...x", weights, post_given_env)
    return np.where(some, mixed, np.broadcast_to(object_prior, mixed.shape))
