"""The ladder DP's last-pass convolution (planning/ladder_kernel.py) against the sums written out."""

import numpy as np
import pytest

from search_planner.planning.ladder_kernel import _first_finite, _halve, terminal_convolve


def by_hand(row: np.ndarray, gains: np.ndarray, costs: np.ndarray) -> np.ndarray:
    """``out[c] = max_p row[c - costs[p]] + gains[p]`` term by term."""
    out = np.full(row.shape[0], -np.inf)
    for c in range(row.shape[0]):
        for p in range(1, gains.shape[0]):
            if 0 <= c - costs[p]:
                out[c] = max(out[c], row[c - costs[p]] + gains[p])
    return out


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("mixed", [False, True])
def test_last_pass_convolution_on_one_parity_and_on_both(seed, mixed):
    rng = np.random.default_rng(seed)
    n_c, length = int(rng.integers(5, 40)), int(rng.integers(1, 9))
    row = np.full(n_c, -np.inf)
    first = int(rng.integers(0, n_c))
    row[first::2] = rng.normal(size=row[first::2].shape[0])  # one parity, as a state's costs
    row[first::2][rng.random(row[first::2].shape[0]) < 0.3] = -np.inf
    row[first] = 0.5
    gains = np.concatenate([[0.0], rng.normal(size=length)])
    gains[1:][rng.random(length) < 0.2] = -np.inf
    costs = np.concatenate([[0], 2 * rng.integers(0, 6, size=length) + int(rng.integers(1, 3))])  # one parity
    if mixed:
        costs[1:] = rng.integers(1, 12, size=length)
    lo = _first_finite(row)
    half = np.empty(n_c // 2 + 1)
    halved = _halve(row, lo, half)
    assert halved
    expected = by_hand(row, gains, costs)
    out = np.empty(n_c)
    alive = terminal_convolve(row, gains, costs, length, lo, half, halved, np.empty(n_c // 2 + 1), out)
    np.testing.assert_array_equal(out, expected)
    assert alive == any(costs[p] + lo < n_c and np.isfinite(gains[p]) for p in range(1, length + 1))


def test_a_row_of_both_parities_is_not_halved():
    row = np.array([-np.inf, 1.0, 2.0, -np.inf, 0.0])
    assert not _halve(row, 1, np.empty(3))
    assert _halve(np.array([-np.inf, 1.0, -np.inf, 3.0, -np.inf]), 1, half := np.empty(3))
    assert list(half[:2]) == [1.0, 3.0]
