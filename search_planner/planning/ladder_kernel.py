"""The ladder DP's row step (:mod:`.ladder_dp`), compiled with numba like :mod:`.maxplus` (or run by
the interpreter for small problems, kernels.py).

``state[a, b, flag, placed, c]``: ``a``/``b`` vertical edges to the next row on the west/east side,
``flag`` whether the two sides' parts are joined (``BEFORE``/``DONE`` when no edge crosses),
``placed`` whether the last pass is placed, ``c`` the cost. A node's rule (an even degree, a pairing
without two passes or, except for the last row's U-turn, two down-edges meeting) is ``a >= lo`` of
one parity for each ``a2``, so the maxima over ``a`` and ``b`` are suffix maxima by parity.
"""

from __future__ import annotations

import numpy as np

from search_planner.planning.kernels import njit
from search_planner.planning.maxplus import FAST, _add_max, _first_finite, _halve


@njit(cache=True, nogil=True, fastmath=FAST)
def terminal_convolve(row: np.ndarray, gains: np.ndarray, costs: np.ndarray, length: int, lo: int,
                      half: np.ndarray, halved: bool, half_out: np.ndarray, out: np.ndarray) -> bool:
    """``out[c] = max_{p=1..length} row[c - costs[p]] + gains[p]`` (the last pass and the route home),
    ``lo`` being ``row``'s first finite index; whether any ``out[c]`` is finite (``row[lo]`` is).

    ``halved``: ``row`` is ``-inf`` off ``lo``'s parity and ``half`` holds it at that parity
    (:func:`_halve`); if every length that fits costs the same parity, the sums are then taken over
    those costs only (``half_out``: work space), the same floats at half the work."""
    n_c = row.shape[0]
    out[:] = -np.inf
    parity = -1
    for p in range(1, length + 1):
        if costs[p] + lo < n_c and gains[p] != -np.inf:
            if parity < 0:
                parity = costs[p] % 2
            elif costs[p] % 2 != parity:
                halved = False
    if parity < 0:
        return False
    if not halved:
        for p in range(1, length + 1):
            cost = costs[p]
            if cost + lo < n_c and gains[p] != -np.inf:
                _add_max(out[cost + lo:], row[lo: n_c - cost], gains[p])
        return True
    base = lo + parity  # out is finite at base + 2 m only
    n_out = (n_c - base + 1) // 2
    half_out[:n_out] = -np.inf
    for p in range(1, length + 1):
        cost = costs[p]
        if cost + lo < n_c and gains[p] != -np.inf:
            shift = (cost - parity) // 2
            _add_max(half_out[shift: n_out], half[: n_out - shift], gains[p])  # n_out - shift <= n_src
    out[base::2] = half_out[:n_out]
    return True


@njit(cache=True, nogil=True, fastmath=FAST)
def _bounds(out: int, n: int, term: int, here: int, nsp: bool, bounce_out_ok: bool,
            bounce_in_ok: bool) -> tuple[int, int, bool, bool]:
    """For ``out`` edges to the next row at a node with ``n`` passes, the last pass (``term``) and
    the start (``here``): (least and most positive in-degree, both of the right parity; whether 0 in
    is allowed; whether the node is in the walk with 0 in). ``bounce_*_ok``: whether two out-edges
    (in-edges) may meet at the node."""
    passes = n + term + (here if nsp else 0)
    base = out + n + term + here
    parity = base % 2
    lo = 2 * passes - base
    hi = 1 << 20
    if not bounce_out_ok:
        lo = max(lo, out - n - term - here)
    if not bounce_in_ok:
        hi = base
    zero_ok = lo <= 0 <= hi and parity == 0
    u = max(lo, 1)
    if u % 2 != parity:
        u += 1
    if hi % 2 != parity:
        hi -= 1
    return u, hi, zero_ok, base > 0


@njit(cache=True, nogil=True, fastmath=FAST)
def _max_into(dst: np.ndarray, src: np.ndarray) -> None:
    """``dst = max(dst, src)`` elementwise."""
    np.maximum(dst, src, dst)


def _max_into_numpy(dst: np.ndarray, src: np.ndarray) -> None:
    np.maximum(dst, src, out=dst)


_max_into.python_version = _max_into_numpy


@njit(cache=True, nogil=True, fastmath=FAST)
def _suffix(src: np.ndarray, out: np.ndarray) -> None:
    """``out[u] = max_{x >= u, x = u mod 2, x >= 1} src[x]`` along the first axis (``out`` -inf past it)."""
    k = src.shape[0] - 1
    out[:] = -np.inf
    for u in range(k, 0, -1):
        out[u] = src[u]
        if u + 2 <= k:
            _max_into(out[u], out[u + 2])




@njit(cache=True, nogil=True, fastmath=FAST)
def _span(src: np.ndarray, lo: int, hi: int, out: np.ndarray) -> None:
    """``out = max_{x = lo, lo + 2, .., hi} src[x]`` along the first axis."""
    out[:] = -np.inf
    for x in range(lo, hi + 1, 2):
        _max_into(out, src[x])


def scratch_size(k1: int, n_c: int) -> int:
    """Floats of the work arrays :func:`ladder_step` needs for states ``[k1, k1, 2, 2, n_c]``."""
    return ((k1 + 2) * k1 * 4 + (k1 + 2) * 4 + k1 * 4 + 4 + k1 * k1 * 2 + (k1 + 2) * (k1 + 2) * 4) * n_c \
        + (k1 * k1 * 2 + 1) * (n_c // 2 + 1)




@njit(cache=True, nogil=True, fastmath=FAST)
def _scratch(scratch: np.ndarray, k1: int, n_c: int):
    """The work arrays, views of one buffer allocated once per DP (fresh large arrays every row would
    cost their page faults each time)."""
    n_h = n_c // 2 + 1
    sizes = ((k1 + 2) * k1 * 4 * n_c, (k1 + 2) * 4 * n_c, k1 * 4 * n_c, 4 * n_c, k1 * k1 * 2 * n_c,
             (k1 + 2) * (k1 + 2) * 4 * n_c, k1 * k1 * 2 * n_h, n_h)
    at = 0
    parts = []
    for size in sizes:
        parts.append(scratch[at: at + size])
        at += size
    return (parts[0].reshape((k1 + 2, k1, 2, 2, n_c)), parts[1].reshape((k1 + 2, 2, 2, n_c)),
            parts[2].reshape((k1, 2, 2, n_c)), parts[3].reshape((2, 2, n_c)), parts[4].reshape((k1, k1, 2, 1, n_c)),
            parts[5].reshape((k1 + 2, k1 + 2, 2, 2, n_c)), parts[6].reshape((k1, k1, 2, n_h)), parts[7])


@njit(cache=True, nogil=True, fastmath=FAST)
def ladder_step(new: np.ndarray, state: np.ndarray, full_r: np.ndarray, gain_r: np.ndarray, cost_r: np.ndarray,
                length: int, step_w: int, step_e: int, start_w: int, start_e: int, nsp: bool, bounce_out_ok: bool,
                bounce_in_ok: bool, out_limit: int, join: np.ndarray, variants: int, plain_ns: int,
                scratch: np.ndarray) -> None:
    """One row of the ladder DP: ``state`` before the row -> ``new`` (``-inf`` on entry), for the
    variants in the bit mask ``variants`` (bit 0: no last pass on this row; bits 1, 2: the last
    pass entering from the west / east) and, for the variant without it, the pass counts ``n`` in
    the bit mask ``plain_ns``, so that two threads can share a row.

    ``full_r[n]``: the run's value with ``n`` passes; ``gain_r[side, n, p]``/``cost_r[side, p]``:
    what a last pass of ``p`` cells from ``side`` adds and costs (with the route home); ``join``:
    the flag table of :func:`.ladder_dp._join_table` (``-1``: not allowed). The DP over the rows in
    reverse order (for the row decomposition) forbids meeting in-edges instead of out-edges: the
    in-degree then has an upper bound too, and the maxima over it are taken over its range."""
    k1 = state.shape[0]
    k = k1 - 1
    n_c = state.shape[4]
    max_visits = full_r.shape[0] - 1
    outs = out_limit + 1
    suf_a, suf_b, span_a, span_b, term_src, suf_by_key, halves, half_out = _scratch(scratch, k1, n_c)
    _suffix(state, suf_a)
    # the suffix over b of each distinct W-side aggregate (0: a = 0, u: a >= u), built once per
    # (variant, n), and the first reachable cost of each of its blocks (-1: not looked at yet)
    # (the W-side aggregates of the state itself serve every n of the variant without the last pass)
    have = np.zeros(k1 + 2, np.bool_)
    first = np.full((k1 + 2, k1 + 2, 2, 2), -1, np.int64)
    lo_unplaced = np.empty((k1, k1, 2), np.int64)  # the first reachable cost of each state not yet placed
    halved = np.zeros((k1, k1, 2), np.bool_)  # whether it is in ``halves``, its costs of one parity
    if variants & 0b110:
        for a in range(k1):
            for b in range(k1):
                for g in range(2):
                    lo_unplaced[a, b, g] = _first_finite(state[a, b, g, 0])
                    if lo_unplaced[a, b, g] < n_c:
                        halved[a, b, g] = _halve(state[a, b, g, 0], lo_unplaced[a, b, g], halves[a, b, g])
    for tv in range(3):
        if not (variants >> tv) & 1:
            continue
        for n in range(max_visits + 1 - (1 if tv else 0)):
            w = full_r[n]
            if w == -np.inf or tv == 0 and not (plain_ns >> n) & 1:
                continue
            t_w = 1 if tv == 1 else 0
            t_e = 1 if tv == 2 else 0
            if tv == 0:
                src = state
            else:
                side = tv - 1
                alive = False
                for a in range(k1):
                    for b in range(k1):
                        for g in range(2):
                            if lo_unplaced[a, b, g] >= n_c:  # nothing reaches it
                                term_src[a, b, g, 0] = -np.inf
                                continue
                            if terminal_convolve(state[a, b, g, 0], gain_r[side, n], cost_r[side], length,
                                                 lo_unplaced[a, b, g], halves[a, b, g], halved[a, b, g], half_out,
                                                 term_src[a, b, g, 0]):
                                alive = True
                if not alive:
                    continue
                src = term_src
                _suffix(src, suf_a[:, :, :, :1])  # (the terminal variants come after every tv = 0 one)
            n_e = src.shape[3]
            if tv or not have.any():  # a new source: its aggregates are built afresh
                have[:] = False
                first[:] = -1
            for a2 in range(outs):
                u_a, hi_a, zero_a, act0_w = _bounds(a2, n, t_w, start_w, nsp, bounce_out_ok, bounce_in_ok)
                for za in range(2):
                    if za == 0 and not zero_a or za == 1 and u_a > min(k, hi_a):
                        continue
                    agg = 0 if za == 0 else (u_a if hi_a >= k else -1)  # which W-side aggregate
                    if za == 0:
                        upper = src[0, :, :, :n_e]
                    elif hi_a >= k:
                        upper = suf_a[u_a, :, :, :n_e]
                    else:
                        upper = span_a[:, :, :n_e]
                        _span(src, u_a, hi_a, upper)
                    act_w = 1 if (za == 1 or act0_w) else 0
                    if agg < 0:
                        below = suf_b[:, :, :n_e]
                        _suffix(upper, below)
                    else:
                        below = suf_by_key[agg, :, :, :n_e]
                        if not have[agg]:
                            _suffix(upper, below)
                            have[agg] = True
                    for b2 in range(outs):
                        move = n * (length + 1) + a2 * step_w + b2 * step_e
                        if move >= n_c:
                            continue
                        u_b, hi_b, zero_b, act0_e = _bounds(b2, n, t_e, start_e, nsp, bounce_out_ok, bounce_in_ok)
                        for zb in range(2):
                            if zb == 0 and not zero_b or zb == 1 and u_b > min(k, hi_b):
                                continue
                            slot = 0 if zb == 0 else (u_b if hi_b >= k else -1)  # 0: b = 0, else b >= u_b
                            if zb == 0:
                                block = upper[0]
                            elif hi_b >= k:
                                block = below[u_b]
                            else:
                                block = span_b[:, :n_e]
                                _span(upper, u_b, hi_b, block)
                            act_e = 1 if (zb == 1 or act0_e) else 0
                            for g in range(2):
                                key = (za << 7 | zb << 6 | g << 5 | (1 if a2 > 0 else 0) << 4
                                       | (1 if b2 > 0 else 0) << 3 | (1 if n > 0 else 0) << 2 | act_w << 1 | act_e)
                                g2 = join[key]
                                if g2 < 0:
                                    continue
                                for e in range(n_e):
                                    e2 = 1 if tv else e
                                    if agg >= 0 and slot >= 0:
                                        if first[agg, slot, g, e] < 0:
                                            first[agg, slot, g, e] = _first_finite(block[g, e])
                                        lo = min(first[agg, slot, g, e], n_c - move)
                                    else:
                                        lo = _first_finite(block[g, e, : n_c - move])
                                    _add_max(new[a2, b2, g2, e2, move + lo:], block[g, e, lo: n_c - move], w)
