"""The fleet split's kernels (docs/fleets.md "The optimal split"), compiled with numba like the lane
kernels (:mod:`.kernels`: small problems run interpreted).

- :func:`band_bounds`: the upper bounds (docs/fleets.md "Bounds"), a knapsack over a band's rows for
  every band start ``s`` at once while the band's last row ``e`` grows: full passes (a row's run plus
  its exit move) and one last pass, by the exact moves used (on the rectangle only multiples of a
  full pass plus a last pass are reachable, so the loops skip almost every entry).
- :func:`split_rows`: the split's dynamic programme over rows and sets of vehicles.
"""

from __future__ import annotations

import numpy as np

from search_planner.planning.kernels import njit


@njit(cache=True, nogil=True)
def _add_full_passes(dst: np.ndarray, value: float, k: int, c: int, cost: int, full_gain: np.ndarray,
                     sided: bool) -> None:
    """From an entry of kind ``k`` worth ``value`` at ``c`` moves: ``v = 1 .. cap`` more full passes
    of ``cost`` moves, worth ``full_gain[v]``, into ``dst[kind, moves]`` (the kind flips with an odd
    ``v`` when ``sided``)."""
    budget = dst.shape[1] - 1
    for v in range(1, full_gain.shape[0]):
        t = c + v * cost
        if t > budget:
            return
        kk = k ^ (v & 1) if sided else 0
        if value + full_gain[v] > dst[kk, t]:
            dst[kk, t] = value + full_gain[v]


@njit(cache=True, nogil=True)
def band_bounds(full_gain: np.ndarray, pass_cost: np.ndarray, term_moves: np.ndarray, term_value: np.ndarray,
                term_side: np.ndarray, reach: np.ndarray, need: np.ndarray, sided: bool, start_side: int,
                budget: int, upper: np.ndarray) -> None:
    """``upper[s, e]``: the best knapsack value within ``budget - need[s, e]`` moves over rows
    ``s .. e`` (for ``e <= reach[s]``; ``-inf`` entries elsewhere are left alone), at least 0.

    ``full_gain[t, n]``: row ``t``'s gain with ``n`` full passes, each ``pass_cost[t]`` moves;
    option ``o`` of row ``t``'s last pass (after ``n`` full ones there) adds ``term_value[t, o, n]``
    for ``term_moves[t, o]`` moves entering from ``term_side[t, o]``. With ``sided`` the state keeps
    the parity of the full passes (whole) and the last pass's side xor that parity (ended), which
    must end equal to ``start_side``: full passes alternate the side the next pass enters from."""
    n, cap1 = full_gain.shape
    cap = cap1 - 1
    options = term_moves.shape[1]
    kinds = 2 if sided else 1
    neg = -np.inf
    whole = np.full((kinds, n, budget + 1), neg)
    whole[0, :, 0] = 0.0
    ended = np.full((kinds, n, budget + 1), neg)
    new_w = np.empty((kinds, budget + 1))
    new_e = np.empty((kinds, budget + 1))
    final = start_side if sided else 0
    for e in range(n):
        cost = pass_cost[e]
        for s in range(e + 1):
            if reach[s] < e:
                continue
            new_w[:] = whole[:, s]  # no full pass on row e
            new_e[:] = ended[:, s]
            for k in range(kinds):
                for c in range(budget + 1):
                    w = whole[k, s, c]
                    if w > neg:
                        _add_full_passes(new_w, w, k, c, cost, full_gain[e], sided)
                        for v in range(cap):  # the last pass on row e after v full ones there
                            at = c + v * cost
                            if at > budget:
                                break
                            par = k ^ (v & 1) if sided else 0
                            here = w + full_gain[e, v]
                            for o in range(options):
                                t = at + term_moves[e, o]
                                if t > budget:
                                    continue
                                kk = par ^ term_side[e, o] if sided else 0
                                value = here + term_value[e, o, v]
                                if value > new_e[kk, t]:
                                    new_e[kk, t] = value
                    x = ended[k, s, c]
                    if x > neg:
                        _add_full_passes(new_e, x, k, c, cost, full_gain[e], sided)
            whole[:, s] = new_w
            ended[:, s] = new_e
            left = budget - need[s, e]
            best = 0.0
            for c in range(left + 1):
                if ended[final, s, c] > best:
                    best = ended[final, s, c]
            upper[s, e] = best


@njit(cache=True, nogil=True)
def split_rows(tables: np.ndarray, best: np.ndarray, back_t: np.ndarray, back_v: np.ndarray,
               back_s: np.ndarray) -> None:
    """``best[t, S]``: the largest total gain of bands within the first ``t`` rows flown by exactly the
    vehicles in the bit mask ``S``, with ``tables[v, s, e]`` vehicle ``v``'s gain (or bound) for band
    ``s .. e`` (``best`` enters ``-inf`` but ``best[0, 0] = 0``). Each entry records where it comes
    from: the previous ``t``, the vehicle of the band ending here (-1: none) and the previous set."""
    count, n = tables.shape[0], tables.shape[1]
    full = 1 << count
    for t in range(n):
        for subset in range(full):  # row t in no band
            if best[t, subset] > best[t + 1, subset]:
                best[t + 1, subset] = best[t, subset]
                back_t[t + 1, subset], back_v[t + 1, subset], back_s[t + 1, subset] = t, -1, subset
        for v in range(count):
            for subset in range(full):
                here = best[t, subset]
                if (subset >> v) & 1 or here == -np.inf:
                    continue
                target = subset | (1 << v)
                for e in range(t, n):  # band t .. e ends before row e + 1
                    total = here + tables[v, t, e]
                    if total > best[e + 1, target]:
                        best[e + 1, target] = total
                        back_t[e + 1, target], back_v[e + 1, target], back_s[e + 1, target] = t, v, subset
