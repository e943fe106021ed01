"""Enumeration of the evidence from ``k`` visits to a cell.

Posteriors depend only on the multiset of measurements, so ``k`` visits are enumerated as
multisets with their multinomial multiplicities: ``C(n + k - 1, k)`` terms instead of ``n^k``.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations_with_replacement
from math import factorial, prod

import numpy as np


@lru_cache(maxsize=64)
def multisets(n_values: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """All multisets of size ``k`` over ``0..n_values-1``: ``counts[N, n_values]`` and multiplicity ``[N]``."""
    combos = list(combinations_with_replacement(range(n_values), k))
    counts = np.zeros((len(combos), n_values), dtype=np.int64)
    for row, combo in enumerate(combos):
        for value in combo:
            counts[row, value] += 1
    multiplicity = np.array([factorial(k) / prod(factorial(c) for c in row) for row in counts])
    counts.setflags(write=False)
    multiplicity.setflags(write=False)
    return counts, multiplicity


def multiset_likelihood(single: np.ndarray, k: int) -> np.ndarray:
    """``P(multiset | h)`` for ``k`` independent draws from ``single[..., value]`` -> ``[..., N]``."""
    counts, multiplicity = multisets(single.shape[-1], k)
    powers = single[..., None, :] ** counts  # 0**0 == 1
    return multiplicity * np.prod(powers, axis=-1)


def search_evidence(class_lik: np.ndarray, k: int) -> np.ndarray:
    """``P(z^k | x, w_j)`` over the evidence-class multisets of ``k`` visits: ``[m, L+1, N_s]``."""
    return multiset_likelihood(class_lik, k)


def environment_evidence(env_sensor: np.ndarray, k: int) -> np.ndarray:
    """``P(y^k | w_j)`` over the multisets of ``k`` environment measurements: ``[m, N_t]``."""
    return multiset_likelihood(np.asarray(env_sensor).T, k)
