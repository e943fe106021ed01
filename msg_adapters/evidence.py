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
from search_planner.io.evidence_array import evidence_from_statistics
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import Scenario

LABELS = ("rows", "cols", "statistics")


def evidence_to_multiarray(scenario: Scenario, evidence: CellEvidence) -> Float64MultiArray:
    """The evidence of every cell, visit counts ``|Z_i|``, ``|Y_i|`` included."""
    k = scenario.n_cells
    stats = np.concatenate([evidence.log_lik_z.reshape(k, -1), evidence.log_lik_y,
                            evidence.search_visits[:, None], evidence.environment_visits[:, None]], axis=1)
    return to_multiarray(stats.reshape(scenario.rows, scenario.cols, -1), LABELS)


def evidence_from_multiarray(msg: Float64MultiArray, scenario: Scenario) -> CellEvidence:
    """The evidence of a message written by :func:`evidence_to_multiarray`; ``ValueError`` naming
    what is wrong (shape, NaN or positive log-likelihoods, counts not non-negative integers)."""
    return evidence_from_statistics(from_multiarray(msg), scenario)
