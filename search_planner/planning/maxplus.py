"""(max, +) kernels of the lane optimiser, compiled with numba (cached on disk after the first run).

The partial pass that ends a plan adds ``gain(p)`` for ``p`` cells at a cost of ``p`` moves, so the
optimiser needs ``out[c] = max_p src[c - p] + gain(p)`` over a budget axis: a (max, +) convolution
of length ``cols`` (docs/scaling.md, "Complexity"). One fused loop per slice keeps the row in cache.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, fastmath={"nnan"})
def partial_convolution(src: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """``out[l, a, b, c] = max_{p=1..P} src[l, a, b, c - p] + gain[l, a, p - 1]`` (``-inf`` if none).

    ``src`` is ``[L, A, B, C]``, ``gain`` ``[L, A, P]``; ``c - p < 0`` contributes nothing.
    """
    n_l, n_a, n_b, n_c = src.shape
    n_p = gain.shape[2]
    out = np.full(src.shape, -np.inf)
    for i in range(n_l):
        for a in range(n_a):
            for b in range(n_b):
                row = src[i, a, b]
                dst = out[i, a, b]
                for p in range(1, min(n_p, n_c - 1) + 1):
                    g = gain[i, a, p - 1]
                    for c in range(p, n_c):
                        dst[c] = max(dst[c], row[c - p] + g)
    return out
