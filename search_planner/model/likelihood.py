"""Sensor likelihoods: the search sensor (paper eq. likelihood_search) and the environment sensor.

The search measurement ``z`` is unbounded. Sums over ``z`` are done exactly through *evidence
classes* ``c = 0..L`` (``z = c``) and ``c = L+1`` (``z > L``): for ``z >= L >= x``,
``P(z|x,w) = (1-F) F^(z-x) (D + F(1-D))^x`` factorises into a function of ``z`` times a function
of ``x``, so every ``z >= L`` gives the same posterior over ``x`` within one environment and the
class ``z > L`` has the closed-form mass ``(D + F(1-D))^x F^(L+1-x)``. ``z = L`` and ``z > L`` are
kept apart because with ``F = 0`` only the latter is impossible evidence.
"""

from __future__ import annotations

from math import comb

import numpy as np

TRUNCATION_TAIL = 1e-12


def search_likelihood(z: np.ndarray | int, detection: np.ndarray, false_alarm: np.ndarray,
                      max_count: int) -> np.ndarray:
    """``P(z | x, w_j)`` (eq. likelihood_search) as ``lik[j, x, ...z]`` for integer ``z >= 0``."""
    z = np.asarray(z, dtype=np.int64)
    d = np.asarray(detection, dtype=float)[:, None, None]
    f = np.asarray(false_alarm, dtype=float)[:, None, None]
    zz = z.reshape(1, 1, -1)
    out = np.zeros((d.shape[0], max_count + 1, zz.shape[-1]))
    # (1-F) F^(z-k) where z >= k, else 0; 0**0 = 1 keeps F = 0 exact.
    false_alarms = [np.where(zz >= k, (1.0 - f) * f ** np.maximum(zz - k, 0), 0.0) for k in range(max_count + 1)]
    for x in range(max_count + 1):
        for k in range(x + 1):
            hit = comb(x, k) * d**k * (1.0 - d) ** (x - k)
            out[:, x : x + 1, :] += hit * false_alarms[k]
    return out.reshape(out.shape[:2] + z.shape)


def search_log_likelihood(z: np.ndarray | int, detection: np.ndarray, false_alarm: np.ndarray,
                          max_count: int) -> np.ndarray:
    """``log P(z | x, w_j)`` (eq. likelihood_search) as ``[j, x, ...z]``: the log of
    :func:`search_likelihood`, with every entry that underflows to 0 there (a large count ``z``:
    ``F^z`` is below the smallest double near ``z = 250`` for ``F = 0.05``) computed in log space
    instead, so only impossible evidence (``F = 0``, ``z > x``) is ``-inf``.

    Such an entry has ``z >= L >= x``, where the sum factorises:
    ``P(z | x, w) = (1-F) F^z ((D + F(1-D)) / F)^x``. Its log is taken as
    ``log(1-F) + z log F + x (log(D + F(1-D)) - log F)``: the large term ``z log F`` is the same
    float for every ``x``, so its rounding cancels in ``P(x | z, w)`` (which does not depend on ``z``
    once ``z >= L``)."""
    z = np.asarray(z, dtype=np.int64)
    lik = search_likelihood(z, detection, false_alarm, max_count)
    with np.errstate(divide="ignore"):
        out = np.log(lik)
    if np.all(lik > 0):
        return out
    d = np.asarray(detection, dtype=float)[:, None, None]
    f = np.asarray(false_alarm, dtype=float)[:, None, None]
    zz = z.reshape(1, 1, -1).astype(float)
    x = np.arange(max_count + 1, dtype=float)[None, :, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        log_f = np.log(f)
        factorised = np.log1p(-f) + zz * log_f + x * (np.log(d + f * (1.0 - d)) - log_f)
    # an entry can only underflow with F > 0 and z >= L (with F = 0 the table is 0 only where z > x)
    underflow = (lik.reshape(factorised.shape) == 0) & (f > 0) & (zz >= max_count)
    flat = np.where(underflow, factorised, out.reshape(factorised.shape))
    return flat.reshape(out.shape)


def tail_mass(z_max: int, detection: np.ndarray, false_alarm: np.ndarray, max_count: int) -> np.ndarray:
    """``P(z > z_max | x, w_j)`` as ``[j, x]``, exact, for ``z_max >= max_count``."""
    if z_max < max_count:
        raise ValueError("tail_mass needs z_max >= max_count")
    d = np.asarray(detection, dtype=float)[:, None]
    f = np.asarray(false_alarm, dtype=float)[:, None]
    x = np.arange(max_count + 1)[None, :]
    return (d + f * (1.0 - d)) ** x * f ** (z_max + 1 - x)


def truncation_point(detection: np.ndarray, false_alarm: np.ndarray, max_count: int,
                     tail: float = TRUNCATION_TAIL) -> int:
    """Smallest ``Z >= L`` whose dropped mass ``P(z > Z | x, w)`` is ``<= tail`` for every ``(x, w)``."""
    z_max = max_count
    while tail_mass(z_max, detection, false_alarm, max_count).max() > tail:
        z_max += 1
    return z_max


def class_likelihood(detection: np.ndarray, false_alarm: np.ndarray, max_count: int) -> np.ndarray:
    """``P(class c | x, w_j)`` as ``[j, x, c]``, classes ``c = 0..L`` (z = c) and ``L+1`` (z > L)."""
    exact = search_likelihood(np.arange(max_count + 1), detection, false_alarm, max_count)
    tail = tail_mass(max_count, detection, false_alarm, max_count)
    return np.concatenate([exact, tail[:, :, None]], axis=2)


def evidence_class(z: np.ndarray | int, max_count: int) -> np.ndarray:
    """Evidence class of a search measurement: ``min(z, L+1)``."""
    return np.minimum(np.asarray(z, dtype=np.int64), max_count + 1)


def environment_sensor_from_accuracy(accuracy: np.ndarray) -> np.ndarray:
    """``a[i][j] = P(Y = w_i | E = w_j)`` from its diagonal, the rest of each column split equally."""
    acc = np.asarray(accuracy, dtype=float)
    m = acc.size
    if m == 1:
        return np.ones((1, 1))
    a = np.tile((1.0 - acc) / (m - 1), (m, 1))
    np.fill_diagonal(a, acc)
    return a
