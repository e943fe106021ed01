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
def _first_finite(row: np.ndarray) -> int:
    """Index of ``row``'s first entry above ``-inf`` (its length if none): no cost below it is reached."""
    lo = 0
    while lo < row.shape[0] and row[lo] == -np.inf:
        lo += 1
    return lo


def _first_finite_numpy(row: np.ndarray) -> int:
    """:func:`_first_finite` for the interpreted kernels (kernels.py): the same index, vectorised."""
    finite = row > -np.inf
    return int(np.argmax(finite)) if finite.any() else row.shape[0]


_first_finite.python_version = _first_finite_numpy


@njit(cache=True, nogil=True, fastmath=FAST)
def _halve(row: np.ndarray, lo: int, half: np.ndarray) -> bool:
    """``half[j] = row[lo + 2 j]``; whether ``row`` is ``-inf`` at every cost of the other parity (a
    plan's cost has the parity of its moves on the grid, so a state's reachable costs have one)."""
    n_c = row.shape[0]
    for c in range(lo + 1, n_c, 2):
        if row[c] != -np.inf:
            return False
    for j in range((n_c - lo + 1) // 2):
        half[j] = row[lo + 2 * j]
    return True


def _halve_numpy(row: np.ndarray, lo: int, half: np.ndarray) -> bool:
    """:func:`_halve` for the interpreted kernels (kernels.py), vectorised."""
    if (row[lo + 1::2] != -np.inf).any():
        return False
    half[: (row.shape[0] - lo + 1) // 2] = row[lo::2]
    return True


_halve.python_version = _halve_numpy


@njit(cache=True, nogil=True, fastmath=FAST)
def _convolve(row: np.ndarray, gain: np.ndarray, p_max: int, out: np.ndarray) -> None:
    """``out[c] = max_{p=1..p_max} row[c - p] + gain[p]`` (``-inf`` where no ``p`` fits).

    Only the sums with a finite ``row[c - p]`` are taken (the others are ``-inf`` and never the
    maximum): from ``row``'s first finite cost ``lo`` on, and when ``row`` is ``-inf`` at every cost
    of the other parity (a state's reachable costs have one parity, :func:`_halve`), over the costs
    of ``lo``'s parity only, the lengths ``p`` of each parity landing on one parity of ``c``: the
    same floats at half the work (an empty row: none)."""
    n_c = row.shape[0]
    out[:] = -np.inf
    lo = _first_finite(row)
    p_top = min(p_max, n_c - 1 - lo)  # lo + p < n_c
    if p_top < 1:
        return
    half = np.empty((n_c - lo + 1) // 2)
    if not _halve(row, lo, half):
        for p in range(1, p_top + 1):
            _add_max(out[lo + p:], row[lo: n_c - p], gain[p])
        return
    half_out = np.empty(half.shape[0])
    for parity in range(2):  # p = parity + 2 s lands on c = lo + parity + 2 (j + s), half[j] = row[lo + 2 j]
        base = lo + parity
        n_out = (n_c - base + 1) // 2  # <= half's length
        half_out[:n_out] = -np.inf
        for p in range(2 - parity, p_top + 1, 2):
            shift = (p - parity) // 2
            _add_max(half_out[shift: n_out], half[: n_out - shift], gain[p])
        out[base::2] = half_out[:n_out]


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
