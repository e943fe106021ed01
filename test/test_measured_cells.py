"""The compiled per-draw optimum choice equals RowDecomposition.best, draw by draw, on random rows."""

import numpy as np
import pytest

from search_planner.planning.lane_optimizer import decompose_rows
from search_planner.planning.lanes import LanesModel
from search_planner.planning.measured_cells import pooled_counts


@pytest.mark.parametrize("seed", range(6))
def test_compiled_choice_equals_vectorised_best(seed):
    rng = np.random.default_rng(seed)
    rows, cols, visits, m = 3, int(rng.integers(2, 7)), int(rng.integers(1, 4)), 3
    model = LanesModel(rows, cols, int(rng.integers(0, rows)), int(rng.integers(0, 2)),
                       int(rng.integers(cols, 4 * (cols + 1))), visits)
    values = np.cumsum(rng.uniform(0, 1, (rows, cols, visits + 1)), axis=-1)
    row = int(rng.integers(0, rows))
    dec = decompose_rows(model, values)[row]
    given_y = np.cumsum(rng.uniform(0, 1, (cols, m, visits + 1)), axis=-1)
    if seed % 2:  # exact ties: every cell worth the same
        given_y[:] = given_y[0]
    trials = 7
    draws = rng.integers(0, m, (cols, m, trials, cols))
    for i in range(cols):
        draws[i, :, :, i] = np.arange(m)[:, None]
    own, pooled_k, pooled_n = pooled_counts(draws, given_y, dec.rest_full, dec.rest_partial)
    _, measured = dec.best(given_y[np.arange(cols), draws.reshape(-1, cols)])
    measured = measured.reshape(cols, m, trials, cols)
    # the counts, from the vectorised choice by definition
    for i in range(cols):
        for y in range(m):
            assert own[i, y] == measured[i, y, :, i].sum()
            others = [(j, yy, t) for j in range(cols) for yy in range(m) for t in range(trials) if j != i]
            hits = [(j, yy, t) for j, yy, t in others if draws[j, yy, t, i] == y]
            assert pooled_n[i, y] == len(hits)
            assert pooled_k[i, y] == sum(measured[j, yy, t, i] for j, yy, t in hits)
    assert 0 < pooled_k.sum() < pooled_n.sum() or seed % 2
