"""95 % intervals (docs/trade-studies.md): closed forms worked out by hand, published Wilson values,
and coverage on synthetic data whose true mean / ratio is known."""

import math

import numpy as np
import pytest

from search_planner.evaluation.intervals import (
    excludes_zero,
    mean_ci,
    normal_quantile,
    paired_difference_ci,
    reduction_ci,
    wilson_ci,
)

Z95 = 1.959963984540054  # standard normal 0.975 quantile (tables)
REPS = 2000  # coverage replications: the binomial sd of a 95 % coverage estimate is 0.0049


def test_normal_quantile_is_the_tabulated_value():
    assert normal_quantile(0.95) == pytest.approx(Z95, abs=1e-12)
    assert normal_quantile(0.90) == pytest.approx(1.6448536269514722, abs=1e-12)
    with pytest.raises(ValueError):
        normal_quantile(1.0)


def test_mean_ci_by_hand():
    # mean 3, s^2 = 10/4 = 2.5, half width = z * sqrt(2.5 / 5) = z * sqrt(0.5)
    low, high = mean_ci(np.array([1.0, 2.0, 3.0, 4.0, 5.0]))
    half = Z95 * math.sqrt(0.5)
    assert (low, high) == pytest.approx((3 - half, 3 + half), abs=1e-12)


def test_one_sample_gives_an_unbounded_interval_that_decides_nothing():
    assert mean_ci(np.array([7.0])) == (-math.inf, math.inf)
    assert reduction_ci(np.array([1.0]), np.array([2.0])) == (-math.inf, math.inf)
    assert paired_difference_ci(np.array([1.0]), np.array([3.0])) == (-math.inf, math.inf)
    assert excludes_zero(mean_ci(np.array([7.0]))) == 0


def test_mean_ci_covers_a_known_mean_95_percent_of_the_time():
    rng = np.random.default_rng(1)
    samples = rng.exponential(2.0, size=(REPS, 400))  # skewed, true mean 2
    covered = [low <= 2.0 <= high for low, high in map(mean_ci, samples)]
    assert 0.93 <= np.mean(covered) <= 0.965


def test_paired_difference_uses_the_pairing():
    rng = np.random.default_rng(2)
    common = rng.normal(0, 10, 1000)  # a large shared term cancels in the paired difference
    a, b = common + rng.normal(0.5, 1, 1000), common + rng.normal(0.0, 1, 1000)
    low, high = paired_difference_ci(a, b)
    d = a - b
    half = Z95 * np.std(d, ddof=1) / math.sqrt(d.size)
    assert (low, high) == pytest.approx((d.mean() - half, d.mean() + half), abs=1e-12)
    assert high - low < 0.3  # unpaired, the width would be ~ 2 * 1.96 * sqrt(200 / 1000) ~ 1.75
    with pytest.raises(ValueError):
        paired_difference_ci(a, b[:-1])


def test_reduction_ci_with_a_constant_baseline_is_the_scaled_mean_interval():
    # b constant: Var(b) = Cov(e, b) = 0, so the delta method is exact: R = 1 - e_bar / b
    e = np.array([0.2, 0.5, 0.9, 0.4, 0.0, 1.3])
    b = np.full(e.size, 2.0)
    m_low, m_high = mean_ci(e)
    assert reduction_ci(e, b) == pytest.approx((1 - m_high / 2.0, 1 - m_low / 2.0), abs=1e-12)


def test_reduction_ci_of_proportional_errors_has_zero_width():
    # e = c * b in every trial: the ratio of means is c whatever the draw, the gradient term vanishes
    b = np.random.default_rng(3).exponential(1.0, 500)
    low, high = reduction_ci(0.3 * b, b)
    assert low == pytest.approx(0.7, abs=1e-9) and high == pytest.approx(0.7, abs=1e-9)


def test_reduction_ci_zero_baseline():
    assert reduction_ci(np.zeros(4), np.zeros(4)) == (0.0, 0.0)


def _paired_sample(rng, n):
    """b ~ Gamma(2, 1) (mean 2); e = 0.4 b + Exp(0.2): mean 1.0, so the true reduction is 0.5."""
    b = rng.gamma(2.0, 1.0, n)
    return 0.4 * b + rng.exponential(0.2, n), b


def test_reduction_ci_covers_the_true_reduction():
    rng = np.random.default_rng(4)
    covered = []
    for _ in range(REPS):
        e, b = _paired_sample(rng, 300)
        low, high = reduction_ci(e, b)
        covered.append(low <= 0.5 <= high)
    assert 0.93 <= np.mean(covered) <= 0.965


def test_reduction_ci_width_agrees_with_a_paired_bootstrap():
    rng = np.random.default_rng(5)
    e, b = _paired_sample(rng, 2000)
    idx = rng.integers(0, e.size, size=(4000, e.size))  # resample trials, keeping pairs together
    boot = 1 - e[idx].mean(axis=1) / b[idx].mean(axis=1)
    low, high = reduction_ci(e, b)
    assert (high - low) / (2 * Z95) == pytest.approx(np.std(boot), rel=0.08)


@pytest.mark.parametrize(("k", "n", "low", "high"), [
    # Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score, no continuity correction)
    (81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718),
])
def test_wilson_matches_published_values(k, n, low, high):
    assert wilson_ci(k, n) == pytest.approx((low, high), abs=6e-5)


def test_wilson_closed_forms_at_the_ends():
    # k = 0: upper = z^2 / (n + z^2); k = n: lower = n / (n + z^2)
    assert wilson_ci(0, 20) == (0.0, pytest.approx(Z95**2 / (20 + Z95**2), abs=1e-12))
    assert wilson_ci(20, 20) == (pytest.approx(20 / (20 + Z95**2), abs=1e-12), 1.0)
    with pytest.raises(ValueError):
        wilson_ci(5, 4)


def test_excludes_zero():
    assert excludes_zero((0.1, 0.3)) == 1
    assert excludes_zero((-0.3, -0.1)) == -1
    assert excludes_zero((-0.1, 0.1)) == 0
