"""The general-purpose baseline: the lanes planning problem as a MILP, solved by HiGHS.

Same problem as :mod:`search_planner.planning.lane_optimizer` (maximise ``sum_i g_i(k_i)`` over lane
plans within the budget), formulated independently with integer variables:

- ``x[r, n]``: row ``r`` gets exactly ``n`` full passes; ``y[r, side, n, p]``: the path ends with a
  partial pass of ``p`` cells over row ``r`` (entering from ``side``) that already has ``n`` passes;
- ``m[r]``: moves between rows ``r`` and ``r+1`` along the outside column; ``e[r]``: the walk ends
  on row ``r``; ``o[r]``: row ``r``'s occupancy, ``2 o[r] = m[r-1] + m[r] + [r = start] + e[r]``
  (the walk is an Eulerian trail), and every pass needs one occupancy;
- ``z``, ``u``: the walk's rows form one interval containing the start;
- ``pi``, ``t``: ``T = 2 t + pi`` full passes; the partial pass enters from the start side iff ``T``
  is even.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import lil_matrix

from search_planner.planning.lane_optimizer import row_tables
from search_planner.planning.lanes import LanesModel


class _Vars:
    def __init__(self) -> None:
        self.size = 0
        self.lower: list[float] = []
        self.upper: list[float] = []

    def add(self, shape: tuple[int, ...], upper: float) -> np.ndarray:
        count = int(np.prod(shape)) if shape else 1
        index = np.arange(self.size, self.size + count).reshape(shape)
        self.size += count
        self.lower += [0.0] * count
        self.upper += [upper] * count
        return index


def solve_milp(model: LanesModel, values: np.ndarray, time_limit: float = 600.0) -> tuple[float, bool]:
    """Optimal objective (and whether HiGHS proved it) of the lane plan problem (the whole rectangle
    only: a survey area's runs, edge steps and recovery route are not formulated here)."""
    if model.geometry is not None or model.end is not None:
        raise ValueError("the MILP baseline formulates the whole rectangle only, not a survey area or a recovery cell")
    rows, cols, m_vis = model.rows, model.cols, model.max_visits
    mmax = 2 * m_vis + 1
    full, gains = row_tables(values)
    v = _Vars()
    x = v.add((rows, m_vis + 1), 1)
    y = v.add((rows, 2, m_vis, cols), 1)
    m = v.add((max(rows - 1, 0),), mmax)
    e = v.add((rows,), 1)
    o = v.add((rows,), mmax + 1)
    z = v.add((rows,), 1)
    u = v.add((rows,), 1)
    pi = v.add((), 1)
    t = v.add((), rows * m_vis)
    rows_of: list[tuple[dict[int, float], float, float]] = []

    def con(coef: dict[int, float], lo: float, hi: float) -> None:
        rows_of.append((coef, lo, hi))

    for r in range(rows):
        con({int(i): 1.0 for i in x[r]}, 1, 1)
        for side in range(2):
            for n in range(m_vis):
                for p in range(cols):
                    con({int(y[r, side, n, p]): 1.0, int(x[r, n]): -1.0}, -np.inf, 0)
        con({**{int(i): 1.0 for i in y[r].ravel()}, int(e[r]): -1.0}, -np.inf, 0)
        parity = {int(e[r]): 1.0, int(o[r]): -2.0}
        if r > 0:
            parity[int(m[r - 1])] = 1.0
        if r < rows - 1:
            parity[int(m[r])] = parity.get(int(m[r]), 0.0) + 1.0
        rhs = -1.0 if r == model.start_row else 0.0
        con(parity, rhs, rhs)
        occupancy = {int(o[r]): 1.0, **{int(x[r, n]): -float(n) for n in range(1, m_vis + 1)}}
        occupancy.update({int(i): -1.0 for i in y[r].ravel()})
        con(occupancy, 0, np.inf)
        con({int(o[r]): 1.0, int(z[r]): -(mmax + 1.0)}, -np.inf, 0)
        contiguous = {int(z[r]): 1.0, int(u[r]): -1.0}
        if r > 0:
            contiguous[int(z[r - 1])] = -1.0
        con(contiguous, -np.inf, 0)
    for r in range(rows - 1):
        con({int(m[r]): 1.0, int(z[r]): -1.0, int(z[r + 1]): -1.0}, -1, np.inf)
        con({int(m[r]): 1.0, int(z[r]): -float(mmax)}, -np.inf, 0)
        con({int(m[r]): 1.0, int(z[r + 1]): -float(mmax)}, -np.inf, 0)
    con({int(i): 1.0 for i in y.ravel()}, -np.inf, 1)
    con({int(i): 1.0 for i in e}, 1, 1)
    con({int(i): 1.0 for i in u}, 1, 1)
    con({int(z[model.start_row]): 1.0}, 1, 1)
    passes = {int(x[r, n]): float(n) for r in range(rows) for n in range(1, m_vis + 1)}
    con({**passes, int(t): -2.0, int(pi): -1.0}, 0, 0)
    same = {int(i): 1.0 for i in y[:, model.start_side].ravel()}
    con({**same, int(pi): 1.0}, -np.inf, 1)
    other = {int(i): 1.0 for i in y[:, 1 - model.start_side].ravel()}
    con({**other, int(pi): -1.0}, -np.inf, 0)
    cost = {int(i): 1.0 for i in m}
    cost.update({int(x[r, n]): float(n * (cols + 1)) for r in range(rows) for n in range(1, m_vis + 1)})
    cost.update({int(y[r, s, n, p]): float(p + 2) for r in range(rows) for s in range(2)
                 for n in range(m_vis) for p in range(cols)})
    con(cost, -np.inf, model.budget + 1)

    a = lil_matrix((len(rows_of), v.size))
    lo, hi = np.empty(len(rows_of)), np.empty(len(rows_of))
    for k, (coef, low, high) in enumerate(rows_of):
        for j, c in coef.items():
            a[k, j] = c
        lo[k], hi[k] = low, high
    objective = np.zeros(v.size)
    objective[x.ravel()] = -full.ravel()
    objective[y.ravel()] = -gains[:, :, :, 1:].ravel()
    result = milp(objective, constraints=LinearConstraint(a.tocsr(), lo, hi), integrality=np.ones(v.size),
                  bounds=Bounds(v.lower, v.upper), options={"time_limit": time_limit, "mip_rel_gap": 0.0})
    if result.x is None:
        raise RuntimeError(f"HiGHS found no solution: {result.message}")
    return -float(result.fun), result.status == 0
