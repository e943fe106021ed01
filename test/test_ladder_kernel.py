"""The ladder DP's kernel (planning/ladder_kernel.py), whose cost axis is stored by parity, against
the sums written out on the plain cost axis: the last-pass convolution and a whole row step."""

import itertools

import numpy as np
import pytest

from search_planner.planning import kernels
from search_planner.planning.ladder_dp import JOIN, WEST, LadderDP, full_axis
from search_planner.planning.ladder_kernel import terminal_convolve
from search_planner.planning.maxplus import _first_finite
from test.test_survey_lanes import area, model

NEG = -np.inf


def by_parity(row: np.ndarray) -> np.ndarray:
    """``row[..., c]`` stored as ``[..., c % 2, c // 2]`` (the odd half one shorter for an odd length)."""
    n_c = row.shape[-1]
    out = np.full(row.shape[:-1] + (2, (n_c + 1) // 2), NEG)
    out[..., 0, : (n_c + 1) // 2] = row[..., 0::2]
    out[..., 1, : n_c // 2] = row[..., 1::2]
    return out


def random_costs_axis(rng: np.random.Generator, shape: tuple, n_c: int) -> np.ndarray:
    """Values on ``[..., n_c]`` costs: per block none, one parity (either) or both, with gaps."""
    out = np.full(shape + (n_c,), NEG)
    for index in np.ndindex(*shape):
        kind = int(rng.integers(4))  # dead, even, odd, both
        if kind == 0:
            continue
        first = int(rng.integers(0, n_c))
        step = 1 if kind == 3 else 2
        if kind in (1, 2) and first % 2 != kind - 1:
            first = first + 1 if first + 1 < n_c else first - 1
        cells = out[index][first::step]
        cells[:] = rng.normal(size=cells.shape[0])
        cells[rng.random(cells.shape[0]) < 0.3] = NEG
        cells[0] = 0.5
    return out


def convolved_by_hand(row: np.ndarray, gains: np.ndarray, costs: np.ndarray) -> np.ndarray:
    """``out[c] = max_p row[c - costs[p]] + gains[p]`` term by term."""
    out = np.full(row.shape[0], NEG)
    for c in range(row.shape[0]):
        for p in range(1, gains.shape[0]):
            if 0 <= c - costs[p]:
                out[c] = max(out[c], row[c - costs[p]] + gains[p])
    return out


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("lengths_parity", ["one", "both"])
def test_last_pass_convolution_by_parity(seed, lengths_parity):
    rng = np.random.default_rng(seed)
    n_c, length = int(rng.integers(5, 40)), int(rng.integers(1, 9))  # odd and even cost axes
    row = random_costs_axis(rng, (), n_c)
    gains = np.concatenate([[0.0], rng.normal(size=length)])
    gains[1:][rng.random(length) < 0.2] = NEG
    costs = np.concatenate([[0], 2 * rng.integers(0, 6, size=length) + int(rng.integers(1, 3))])  # one parity
    if lengths_parity == "both":
        costs[1:] = rng.integers(1, 12, size=length)
    halves = by_parity(row)
    lo = np.array([_first_finite(halves[q]) for q in (0, 1)])
    out, first = np.full_like(halves, 7.0), np.full(2, -1)  # out is written from first[q] on only
    alive = terminal_convolve(halves, gains, costs, length, lo, n_c, out, first)
    expected = convolved_by_hand(row, gains, costs)
    limits = [(n_c + 1) // 2, n_c // 2]
    read = np.full_like(halves, NEG)
    for q in (0, 1):
        read[q, first[q]: limits[q]] = out[q, first[q]: limits[q]]
        assert (out[q, : first[q]] == 7.0).all()  # never written
        finite = np.flatnonzero(np.isfinite(expected[q::2]))
        assert first[q] == (finite[0] if finite.size else limits[q])  # exactly the first finite cost
    np.testing.assert_array_equal(full_axis(read, n_c), expected)
    assert (out[1, n_c // 2:] == 7.0).all()  # the odd half's slot past the axis is never written
    assert alive == np.isfinite(expected).any()


def row_by_hand(dp: LadderDP, i: int, state: np.ndarray) -> np.ndarray:
    """The state after row ``i`` on the plain cost axis, every option, predecessor and cost written out
    (the node rule of :meth:`LadderDP._node_ok`, the join table, the row's tables)."""
    t, k1, n_c = dp.t, state.shape[0], state.shape[-1]
    new = np.full(state.shape, NEG)
    last = i == dp.n_rows - 1
    step = (0, 0) if last else (int(t.step[i, 0]), int(t.step[i, 1]))
    outs = 1 if last else dp._out_limit(i) + 1
    length = int(t.length[i])
    for n, term in dp._options(i):
        w = t.full[i, n]
        if not np.isfinite(w):
            continue
        for a2, b2, a, b, flag in itertools.product(range(outs), range(outs), range(k1), range(k1), (0, 1)):
            if not (dp._node_ok(i, WEST, a, a2, n, term == 0) and dp._node_ok(i, 1, b, b2, n, term == 1)):
                continue
            act_w, act_e = dp._active(i, WEST, a, a2, n, term == 0), dp._active(i, 1, b, b2, n, term == 1)
            g2 = JOIN.get((int(a > 0), int(b > 0), flag, int(a2 > 0), int(b2 > 0), int(n > 0), int(act_w), int(act_e)))
            if g2 is None:
                continue
            move = n * (length + 1) + a2 * step[0] + b2 * step[1]
            for c in range(move, n_c):
                if term is None:
                    for e in (0, 1):
                        new[a2, b2, g2, e, c] = max(new[a2, b2, g2, e, c], state[a, b, flag, e, c - move] + w)
                    continue
                gains, costs = t.gain[i][term, n], t.term_cost[i][term]
                for p in range(1, length + 1):
                    if c - move - costs[p] >= 0:
                        value = (state[a, b, flag, 0, c - move - costs[p]] + gains[p]) + w
                        new[a2, b2, g2, 1, c] = max(new[a2, b2, g2, 1, c], value)
    return new


# 4 x 6, runs 1..4, 0..3, 2..5, 2..3: unequal sides' steps; a recovery cell makes the last pass cost
# one parity per side, none makes it cost both
ROWS = area([(1, 4), (0, 3), (2, 5), (2, 3)], 6)


@pytest.mark.parametrize("how", ["python", "compiled"])
@pytest.mark.parametrize("end", [None, (3, 1)])
@pytest.mark.parametrize("budget", [18, 19])
def test_a_row_step_by_parity_against_the_sums_written_out(how, end, budget):
    rng = np.random.default_rng(budget + (0 if end is None else 100))
    lanes = model(ROWS, start_row=1, side=WEST, budget=budget, max_visits=2, end=end)
    values = np.cumsum(rng.random((4, 6, 3)) - 0.3, axis=-1)
    dp = LadderDP(lanes, values, 1, WEST, budget)
    k1 = dp.k + 1
    for i in range(dp.n_rows):
        state = random_costs_axis(rng, (k1, k1, 2, 2), budget + 1)
        for threaded in (False, True):  # one call for every variant, or the two threads' split of the row
            dp.threaded = threaded
            with kernels.forced(how):
                stepped = dp.step(i, by_parity(state))
            expected = row_by_hand(dp, i, state)
            np.testing.assert_array_equal(full_axis(stepped, budget + 1), expected)
            assert np.isneginf(stepped[..., 1, (budget + 1) // 2:]).all()
            finite = [np.flatnonzero(np.isfinite(row)) for row in by_parity(expected).reshape(-1, stepped.shape[-1])]
            first = [f[0] if f.size else budget + 1 for f in finite]  # each cost row's first reachable cost
            assert dp._work[3].tolist() == first
        share = dp._helper_jobs(i)  # the helper's output is met over the whole state: last passes only
        assert share.any() and not share[0].any()
