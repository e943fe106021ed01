"""Independent, deliberately naive reference implementations for the tests.

Plain loops over explicitly enumerated measurement sequences, written straight from the paper's
equations without the package's evidence classes, multisets or vectorisation.
"""

from __future__ import annotations

import itertools
import math


def lik(z: int, x: int, d: float, f: float) -> float:
    """Paper eq. likelihood_search, term by term."""
    return sum(math.comb(x, k) * d**k * (1 - d) ** (x - k) * (1 - f) * f ** (z - k) for k in range(min(x, z) + 1))


def z_range(f: float, max_count: int, tail: float = 1e-15) -> range:
    """Enough z values that the dropped mass is below ``tail`` (geometric false alarms)."""
    if f == 0:
        return range(max_count + 1)
    n = max_count + int(math.ceil(math.log(tail) / math.log(f))) + 1
    return range(n + 1)


def v_k(d: float, f: float, prior: list[float], k: int, zmax: int | None = None) -> float:
    """V_k(w) = sum over z-sequences of max_x prod_t P(z_t|x) P(x)."""
    zs = range(zmax + 1) if zmax is not None else z_range(f, len(prior) - 1)
    total = 0.0
    for seq in itertools.product(zs, repeat=k):
        total += max(prior[x] * math.prod(lik(z, x, d, f) for z in seq) for x in range(len(prior)))
    return total


def bayes_estimate(q: list[float], values: list[float], over: float, under: float) -> int:
    """Brute force: the candidate minimising expected linear loss (lowest index in value order on ties)."""
    order = sorted(range(len(q)), key=lambda j: (values[j], j))

    def risk(est: int) -> float:
        return sum(qj * (over * (values[est] - values[j]) if values[est] > values[j]
                         else under * (values[j] - values[est])) for j, qj in enumerate(q))

    return min(order, key=risk)


def expected_loss(q: list[float], values: list[float], est: int, over: float, under: float) -> float:
    return sum(qj * (over * (values[est] - values[j]) if values[est] > values[j] else under * (values[j] - values[est]))
               for j, qj in enumerate(q))


def accuracy_given(prior: list[float], env_weights: list[float], d: list[float], f: list[float],
                   past_z: list[int], k: int, tail: float = 1e-13) -> float:
    """A(k | Z, Y) = sum_j P(w_j | Y) V_k(w_j | Z), V_k(w | Z) = sum over z-sequences of
    max_x P(z^k | x, w) P(x | Z, w), with P(x | Z, w) ∝ P(x) prod_{z in Z} P(z | x, w)
    (docs/replanning.md "The tables"); ``env_weights`` = P(w_j | Y), already normalised."""
    total = 0.0
    for weight, dj, fj in zip(env_weights, d, f, strict=True):
        zs = z_range(fj, len(prior) - 1, tail)
        table = [[lik(z, x, dj, fj) for x in range(len(prior))] for z in zs]
        post = [prior[x] * math.prod(lik(z, x, dj, fj) for z in past_z) for x in range(len(prior))]
        post = [p / sum(post) for p in post]
        v = 0.0
        for seq in itertools.product(zs, repeat=k):
            v += max(post[x] * math.prod(table[z][x] for z in seq) for x in range(len(prior)))
        total += weight * v
    return total
