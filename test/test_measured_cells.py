"""The compiled per-draw optimum choice (RowDecomposition.best and the sampled estimator's counts)
equals a vectorised numpy reference, draw by draw, on random rows."""

import numpy as np
import pytest

from search_planner.planning.lane_optimizer import decompose_rows
from search_planner.planning.lanes import LanesModel
from search_planner.planning.measured_cells import pooled_counts


def vectorised_best(dec, row_values):
    """Reference: the optimum and measured cells of each row table ``[N, cols, M+1]``, by numpy over
    the whole batch (the flat option order: full passes, then partial ``(n, side, p)``)."""
    n_batch, cols, k = row_values.shape
    m = k - 1
    full = row_values.sum(axis=1)  # [N, M+1]
    inc = row_values[:, :, 1:] - row_values[:, :, :-1]  # [N, cols, M]
    west = np.cumsum(inc, axis=1).transpose(0, 2, 1)  # [N, M, p-1]
    east = np.cumsum(inc[:, ::-1], axis=1).transpose(0, 2, 1)
    gain = np.stack([west, east], axis=2)  # [N, M, side, p-1]
    score_full = dec.rest_full[None] + full  # [N, M+1]
    score_part = dec.rest_partial[None, :, :, 1:] + full[:, :m, None, None] + gain  # [N, M, 2, cols]
    flat = np.concatenate([score_full, score_part.reshape(n_batch, -1)], axis=1)
    pick = np.argmax(flat, axis=1)
    best = flat[np.arange(n_batch), pick]
    measured = np.zeros((n_batch, cols), dtype=bool)
    is_full = pick < k
    measured[is_full] = (pick[is_full] >= 1)[:, None]
    part = np.flatnonzero(~is_full)
    if part.size:
        n, side, p_minus = np.unravel_index(pick[part] - k, (m, 2, cols))
        col = np.arange(cols)[None]
        west_cover = col < (p_minus[:, None] + 1)
        east_cover = col >= cols - (p_minus[:, None] + 1)
        cover = np.where(side[:, None] == 0, west_cover, east_cover)
        measured[part] = cover | (n[:, None] >= 1)
    return best, measured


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
    tables = given_y[np.arange(cols), draws.reshape(-1, cols)]
    best, measured = vectorised_best(dec, tables)
    compiled_best, compiled_measured = dec.best(tables)
    np.testing.assert_array_equal(compiled_best, best)
    np.testing.assert_array_equal(compiled_measured, measured)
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
