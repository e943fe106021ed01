"""Confidence intervals for the Monte Carlo study (docs/trade-studies.md "Confidence intervals").

Means and paired differences of means use the normal (central-limit) interval; the error
reduction ``1 - mean(err) / mean(err_baseline)``, a ratio of two means of paired samples, uses
the delta method with the sample covariance of the pair; a share of layouts uses the Wilson score
interval. All are deterministic: the same samples give the same interval. One sample says nothing
about its spread: its interval is unbounded, ``(-inf, inf)``, so it never decides a comparison
(the command line asks for at least two trials).
"""

from __future__ import annotations

from statistics import NormalDist

import numpy as np

LEVEL = 0.95


def normal_quantile(level: float = LEVEL) -> float:
    """``z`` with ``P(|N(0, 1)| <= z) = level`` (1.95996... for 95 %)."""
    if not 0.0 < level < 1.0:
        raise ValueError(f"level = {level}: must be in (0, 1)")
    return NormalDist().inv_cdf(0.5 + level / 2.0)


def mean_ci(samples: np.ndarray, level: float = LEVEL) -> tuple[float, float]:
    """Normal interval ``mean ± z·s/√n`` for the mean of ``samples`` (``s`` with ``n − 1``)."""
    x = np.asarray(samples, dtype=float)
    if x.size == 0:
        raise ValueError("mean_ci: no samples")
    if x.size == 1:
        return -np.inf, np.inf
    mean = float(np.mean(x))
    half = normal_quantile(level) * float(np.std(x, ddof=1)) / np.sqrt(x.size)
    return mean - half, mean + half


def paired_difference_ci(a: np.ndarray, b: np.ndarray, level: float = LEVEL) -> tuple[float, float]:
    """Interval for ``mean(a) − mean(b)`` where ``a[t]`` and ``b[t]`` come from the same trial ``t``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples of different shapes {a.shape} and {b.shape}")
    return mean_ci(a - b, level)


def reduction_ci(err: np.ndarray, baseline: np.ndarray, level: float = LEVEL) -> tuple[float, float]:
    """Delta-method interval for ``R = 1 − mean(err) / mean(baseline)`` over paired trials.

    With ``r = ē / b̄`` the gradient of ``r`` in ``(ē, b̄)`` is ``(1/b̄, −ē/b̄²)``, so
    ``Var(r) ≈ [Var(e) − 2r·Cov(e, b) + r²·Var(b)] / (n·b̄²)``: the pairing (common random
    numbers) enters through ``Cov(e, b)``. A zero baseline mean gives ``[0, 0]`` (no reduction
    is defined; the summary reports 0).
    """
    e, b = np.asarray(err, dtype=float), np.asarray(baseline, dtype=float)
    if e.shape != b.shape or e.size == 0:
        raise ValueError(f"reduction_ci: paired samples of shapes {e.shape} and {b.shape}")
    e_bar, b_bar = float(np.mean(e)), float(np.mean(b))
    if b_bar <= 0:
        return 0.0, 0.0
    ratio = e_bar / b_bar
    if e.size == 1:
        return -np.inf, np.inf
    cov = np.cov(e, b, ddof=1)
    variance = (cov[0, 0] - 2.0 * ratio * cov[0, 1] + ratio**2 * cov[1, 1]) / (e.size * b_bar**2)
    half = normal_quantile(level) * float(np.sqrt(max(variance, 0.0)))
    return 1.0 - ratio - half, 1.0 - ratio + half


def wilson_ci(successes: int, n: int, level: float = LEVEL) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion ``successes / n``."""
    if n <= 0 or not 0 <= successes <= n:
        raise ValueError(f"wilson_ci: successes = {successes}, n = {n}")
    z = normal_quantile(level)
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    low = 0.0 if successes == 0 else max(0.0, float(centre - half))
    high = 1.0 if successes == n else min(1.0, float(centre + half))
    return low, high


def excludes_zero(interval: tuple[float, float]) -> int:
    """+1 if the interval lies above 0, −1 if below, 0 if it contains 0."""
    low, high = interval
    return 1 if low > 0 else (-1 if high < 0 else 0)
