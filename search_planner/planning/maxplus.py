"""The lane optimiser's row step and its (max, +) kernels, compiled with numba (cached on disk
after the first compilation, docs/scaling.md "Why numba").

The partial pass that ends a plan adds ``gain(p)`` for ``p`` cells at a cost of ``p`` moves, so the
optimiser needs ``out[c] = max_p src[c - p] + gain(p)`` over a budget axis: a (max, +) convolution
of length ``cols`` (docs/scaling.md, "Complexity"). One fused loop per slice keeps the row in cache.
"""

from __future__ import annotations

import numpy as np

from search_planner.planning.kernels import njit

FAST = {"nnan"}  # no NaN ever reaches the kernels (capped values are -inf, never -inf - -inf)


@njit(cache=True, nogil=True, fastmath=FAST)
def _add_max(dst: np.ndarray, src: np.ndarray, value: float) -> None:
    """``dst = max(dst, src + value)`` elementwise (equal lengths); a loop LLVM vectorises."""
    for c in range(dst.shape[0]):
        v = src[c] + value
        if v > dst[c]:
            dst[c] = v


def _add_max_numpy(dst: np.ndarray, src: np.ndarray, value: float) -> None:
    """:func:`_add_max` for the interpreted kernels (kernels.py): the same maxima, vectorised."""
    np.maximum(dst, src + value, out=dst)


_add_max.python_version = _add_max_numpy


@njit(cache=True, nogil=True, fastmath=FAST)
def _convolve(row: np.ndarray, gain: np.ndarray, p_max: int, out: np.ndarray) -> None:
    """``out[c] = max_{p=1..p_max} row[c - p] + gain[p]`` (``-inf`` where no ``p`` fits)."""
    n_c = row.shape[0]
    out[:] = -np.inf
    for p in range(1, min(p_max, n_c - 1) + 1):
        _add_max(out[p:], row[: n_c - p], gain[p])


@njit(cache=True, nogil=True, fastmath=FAST)
def lane_step(new: np.ndarray, state: np.ndarray, full_r: np.ndarray, gain_r: np.ndarray,
              partial_sides: np.ndarray, is_s: int, is_last: bool, partial_ok: bool, free_partial: bool,
              skip_zero: bool, before: float, has_before: bool, no_start_pass: bool, modes: int) -> None:
    """One row of the lane DP (lane_optimizer._LaneDP, docs/planning.md "Exact optimiser").

    ``state[m, mode, e, par, c]`` before the row -> ``new``, the state after it (``-inf`` on entry).
    ``full_r[n]``: the row's value with ``n`` full passes; ``gain_r[side, n, p]``: what a partial
    pass of ``p`` cells adds; ``before``: the value of the rows above when the walk starts on this
    row (``has_before``). Only the modes in the bit mask ``modes`` (``1 << mode``) are computed and
    written: modes never mix, so calls for disjoint masks may run at once on one ``new``.
    """
    n_m, _, _, _, n_c = state.shape
    mmax = n_m - 1
    max_visits = full_r.shape[0] - 1
    cols = gain_r.shape[2] - 1
    neg = -np.inf
    if skip_zero:  # the walk's support has ended: the row gets no pass
        for mode in range(3):
            if not (modes >> mode) & 1:
                continue
            for e in range(2):
                for par in range(2):
                    _add_max(new[0, mode, e, par], state[0, mode, e, par], full_r[0])
    # suffix[u]: best over incoming m_in = u, u + 2, ... (m_in >= u of u's parity), m_in moves charged;
    # "m_in >= t of parity q" is suffix[t] or suffix[t + 1]
    suffix = np.full((mmax + 3, 3, 2, 2, n_c), neg)
    alive = np.zeros(mmax + 3, np.bool_)
    for t in range(mmax, 0, -1):
        suffix[t] = suffix[t + 2]
        alive[t] = alive[t + 2]
        if t < n_c:
            for mode in range(3):
                if not (modes >> mode) & 1:
                    continue
                for e in range(2):
                    for par in range(2):
                        _add_max(suffix[t, mode, e, par, t:], state[t, mode, e, par, : n_c - t], 0.0)
                        alive[t] = alive[t] or state[t, mode, e, par, : n_c - t].max() > -np.inf
    m_out_count = 1 if is_last else mmax + 1
    row = np.empty(n_c)
    conv = np.empty((mmax + 3, 2, 2, 2, n_c))  # [suffix u, starting, partial mode, par, c]
    done = np.zeros((mmax + 3, 2), np.bool_)
    for end_here in range(2):
        for pe in range(2):
            if pe and not (end_here and partial_ok) or pe and not modes & 6:
                continue
            for n in range(max_visits + 1 - pe):
                shift = n * (cols + 1)
                if shift >= n_c:
                    continue
                flip = n % 2
                value = full_r[n]
                done[:] = False
                for m_out in range(m_out_count):
                    need = 2 * (n + pe) - m_out - is_s - end_here
                    if is_s and no_start_pass and n + pe > 0:
                        need += 2
                    q = (m_out + is_s + end_here) % 2
                    t = min(max(need, 1), mmax + 1)
                    u = t if t % 2 == q else t + 1  # the suffix holding m_in >= t of parity q
                    starts = m_out >= 1 or (is_s == 1 and end_here == 1)
                    starting = has_before and q == 0 and need <= 0 and starts
                    if not alive[u] and not starting:
                        continue
                    st = 1 if starting else 0
                    if pe:
                        if not done[u, st]:
                            done[u, st] = True
                            for mo in range(2):
                                if not (modes >> (1 + mo)) & 1:
                                    continue
                                side = partial_sides[mo]
                                for par in range(2):
                                    row[:] = suffix[u, 1 + mo, 0, par]
                                    if starting and par == 0 and before > row[0]:
                                        row[0] = before
                                    out = conv[u, st, mo, par]
                                    if free_partial:
                                        out[:] = row
                                        continue
                                    _convolve(row, gain_r[side, n], cols, out)
                        for mo in range(2):
                            if not (modes >> (1 + mo)) & 1:
                                continue
                            for par in range(2):
                                _add_max(new[m_out, 1 + mo, 1, par ^ flip, shift:],
                                         conv[u, st, mo, par, : n_c - shift], value)
                        continue
                    for mode in range(1 if end_here else 3):
                        if not (modes >> mode) & 1:
                            continue
                        for e in range(1 if end_here else 2):
                            for par in range(2):
                                dst = new[m_out, mode, 1 if end_here else e, par ^ flip]
                                _add_max(dst[shift:], suffix[u, mode, e, par, : n_c - shift], value)
                                if starting and e == 0 and par == 0 and before + value > dst[shift]:
                                    dst[shift] = before + value


@njit(cache=True, nogil=True, fastmath=FAST)
def best_within(top: np.ndarray, bottom_prefix: np.ndarray, limit: int) -> float:
    """``max_{a + b <= limit} top[a] + bottom[b]``, ``bottom_prefix`` being ``bottom``'s running
    maximum (the two halves of a plan meeting at a row boundary, lane_optimizer.decompose_rows)."""
    best = -np.inf
    n_b = bottom_prefix.shape[0]
    for a in range(min(limit, top.shape[0] - 1) + 1):
        if top[a] == -np.inf:
            continue
        v = top[a] + bottom_prefix[min(limit - a, n_b - 1)]
        if v > best:
            best = v
    return best


@njit(cache=True, nogil=True, fastmath=FAST)
def best_within_each(top: np.ndarray, bottom_prefix: np.ndarray, low: int, out: np.ndarray) -> None:
    """``out[j] = max(out[j], best_within(top, bottom_prefix, low + j))`` for every ``j`` (limits
    ``low >= 0`` upward): one limit per length of the partial pass that ends the plan."""
    n_b = bottom_prefix.shape[0]
    n_out = out.shape[0]
    for a in range(min(low + n_out - 1, top.shape[0] - 1) + 1):
        ta = top[a]
        if ta == -np.inf:
            continue
        first = max(0, a - low)  # limits low + j >= a
        for j in range(first, n_out):
            v = ta + bottom_prefix[min(low + j - a, n_b - 1)]
            if v > out[j]:
                out[j] = v
