"""A cache of per-state table rows: the conditioned values of an evidence state, computed once.

docs/replanning.md §Values: a cell's conditioned table row is a pure function of its evidence
state (its ``log P(Z|x,w)``, ``log P(Y|w)`` and prior, as bytes), and the rows are computed state
by state, so a row met again (the next re-plan, the next Monte Carlo trial) is the row.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence

import numpy as np


class StateTables:
    """Rows of named per-state tables, by evidence state. When a call would take it past
    ``capacity`` states everything is dropped first (so it holds at most ``capacity`` states, or
    one call's). Safe to share between threads (planner nodes of one process share it)."""

    def __init__(self, capacity: int = 100_000) -> None:
        self.capacity = capacity
        self._ids: dict[bytes, int] = {}
        self._values: dict[tuple, np.ndarray] = {}  # name -> [states, ...]
        self._known: dict[tuple, np.ndarray] = {}  # name -> [states] bool
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._ids)

    def clear(self) -> None:
        with self._lock:
            self._clear()

    def _clear(self) -> None:
        self._ids.clear()
        self._values.clear()
        self._known.clear()

    def rows(self, name: tuple, keys: Sequence[bytes], compute: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """Table ``name``'s rows ``[len(keys), ...]`` of the states ``keys`` (distinct);
        ``compute(positions)`` gives the rows of ``keys[positions]``, called only for states whose
        row of ``name`` is not known yet."""
        with self._lock:
            return self._rows(name, keys, compute)

    def _rows(self, name: tuple, keys: Sequence[bytes], compute: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        if len(self._ids) + len(keys) > self.capacity:
            self._clear()
        ids = np.fromiter((self._ids.setdefault(k, len(self._ids)) for k in keys), dtype=np.int64, count=len(keys))
        known = self._known.get(name)
        missing = np.arange(len(keys)) if known is None else np.flatnonzero(~self._grown(name, known)[ids])
        if missing.size:
            computed = np.asarray(compute(missing))
            if known is None:
                self._values[name] = np.empty((max(64, 2 * len(self._ids)), *computed.shape[1:]))
                self._known[name] = np.zeros(self._values[name].shape[0], dtype=bool)
            self._grown(name, self._known[name])
            self._values[name][ids[missing]] = computed
            self._known[name][ids[missing]] = True
        return self._values[name][ids]

    def _grown(self, name: tuple, known: np.ndarray) -> np.ndarray:
        """Table ``name``'s ``known`` mask, its arrays grown to hold every state id first."""
        size = known.shape[0]
        if size >= len(self._ids):
            return known
        size = max(2 * size, len(self._ids))
        values = self._values[name]
        grown = np.empty((size, *values.shape[1:]))
        grown[: values.shape[0]] = values
        self._values[name] = grown
        mask = np.zeros(size, dtype=bool)
        mask[: known.shape[0]] = known
        self._known[name] = mask
        return mask
