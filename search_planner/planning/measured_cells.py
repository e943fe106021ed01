"""Which cells of a row the search optimum measures, for a batch of sampled environment measurements
(the sampled ``Pbar`` of paper §V-C, eq. Pbar_line), compiled with numba.

Each draw fixes the row's values; the optimum is then the best among ``n`` full passes and the
partial passes ending the plan on the row (:class:`~.lane_optimizer.RowDecomposition`). The same
choice serves :meth:`~.lane_optimizer.RowDecomposition.best` (a batch of row tables) and the sampled
estimator, which counts what it needs draw by draw without materialising the draws' value tables.
"""

from __future__ import annotations

import numpy as np

from search_planner.planning.kernels import njit


@njit(cache=True, nogil=True)
def _choose(row: np.ndarray, rest_full: np.ndarray, rest_partial: np.ndarray, out: np.ndarray) -> float:
    """The optimum for a row with values ``row[c, k]``; ``out[c]``: whether it measures cell ``c``.

    Options in the order full passes ``n = 0..M``, then partial passes ``(n, side, p)``; the first
    best one wins (``(rest + full) + cumulative gain``, the same float operations for every draw)."""
    cols, k = row.shape
    m = k - 1
    full = np.zeros(k)
    for c in range(cols):
        for n in range(k):
            full[n] += row[c, n]
    best, pick_n, pick_side, pick_p = -np.inf, -1, 0, 0
    for n in range(k):
        score = rest_full[n] + full[n]
        if score > best or pick_n < 0:
            best, pick_n, pick_side, pick_p = score, n, -1, 0
    for n in range(m):
        for side in range(2):
            cum = 0.0
            for p in range(1, cols + 1):
                c = p - 1 if side == 0 else cols - p
                cum += row[c, n + 1] - row[c, n]
                score = rest_partial[n, side, p] + full[n] + cum
                if score > best:
                    best, pick_n, pick_side, pick_p = score, n, side, p
    for c in range(cols):
        if pick_side < 0:
            out[c] = pick_n >= 1
        else:
            inside = c < pick_p if pick_side == 0 else c >= cols - pick_p
            out[c] = inside or pick_n >= 1
    return best


@njit(cache=True, nogil=True)
def choose_batch(rows: np.ndarray, rest_full: np.ndarray, rest_partial: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_choose` for a batch of row value tables ``[N, cols, M+1]``: the optima ``[N]`` and the
    measured cells ``[N, cols]``."""
    n_batch, cols, _ = rows.shape
    best = np.empty(n_batch)
    measured = np.zeros((n_batch, cols), np.bool_)
    for b in range(n_batch):
        best[b] = _choose(rows[b], rest_full, rest_partial, measured[b])
    return best, measured


@njit(cache=True, nogil=True)
def pooled_counts(draws: np.ndarray, given_y: np.ndarray, rest_full: np.ndarray,
                  rest_partial: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(own, pooled_k, pooled_n)`` ``[cols, m]`` of a row from ``draws[i, y, t, j]`` (cell ``j``'s
    measurement in draw ``t`` for cell ``i`` at ``y``; ``draws[i, y, t, i] = y``) and the row's
    values given each measurement, ``given_y[j, y, k]``: ``own[i, y]`` counts the draws for ``(i, y)``
    that measure ``i``; every other draw counts for each cell ``j != i`` towards ``pooled_n[j, y_j]``
    and, when it measures ``j``, ``pooled_k[j, y_j]`` (the pooling of §V-C)."""
    cols, m, trials, _ = draws.shape
    k = given_y.shape[2]
    own = np.zeros((cols, m))
    pooled_k = np.zeros((cols, m))
    pooled_n = np.zeros((cols, m))
    row = np.empty((cols, k))
    measured = np.zeros(cols, np.bool_)
    for i in range(cols):
        for y in range(m):
            for t in range(trials):
                for j in range(cols):
                    row[j] = given_y[j, draws[i, y, t, j]]
                _choose(row, rest_full, rest_partial, measured)
                for j in range(cols):
                    if j == i:
                        own[i, y] += measured[j]
                    else:
                        yj = draws[i, y, t, j]
                        pooled_n[j, yj] += 1
                        pooled_k[j, yj] += measured[j]
    return own, pooled_k, pooled_n
