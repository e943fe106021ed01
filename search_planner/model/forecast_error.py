"""The expected forecast error of one cell, ``E_i(k)``: the separable error term of the
``calibrated`` method (docs/model.md "Expected forecast error").

After ``k`` further visits a searched cell contributes ``d_i = log â_i − log a_i`` to the mission's
signed forecast error, with ``â_i`` the accuracy the study anticipates (docs/evaluation.md: the
mixture estimate for the search vehicle, ``max_x P(x | z, δ*_W)`` for the combined one) and
``a_i = max_x P(x | z, e_i)`` the actual accuracy under the true environment ``e_i``; both floored
at 1e-12 before the log, as the study scores them. ``E_i(k) = E|d_i|`` under the predictive of the
truth and of the further measurements given the evidence so far (exact: evidence classes).
"""

from __future__ import annotations

import numpy as np

from search_planner.model.accuracy import estimated_accuracy_combined
from search_planner.model.evidence_values import EvidenceGroups, _environment_predictive, _search_predictive
from search_planner.model.posterior import mixture_object_posterior

ACCURACY_FLOOR = 1e-12  # the Monte Carlo study's floor before the log (docs/evaluation.md)
MOMENTS = {"abs": np.abs, "signed": lambda d: d, "square": np.square}


def _log_accuracy(accuracy: np.ndarray) -> np.ndarray:
    return np.log(np.maximum(accuracy, ACCURACY_FLOOR))


def expected_forecast_error(groups: EvidenceGroups, class_lik: np.ndarray, env_sensor: np.ndarray, k_max: int,
                            over: float, under: float, combined: bool, moment: str = "abs") -> np.ndarray:
    """``E_i(k | Z, Y) = E|log â_i − log a_i|`` ``[U, k_max+1]`` per evidence state; ``moment``
    ``"signed"`` gives ``E[d_i]`` and ``"square"`` ``E[d_i²]`` instead, ``d_i = log â_i − log a_i``
    (they explain the front, docs/calibration.md).

    The truth is drawn from ``P(e | Z, Y)``, the ``k`` further counts from ``P(z^k | Z, e)`` and,
    for the ``combined`` vehicle, the ``k`` environment readings from ``P(y^k | e)``. A cell never
    searched (no search evidence, ``k = 0``) is not scored: ``E = 0``.
    """
    belief = groups.env_given_zy  # [U, m] the truth's predictive
    table = np.empty((belief.shape[0], k_max + 1))
    for k in range(k_max + 1):
        p_s, post_s = _search_predictive(groups, class_lik, k)  # [U, m, N_s], [U, N_s, m, X]
        actual = _log_accuracy(post_s.max(axis=-1))  # [U, N_s, m]: a under each true environment
        if combined:
            p_t, env_post = _environment_predictive(groups.env_given_y, env_sensor, k)  # [m, N_t], [U, N_t, m]
            hat = estimated_accuracy_combined(post_s[:, :, None], env_post[:, None], over, under)  # [U, N_s, N_t]
            gap = _log_accuracy(hat)[..., None] - actual[:, :, None, :]  # [U, N_s, N_t, m]
            weight = np.einsum("um,ums,mt->ustm", belief, p_s, p_t)
        else:
            mixed = mixture_object_posterior(post_s, p_s.transpose(0, 2, 1), groups.env_given_y[:, None],
                                             groups.object_prior)  # [U, N_s, X]
            gap = _log_accuracy(mixed.max(axis=-1))[..., None] - actual  # [U, N_s, m]
            weight = np.einsum("um,ums->usm", belief, p_s)
        table[:, k] = np.sum((weight * MOMENTS[moment](gap)).reshape(belief.shape[0], -1), axis=1)
    searched = np.any(groups.log_z != 0.0, axis=(1, 2))
    table[~searched, 0] = 0.0
    return table
