"""Cell-wise characterization gain (paper §V-D, eqs. gain_line_cell, Pbar_line, indicator).

``G_i = sum_y P(Y_i = y) R_i(y) [Pbar_i(y) + c' (1 - Pbar_i(y))]``, where ``Pbar_i(y)`` is the
probability, over the environment measurements of the other cells of cell ``i``'s row, that the
optimal search path (``search/proposed`` on the beliefs with that row updated, every other row
at its prior) measures cell ``i``. Every search optimum needed here differs from the prior
problem in one row only, so it comes from a :class:`~.lane_optimizer.RowDecomposition` of that
row (all rows' from two DP passes, :func:`~.lane_optimizer.decompose_rows`), then a cheap maximum
per measurement combination (compiled for the sampled draws: :mod:`~.measured_cells`).
"""

from __future__ import annotations

import numpy as np

from search_planner.parallel import map_chunks
from search_planner.planning.lane_optimizer import RowDecomposition, decompose_rows
from search_planner.planning.lanes import LanesModel, PlanError
from search_planner.planning.measured_cells import pooled_counts

EXACT_COMBINATION_LIMIT = 2_000_000
BATCH = 50_000


def measurement_predictive(env_belief: np.ndarray, env_sensor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``P(Y_i = y)`` as ``[K, m]`` and ``P(E_i | y)`` as ``[K, m(y), m(w)]``."""
    joint = np.asarray(env_belief)[:, None, :] * np.asarray(env_sensor)[None, :, :]  # [K, y, w]
    p_y = joint.sum(axis=-1)
    post = np.divide(joint, p_y[..., None], out=np.zeros_like(joint), where=p_y[..., None] > 0)
    return p_y, post


def _given_y(lanes: LanesModel, post: np.ndarray, v_table: np.ndarray, row: int,
             columns: range | None = None) -> np.ndarray:
    """The row's cells' (``columns``': default all) search values given each ``y``: ``[cols, m(y), M+1]``."""
    columns = range(lanes.cols) if columns is None else columns
    cells = [row * lanes.cols + c for c in columns]
    with np.errstate(divide="ignore"):
        return np.log(np.maximum(post[cells] @ v_table[:, : lanes.max_visits + 1], 1e-300))


def _exclusive_products(prob: np.ndarray) -> np.ndarray:
    """``out[:, i] = prod_{j != i} prob[:, j]`` without dividing (probabilities may be 0)."""
    ones = np.ones((prob.shape[0], 1))
    prefix = np.cumprod(np.concatenate([ones, prob[:, :-1]], axis=1), axis=1)
    suffix = np.cumprod(np.concatenate([ones, prob[:, ::-1][:, :-1]], axis=1), axis=1)[:, ::-1]
    return prefix * suffix


def measured_probability_exact(lanes: LanesModel, search_values: np.ndarray, p_y: np.ndarray,
                               post: np.ndarray, v_table: np.ndarray) -> np.ndarray:
    """``Pbar_i(y)`` ``[K, m]`` by enumerating every measurement combination of each row (eq. Pbar_line);
    on a survey area over each row's run (the other cells are never measured: ``Pbar = 0``)."""
    m = p_y.shape[1]
    widest = max(lanes.run_length(r) for r in range(lanes.rows))
    if m**widest > EXACT_COMBINATION_LIMIT:
        raise PlanError(f"exact Pbar needs m^cols = {m}^{widest} = {m**widest} search optima per row "
                        f"(limit {EXACT_COMBINATION_LIMIT}); use sampling (characterization_trials > 0)")
    pbar = np.zeros((lanes.rows * lanes.cols, m))
    combos_of: dict[int, np.ndarray] = {}
    for row, dec in enumerate(decompose_rows(lanes, search_values)):
        columns = dec.columns(lanes.cols)
        cols = len(columns)
        if cols == 0:
            continue
        if cols not in combos_of:
            combos_of[cols] = np.stack(np.unravel_index(np.arange(m**cols), (m,) * cols), axis=1)  # [N, cols]
        combos_all = combos_of[cols]
        given_y = _given_y(lanes, post, v_table, row, columns)
        py_row = p_y[[row * lanes.cols + c for c in columns]]
        acc = np.zeros((cols, m))
        full_row = RowDecomposition(dec.row, dec.rest_full, dec.rest_partial)  # over the run's cells only
        for start in range(0, combos_all.shape[0], BATCH):
            combos = combos_all[start : start + BATCH]
            _, measured = full_row.best(given_y[np.arange(cols), combos])
            weight = _exclusive_products(py_row[np.arange(cols), combos])  # P(Y_{-i} = y_{-i})
            contrib = weight * measured
            for y in range(m):
                acc[:, y] += np.sum(np.where(combos == y, contrib, 0.0), axis=0)
        pbar[[row * lanes.cols + c for c in columns]] = acc
    return pbar


def measured_probability_sampled(lanes: LanesModel, search_values: np.ndarray, p_y: np.ndarray,
                                 post: np.ndarray, v_table: np.ndarray, trials: int,
                                 rng: np.random.Generator, jobs: int = 1,
                                 scheduler: str | None = None) -> np.ndarray:
    """The paper's estimate ``(k + k_y) / (Nbar + Nbar_y)`` of ``Pbar_i(y)`` ``[K, m]``.

    For each cell ``i`` and value ``y``, ``trials`` (``Nbar``) draws of the other cells' ``y``
    from their predictive distributions; every draw also counts, for each other cell ``j``,
    towards ``(k_y, Nbar_y)`` of the value it drew at ``j`` (the pooling of §V-C).

    Row ``r`` reads the uniforms a single pass over the rows would give it (``rng`` advanced by
    the draws of rows ``0..r-1``), so rows run on ``jobs`` processes in any order with the same
    result, on local processes or the Dask cluster at ``scheduler`` (docs/cluster.md); ``rng`` is left
    advanced past every draw.
    """
    cols, m = lanes.cols, p_y.shape[1]
    per_row = cols * m * trials * cols
    bits = rng.bit_generator
    decompositions = decompose_rows(lanes, search_values)
    columns = [dec.columns(cols) for dec in decompositions]
    chunks = [(dec, _given_y(lanes, post, v_table, dec.row, cells), p_y[[dec.row * cols + c for c in cells]], trials)
              for dec, cells in zip(decompositions, columns, strict=True)]
    if not hasattr(bits, "advance"):  # a generator without jump-ahead: one sequential pass
        rows = [_sampled_row((*chunk, rng)) for chunk in chunks]
    else:
        chunks = [(*chunk, _advanced(bits, row * per_row)) for row, chunk in enumerate(chunks)]
        rows = map_chunks(_sampled_row, chunks, jobs=jobs, scheduler=scheduler)
        bits.advance(lanes.rows * per_row)
    pbar = np.zeros((lanes.rows * cols, m))
    for dec, cells, row_pbar in zip(decompositions, columns, rows, strict=True):
        pbar[[dec.row * cols + c for c in cells]] = row_pbar  # cells off the run: never measured
    return pbar


def _advanced(bits: np.random.BitGenerator, draws: int) -> np.random.Generator:
    """A generator on a copy of ``bits`` advanced by ``draws`` 64-bit draws."""
    copy = type(bits)()
    copy.state = bits.state
    copy.advance(draws)
    return np.random.Generator(copy)


def _sampled_row(chunk: tuple[RowDecomposition, np.ndarray, np.ndarray, int, np.random.Generator]) -> np.ndarray:
    """Sampled ``Pbar`` of one row's cells ``[cols, m]`` (module level: it runs in worker processes)."""
    dec, given_y, py_row, trials, rng = chunk
    cols, m = py_row.shape
    if cols == 0:
        return np.zeros((0, m))
    cdf = np.cumsum(py_row, axis=1)  # [cols, m]
    u = rng.random((cols, m, trials, cols))
    draws = np.minimum(np.sum(u[..., None] > cdf[None, None, None], axis=-1), m - 1)  # [i, y, t, j]
    for i in range(cols):
        draws[i, :, :, i] = np.arange(m)[:, None]
    own, pooled_k, pooled_n = pooled_counts(draws, given_y, dec.rest_full, dec.rest_partial)
    return (own + pooled_k) / (trials + pooled_n)


def characterization_gain(p_y: np.ndarray, reduction: np.ndarray, pbar: np.ndarray,
                          unsearched_weight: float) -> np.ndarray:
    """``G_i = sum_y P(Y_i = y) R_i(y) [Pbar_i(y) + c' (1 - Pbar_i(y))]`` ``[K]`` (eq. gain_line_cell)."""
    indicator = pbar + unsearched_weight * (1.0 - pbar)
    return np.sum(p_y * reduction * indicator, axis=1)
