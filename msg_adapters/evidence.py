"""Per-cell evidence <-> std_msgs/Float64MultiArray on ``belief/evidence`` (docs/ros.md "The whole
belief").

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


def evidence_to_multiarray(scenario: Scenario, evidence: CellEvidence) -> Float64MultiArray:
    """The evidence of every cell, visit counts ``|Z_i|``, ``|Y_i|`` included."""
    k = scenario.n_cells
    stats = np.concatenate([evidence.log_lik_z.reshape(k, -1), evidence.log_lik_y,
                            evidence.search_visits[:, None], evidence.environment_visits[:, None]], axis=1)
    return to_multiarray(stats.reshape(scenario.rows, scenario.cols, -1), LABELS)


MAX_COUNT = 2.0**53


def evidence_from_multiarray(msg: Float64MultiArray, scenario: Scenario) -> CellEvidence:
    """The evidence of a message written by :func:`evidence_to_multiarray`; ``ValueError`` naming
    what is wrong (shape, NaN or positive log-likelihoods, counts not non-negative integers)."""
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
    if (counts > MAX_COUNT).any():  # beyond 2^53 a float no longer holds every integer (belief_server's bound)
        raise ValueError(f"belief/evidence visit counts must be <= 2^53, got {counts.max():.6g}")
    counts = counts.astype(np.int64)
    return CellEvidence(logs[:, : m * x].reshape(k, m, x).copy(), logs[:, m * x:].copy(), counts[:, 0].copy(),
                        counts[:, 1].copy())
