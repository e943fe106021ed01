"""The per-cell evidence statistics array of ``belief/evidence`` (docs/ros.md "The whole belief"),
without ROS: what ``msg_adapters.evidence`` reads from a live message and ``replay`` from a bag."""

from __future__ import annotations

import numpy as np

from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import Scenario

MAX_COUNT = 2.0**53


def statistics_size(scenario: Scenario) -> int:
    m, x = scenario.n_env, scenario.max_count + 1
    return m * x + m + 2


def evidence_from_statistics(stats: np.ndarray, scenario: Scenario) -> CellEvidence:
    """The evidence held by ``stats [rows, cols, m·X + m + 2]``; ``ValueError`` naming what is wrong
    (shape, NaN or positive log-likelihoods, counts not non-negative integers)."""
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
