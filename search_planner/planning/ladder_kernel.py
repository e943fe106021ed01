"""The ladder DP's row step (:mod:`.ladder_dp`), compiled with numba like :mod:`.maxplus` (or run by
the interpreter for small problems, kernels.py).

``state[a, b, flag, placed, q, j]``: ``a``/``b`` vertical edges to the next row on the west/east
side, ``flag`` whether the two sides' parts are joined (``BEFORE``/``DONE`` when no edge crosses),
``placed`` whether the last pass is placed, and the cost ``c = 2 j + q`` stored by parity: every
move is one grid step, so a state's reachable costs have one parity and the loops skip the other
half, which is ``-inf`` (a half holding a cost is never skipped, so this never relies on it). A
node's rule (an even degree, a pairing without two passes or, except for the last row's U-turn, two
down-edges meeting) is ``a >= lo`` of one parity for each ``a2``, so the maxima over ``a`` and
``b`` are suffix maxima by parity.
"""

from __future__ import annotations

import numpy as np

from search_planner.planning.kernels import njit
from search_planner.planning.maxplus import FAST, _add_max, _first_finite


@njit(cache=True, nogil=True, fastmath=FAST)
def _add_copy(dst: np.ndarray, src: np.ndarray, value: float) -> None:
    """``dst = src + value`` elementwise (equal lengths): :func:`.maxplus._add_max` where ``dst`` is ``-inf``."""
    for c in range(dst.shape[0]):
        dst[c] = src[c] + value


def _add_copy_numpy(dst: np.ndarray, src: np.ndarray, value: float) -> None:
    np.add(src, value, out=dst)


_add_copy.python_version = _add_copy_numpy


@njit(cache=True, nogil=True, fastmath=FAST)
def terminal_convolve(row: np.ndarray, gains: np.ndarray, costs: np.ndarray, length: int, lo: np.ndarray, n_c: int,
                      out: np.ndarray, first: np.ndarray) -> bool:
    """``out[c] = max_{p=1..length} row[c - costs[p]] + gains[p]`` (the last pass and the route home)
    on the cost axis stored by parity (``row[q, j]``: cost ``2 j + q < n_c``), ``lo[q]`` being the
    first finite index of ``row[q]`` (a half of ``-inf`` is skipped: a state's reachable costs have
    one parity); ``first[q]``: where ``out[q]`` becomes finite (``out[q]`` is written from there
    only, ``(n_c - q + 1) // 2`` if nowhere). Whether any ``out[c]`` is finite."""
    first[0], first[1] = (n_c + 1) // 2, n_c // 2
    for q in range(2):
        start = lo[q]
        if start >= (n_c - q + 1) // 2:
            continue
        for p in range(1, length + 1):
            if gains[p] == -np.inf:
                continue
            moved = costs[p] + q  # the cost of row[q, 0] after the pass: out[moved % 2, moved // 2 + j]
            q2, shift = moved % 2, moved // 2
            stop = (n_c - q2 + 1) // 2 - shift  # row[q, j] fits for j < stop (out[q2] ends at shift + stop)
            if start >= stop:
                continue
            f = first[q2]  # out[q2] is -inf below f, so the part below it is a copy
            if shift + start < f:
                _add_copy(out[q2, shift + start: f], row[q, start: f - shift], gains[p])
                first[q2] = shift + start
                if f < shift + stop:
                    _add_max(out[q2, f: shift + stop], row[q, f - shift: stop], gains[p])
            else:
                _add_max(out[q2, shift + start: shift + stop], row[q, start: stop], gains[p])
    return first[0] < (n_c + 1) // 2 or first[1] < n_c // 2


@njit(cache=True, nogil=True, fastmath=FAST)
def _max_into(dst: np.ndarray, src: np.ndarray) -> None:
    """``dst = max(dst, src)`` elementwise."""
    np.maximum(dst, src, dst)


def _max_into_numpy(dst: np.ndarray, src: np.ndarray) -> None:
    np.maximum(dst, src, out=dst)


_max_into.python_version = _max_into_numpy


@njit(cache=True, nogil=True, fastmath=FAST)
def _max_rows(dst: np.ndarray, i: int, src: np.ndarray, j: int, firsts: np.ndarray, fi: int, fj: int, lim: int) -> None:
    """``dst[i] = max(dst[i], src[j])`` on ``[.., lim)``, each ``-inf`` below its first finite index
    (``firsts[fi]``; ``fj``; ``lim`` or more: none) and read only from there: the part below the
    other's is a copy; ``firsts[fi]`` updated."""
    fd = firsts[fi]
    if fj >= lim:
        return
    if fd >= lim:
        dst[i, fj: lim] = src[j, fj: lim]
    elif fj < fd:
        dst[i, fj: fd] = src[j, fj: fd]
        _max_into(dst[i, fd: lim], src[j, fd: lim])
    else:
        _max_into(dst[i, fj: lim], src[j, fj: lim])
    firsts[fi] = min(fd, fj)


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
def _suffix(src: np.ndarray, f_src: np.ndarray, levels: int, per: int, out: np.ndarray, f_out: np.ndarray,
            n_c: int) -> None:
    """``out[u] = max_{x >= u, x = u mod 2, x >= 1} src[x]`` over ``levels`` levels of ``per`` rows
    each (row ``x * per + r``; ``r``'s parity is its cost parity), ``f_*``: each row's first finite
    index; ``out`` is written only from there (``f_out`` past the axis: nowhere; levels ``0``,
    ``levels``, ``levels + 1`` are nowhere)."""
    for r in range((levels + 2) * per):
        f_out[r] = n_c
    for u in range(levels - 1, 0, -1):
        for r in range(per):
            lim = (n_c - r % 2 + 1) // 2
            i = u * per + r
            _max_rows(out, i, src, i, f_out, i, f_src[i], lim)
            if u + 2 < levels:
                _max_rows(out, i, out, i + 2 * per, f_out, i, f_out[i + 2 * per], lim)


@njit(cache=True, nogil=True, fastmath=FAST)
def _span(src: np.ndarray, f_src: np.ndarray, per: int, lo: int, hi: int, out: np.ndarray, f_out: np.ndarray,
          n_c: int) -> None:
    """``out[r] = max_{x = lo, lo + 2, .., hi} src[x * per + r]``, first finite indices as :func:`_suffix`."""
    for r in range(per):
        f_out[r] = n_c
        lim = (n_c - r % 2 + 1) // 2
        for x in range(lo, hi + 1, 2):
            _max_rows(out, r, src, x * per + r, f_out, r, f_src[x * per + r], lim)


def scratch_size(k1: int, n_h: int) -> int:
    """Floats of the work arrays :func:`ladder_step` needs for states ``[k1, k1, 2, 2, 2, n_h]``."""
    return (((k1 + 2) * k1 + (k1 + 2) + k1 + 1 + (k1 + 2) * (k1 + 2)) * 8 + k1 * k1 * 4) * n_h  # as _scratch


@njit(cache=True, nogil=True, fastmath=FAST)
def _scratch(scratch: np.ndarray, k1: int, n_h: int):
    """The work arrays (rows of ``n_h`` costs), views of one buffer allocated once per DP (fresh large
    arrays every row would cost their page faults each time)."""
    counts = ((k1 + 2) * k1 * 8, (k1 + 2) * 8, k1 * 8, 8, k1 * k1 * 4, (k1 + 2) * (k1 + 2) * 8)
    at = 0
    parts = []
    for count in counts:
        parts.append(scratch[at: at + count * n_h].reshape((count, n_h)))
        at += count * n_h
    return parts[0], parts[1], parts[2], parts[3], parts[4], parts[5]


@njit(cache=True, nogil=True, fastmath=FAST)
def ladder_step(new: np.ndarray, state: np.ndarray, full_r: np.ndarray, gain_r: np.ndarray, cost_r: np.ndarray,
                length: int, n_c: int, step_w: int, step_e: int, start_w: int, start_e: int, nsp: bool,
                bounce_out_ok: bool, bounce_in_ok: bool, out_limit: int, join: np.ndarray, jobs: np.ndarray,
                scratch: np.ndarray, f_new: np.ndarray) -> None:
    """One row of the ladder DP: ``state`` before the row -> ``new`` (``-inf`` on entry), for the
    jobs ``(variant, n)`` marked in ``jobs`` (variant 0: no last pass on this row; 1, 2: the last
    pass entering from the west / east; ``n`` passes), so that two threads can share a row (only
    variant 0 writes the states with the last pass not placed). The cost axis is stored by
    parity: ``state[..., q, j]`` is cost ``2 j + q`` (``< n_c``). Every array is handled as rows of
    costs (``[a, b, flag, placed, q]`` flattened) with each row's first finite index, from which
    alone it is read and written: a half of ``-inf`` (a state's reachable costs have one parity)
    and the unreachable low costs cost nothing. ``f_new``: the first finite index of each of
    ``new``'s rows (``n_c``: none), its reachable part without reading it.

    ``full_r[n]``: the run's value with ``n`` passes; ``gain_r[side, n, p]``/``cost_r[side, p]``:
    what a last pass of ``p`` cells from ``side`` adds and costs (with the route home); ``join``:
    the flag table of :func:`.ladder_dp._join_table` (``-1``: not allowed). The DP over the rows in
    reverse order (for the row decomposition) forbids meeting in-edges instead of out-edges: the
    in-degree then has an upper bound too, and the maxima over it are taken over its range."""
    k1 = state.shape[0]
    k = k1 - 1
    n_h = state.shape[5]
    max_visits = full_r.shape[0] - 1
    outs = out_limit + 1
    rows = state.reshape((k1 * k1 * 8, n_h))  # row ((a k1 + b) 2 + flag) 4 + placed 2 + q
    out = new.reshape((k1 * k1 * 8, n_h))
    f_new[:] = n_c
    suf_a, suf_b, span_a, span_b, term_src, suf_by_key = _scratch(scratch, k1, n_h)
    f_state = np.empty(k1 * k1 * 8, np.int64)
    for r in range(k1 * k1 * 8):
        f_state[r] = _first_finite(rows[r, : (n_c - r % 2 + 1) // 2])
    f_suf_a = np.empty((k1 + 2) * k1 * 8, np.int64)
    f_suf_b = np.empty((k1 + 2) * 8, np.int64)
    f_span_a = np.empty(k1 * 8, np.int64)
    f_span_b = np.empty(8, np.int64)
    f_term = np.empty(k1 * k1 * 4, np.int64)
    f_key = np.empty((k1 + 2) * (k1 + 2) * 8, np.int64)
    if jobs[0].any():
        _suffix(rows, f_state, k1, k1 * 8, suf_a, f_suf_a, n_c)
    # the suffix over b of each distinct W-side aggregate (0: a = 0, u: a >= u), built once per
    # (variant, n) (the W-side aggregates of the state itself serve every n of the variant without
    # the last pass)
    have = np.zeros(k1 + 2, np.bool_)
    for tv in range(3):
        for n in range(max_visits + 1 - (1 if tv else 0)):
            w = full_r[n]
            if w == -np.inf or not jobs[tv, n]:
                continue
            t_w = 1 if tv == 1 else 0
            t_e = 1 if tv == 2 else 0
            if tv == 0:
                src, f_src, n_e = rows, f_state, 2
            else:
                side = tv - 1
                alive = False
                for ab in range(k1 * k1 * 2):  # (a k1 + b) 2 + flag, not placed
                    if terminal_convolve(rows[4 * ab: 4 * ab + 2], gain_r[side, n], cost_r[side], length,
                                         f_state[4 * ab: 4 * ab + 2], n_c, term_src[2 * ab: 2 * ab + 2],
                                         f_term[2 * ab: 2 * ab + 2]):
                        alive = True
                if not alive:
                    continue
                src, f_src, n_e = term_src, f_term, 1
                _suffix(src, f_src, k1, k1 * 4, suf_a, f_suf_a, n_c)  # (after every tv = 0 one)
            per_b = 2 * n_e * 2  # rows per b: (flag, placed, q)
            per_a = k1 * per_b
            if tv or not have.any():  # a new source: its aggregates are built afresh
                have[:] = False
            for a2 in range(outs):
                u_a, hi_a, zero_a, act0_w = _bounds(a2, n, t_w, start_w, nsp, bounce_out_ok, bounce_in_ok)
                for za in range(2):
                    if za == 0 and not zero_a or za == 1 and u_a > min(k, hi_a):
                        continue
                    agg = 0 if za == 0 else (u_a if hi_a >= k else -1)  # which W-side aggregate
                    if za == 0:
                        upper, f_upper = src[:per_a], f_src[:per_a]
                    elif hi_a >= k:
                        upper, f_upper = suf_a[u_a * per_a: (u_a + 1) * per_a], f_suf_a[u_a * per_a: (u_a + 1) * per_a]
                    else:
                        _span(src, f_src, per_a, u_a, hi_a, span_a, f_span_a, n_c)
                        upper, f_upper = span_a, f_span_a
                    act_w = 1 if (za == 1 or act0_w) else 0
                    if agg < 0:
                        below, f_below = suf_b, f_suf_b
                        _suffix(upper, f_upper, k1, per_b, below, f_below, n_c)
                    else:
                        at = agg * (k1 + 2) * per_b
                        below, f_below = suf_by_key[at:], f_key[at:]
                        if not have[agg]:
                            _suffix(upper, f_upper, k1, per_b, below, f_below, n_c)
                            have[agg] = True
                    for b2 in range(outs):
                        move = n * (length + 1) + a2 * step_w + b2 * step_e
                        if move >= n_c:
                            continue
                        u_b, hi_b, zero_b, act0_e = _bounds(b2, n, t_e, start_e, nsp, bounce_out_ok, bounce_in_ok)
                        for zb in range(2):
                            if zb == 0 and not zero_b or zb == 1 and u_b > min(k, hi_b):
                                continue
                            if zb == 0:  # b = 0
                                block, f_block = upper, f_upper
                            elif hi_b >= k:  # b >= u_b
                                block, f_block = below[u_b * per_b:], f_below[u_b * per_b:]
                            else:
                                _span(upper, f_upper, per_b, u_b, hi_b, span_b, f_span_b, n_c)
                                block, f_block = span_b, f_span_b
                            act_e = 1 if (zb == 1 or act0_e) else 0
                            for g in range(2):
                                key = (za << 7 | zb << 6 | g << 5 | (1 if a2 > 0 else 0) << 4
                                       | (1 if b2 > 0 else 0) << 3 | (1 if n > 0 else 0) << 2 | act_w << 1 | act_e)
                                g2 = join[key]
                                if g2 < 0:
                                    continue
                                for e in range(n_e):
                                    e2 = 1 if tv else e
                                    for q in range(2):
                                        r = (g * n_e + e) * 2 + q
                                        lo = f_block[r]
                                        moved = move + q  # block[r, j] -> new[.., moved % 2, moved // 2 + j]
                                        q2, shift = moved % 2, moved // 2
                                        stop = (n_c - q2 + 1) // 2 - shift
                                        if lo < stop:
                                            o = (((a2 * k1 + b2) * 2 + g2) * 2 + e2) * 2 + q2
                                            _add_max(out[o, shift + lo: shift + stop], block[r, lo: stop], w)
                                            f_new[o] = min(f_new[o], shift + lo)
