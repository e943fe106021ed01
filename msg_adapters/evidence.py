"""Per-cell evidence <-> std_msgs/Float64MultiArray on ``belief/evidence`` (docs/ros.md "Evidence").

Dims ``rows, cols, statistics``; the ``m·X + m + 2`` statistics of a cell are
``log P(z^k | x, w_j)`` (``j``-major, ``x`` = 0..L), then ``log P(y^k | w_j)``, then the number
of search and of environment measurements of the cell. ``-inf`` (impossible evidence) travels as is.
"""

from __future__ import annotations

import numpy as np
from std_msgs.msg import Float64MultiArray

from msg_adapters.arrays import from_multiarray, to_multiarray
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import Scenario

LABELS = ("rows", "cols", "statistics")


def statistics_size(scenario: Scenario) -> int:
    m, x = scenario.n_env, scenario.max_count + 1
    return m * x + m + 2


def evidence_to_multiarray(scenario: Scenario, evidence: CellEvidence, visits: np.ndarray) -> Float64MultiArray:
    """The evidence and the visit counts ``visits[i] = (|Z_i|, |Y_i|)`` ``[K, 2]`` of every cell."""
    k = scenario.n_cells
    stats = np.concatenate([evidence.log_lik_z.reshape(k, -1), evidence.log_lik_y,
                            np.asarray(visits, dtype=float).reshape(k, 2)], axis=1)
    return to_multiarray(stats.reshape(scenario.rows, scenario.cols, -1), LABELS)


def evidence_from_multiarray(msg: Float64MultiArray, scenario: Scenario) -> tuple[CellEvidence, np.ndarray]:
    """(evidence, visits ``[K, 2]`` int) of a message written by :func:`evidence_to_multiarray`;
    ``ValueError`` naming what is wrong (shape, NaN or +inf, counts not non-negative integers)."""
    stats = from_multiarray(msg)
    expected = (scenario.rows, scenario.cols, statistics_size(scenario))
    if stats.shape != expected:
        raise ValueError(f"belief/evidence has shape {stats.shape}, expected {expected}")
    m, x, k = scenario.n_env, scenario.max_count + 1, scenario.n_cells
    stats = stats.reshape(k, -1)
    logs, counts = stats[:, : m * x + m], stats[:, m * x + m:]
    if np.isnan(logs).any() or (logs > 0).any():
        raise ValueError("belief/evidence log-likelihoods must be <= 0 and not NaN")
    if not np.all(np.isfinite(counts)) or (counts < 0).any() or (counts != np.round(counts)).any():
        raise ValueError("belief/evidence visit counts must be non-negative integers")
    evidence = CellEvidence(logs[:, : m * x].reshape(k, m, x).copy(), logs[:, m * x:].copy())
    return evidence, counts.astype(np.int64)
