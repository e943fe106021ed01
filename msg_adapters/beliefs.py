"""Validation of an incoming ``belief/environment`` message (docs/ros.md "Message layouts"; what a
planner does with a bad one: docs/reliability.md "Diagnostics")."""

from __future__ import annotations

import numpy as np
from std_msgs.msg import Float64MultiArray

from msg_adapters.arrays import from_multiarray
from search_planner.model.scenario import Scenario

SUM_TOLERANCE = 1e-6


def environment_belief_from_multiarray(msg: Float64MultiArray, scenario: Scenario) -> np.ndarray:
    """``P(E | y)`` ``[K, m]`` of a ``[rows, cols, m]`` message; ``ValueError`` naming what is wrong
    (layout, shape, a value that is not a probability, a cell whose belief does not sum to 1)."""
    s = scenario
    belief = from_multiarray(msg)
    if belief.shape != (s.rows, s.cols, s.n_env):
        raise ValueError(f"shape {belief.shape}, expected {(s.rows, s.cols, s.n_env)}")
    flat = belief.reshape(s.n_cells, s.n_env)
    bad = ~np.isfinite(flat) | (flat < 0) | (flat > 1)
    if bad.any():
        cell = int(np.argwhere(bad)[0][0])
        raise ValueError(f"cell {divmod(cell, s.cols)} holds {flat[cell].tolist()}, not probabilities")
    sums = flat.sum(axis=1)
    off = np.abs(sums - 1.0) > SUM_TOLERANCE
    if off.any():
        cell = int(np.flatnonzero(off)[0])
        raise ValueError(f"cell {divmod(cell, s.cols)} sums to {sums[cell]:.9g}, not 1")
    return flat.copy()
