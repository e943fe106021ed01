"""Environment preference order, the over/under losses ``L_V`` and ``L_W``, the Bayes estimate
``delta*`` (paper eq. optimalEhat) and the reduction of uncertainty ``R(y)``.

``L_V`` (eq. lossFunction) and ``L_W`` (eq. lossFunctionCompound) are the same function of the
environment *values* (``V_1(w)`` for ``L_V``, ``W(w) = max_x P(x|z,w)`` for ``L_W``); docs/model.md §Values
names the costs by meaning: ``over`` when the estimate is better than the truth, ``under`` when
it is worse.
"""

from __future__ import annotations

import numpy as np

# F(n) <= tau is tested with this absolute slack, so a cumulative probability that equals tau
# in exact arithmetic is not pushed over it by floating-point rounding.
TIE_TOLERANCE = 1e-12


def preference_order(values: np.ndarray) -> np.ndarray:
    """Environment indices sorted by value ascending; ties keep index order (stable sort)."""
    return np.argsort(values, axis=-1, kind="stable")


def linear_loss(true_value: np.ndarray, estimate_value: np.ndarray, over: float, under: float) -> np.ndarray:
    """``L(e, delta)``: ``under*(val(e)-val(delta))`` if ``delta <= e``, ``over*(val(delta)-val(e))`` otherwise."""
    diff = np.asarray(estimate_value) - np.asarray(true_value)
    return np.where(diff > 0.0, over * diff, -under * diff)


def bayes_environment_estimate(belief: np.ndarray, values: np.ndarray, over: float, under: float) -> np.ndarray:
    """``delta*`` (eq. optimalEhat), verbatim: ``w_(l+1)`` in value order, ``l = max{n <= m-1 : F(n) <= tau}``.

    ``belief`` and ``values`` broadcast over leading axes; the last axis is the environment.
    Returns the 0-based environment index; ``w_1`` (the lowest) when no ``n`` qualifies.
    """
    belief = np.asarray(belief, dtype=float)
    values = np.asarray(values, dtype=float)
    shape = np.broadcast_shapes(belief.shape, values.shape)
    order = np.broadcast_to(preference_order(values), shape)  # sort the values once, not per belief
    ordered = np.take_along_axis(np.broadcast_to(belief, shape), order, axis=-1)
    tau = under / (under + over)
    # F(n) for n = 1..m-1, summed in order as cumsum would (a loop is faster on the short last axis)
    cumulative = ordered[..., 0]
    ell = np.zeros(shape[:-1], dtype=np.int64)
    for n in range(1, shape[-1]):
        ell += cumulative <= tau + TIE_TOLERANCE
        cumulative = cumulative + ordered[..., n]
    return np.take_along_axis(order, ell[..., None], axis=-1)[..., 0]


def expected_loss(belief: np.ndarray, values: np.ndarray, estimate: np.ndarray, over: float, under: float
                  ) -> np.ndarray:
    """Posterior expected loss ``sum_j q_j L(w_j, delta)`` (eqs. expectedLoss, condExpLoss)."""
    values = np.broadcast_to(values, np.broadcast_shapes(np.shape(belief), np.shape(values)))
    est_value = np.take_along_axis(values, np.asarray(estimate)[..., None], axis=-1)
    return np.sum(belief * linear_loss(values, est_value, over, under), axis=-1)


def bayes_risk(belief: np.ndarray, values: np.ndarray, over: float, under: float) -> np.ndarray:
    """Expected loss of the Bayes estimate for ``belief``."""
    return expected_loss(belief, values, bayes_environment_estimate(belief, values, over, under), over, under)


def uncertainty_reduction(env_prior: np.ndarray, env_sensor: np.ndarray, v1: np.ndarray,
                          over: float, under: float) -> np.ndarray:
    """``R_i(y)`` for one environment measurement ``y`` at each cell: ``[K, m]``.

    ``R(y) = E[L_V(e, delta*(p))] - E[L_V(e, delta*(P(.|y))) | y]``; 0 where ``P(y) = 0``.
    """
    prior = np.asarray(env_prior, dtype=float)
    joint = prior[:, None, :] * np.asarray(env_sensor)[None, :, :]  # [K, y, j]
    p_y = joint.sum(axis=-1)
    post = np.divide(joint, p_y[..., None], out=np.zeros_like(joint), where=p_y[..., None] > 0)
    reduction = bayes_risk(prior, v1, over, under)[:, None] - bayes_risk(post, v1, over, under)
    return np.where(p_y > 0, reduction, 0.0)
