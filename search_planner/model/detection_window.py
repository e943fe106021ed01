"""Exactly-once application of detections: the identities of those already applied
(docs/reliability.md "Exactly once").

A detection's identity is (topic, header stamp, frame, position, value), kept as a 64-bit BLAKE2b
digest. Memory is bounded: per topic the window keeps the ``capacity`` applied identities with the
latest stamps, and the *horizon* = the latest stamp it has evicted. A detection is

- ``DUPLICATE`` if its identity is in the window (it was applied),
- ``STALE`` if it is not, but its stamp is at or before the horizon: it may have been applied and
  forgotten, so it is not applied again (a presumed duplicate),
- ``NEW`` otherwise.

A sender whose stamps increase per topic is therefore never counted twice, however much it resends
and whatever the capacity; only detections arriving more than ``capacity`` newer detections late
are refused as stale.
"""

from __future__ import annotations

import hashlib
import heapq
import struct
from dataclasses import dataclass, field
from itertools import chain

import numpy as np

NEW, DUPLICATE, STALE = "new", "duplicate", "stale"
DEFAULT_CAPACITY = 10_000
_NO_HORIZON = -(2**63)


def identity(topic: str, stamp_ns: int, frame_id: str, x: float, y: float, value: float) -> int:
    """The (signed) 64-bit identity of a detection (stable across processes and restarts; ``-0.0 == 0.0``)."""
    h = hashlib.blake2b(struct.pack("<qddd", stamp_ns, x + 0.0, y + 0.0, value + 0.0), digest_size=8)
    h.update(topic.encode())
    h.update(b"\0")
    h.update(frame_id.encode())
    return int.from_bytes(h.digest(), "little", signed=True)


@dataclass
class _TopicWindow:
    stamps: dict[int, int] = field(default_factory=dict)  # identity -> stamp
    heap: list[tuple[int, int]] = field(default_factory=list)  # (stamp, identity), oldest first
    horizon: int = _NO_HORIZON


class DetectionWindow:
    """The applied identities of the last ``capacity`` detections (by stamp) of each topic."""

    def __init__(self, capacity: int = DEFAULT_CAPACITY) -> None:
        if capacity < 1:
            raise ValueError(f"dedup window capacity {capacity} must be >= 1")
        self.capacity = capacity
        self._topics: dict[str, _TopicWindow] = {}

    def classify(self, topic: str, stamp_ns: int, key: int) -> str:
        """:data:`NEW`, :data:`DUPLICATE` or :data:`STALE` (see the module's docstring)."""
        window = self._topics.get(topic)
        if window is None:
            return NEW
        if key in window.stamps:
            return DUPLICATE
        return STALE if stamp_ns <= window.horizon else NEW

    def record(self, topic: str, stamp_ns: int, key: int) -> None:
        """Remember an applied detection, evicting the oldest beyond ``capacity``."""
        window = self._topics.setdefault(topic, _TopicWindow())
        window.stamps[key] = stamp_ns
        heapq.heappush(window.heap, (stamp_ns, key))
        while len(window.heap) > self.capacity:
            old_stamp, old_key = heapq.heappop(window.heap)
            del window.stamps[old_key]
            window.horizon = max(window.horizon, old_stamp)

    def horizon(self, topic: str) -> int | None:
        """The latest evicted stamp of ``topic`` (ns), or None while nothing was evicted."""
        window = self._topics.get(topic)
        return None if window is None or window.horizon == _NO_HORIZON else window.horizon

    def __len__(self) -> int:
        return sum(len(w.heap) for w in self._topics.values())

    # ------------------------------------------------------------------ persistence

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The window as named arrays (for the state file)."""
        out = {"window.capacity": np.array(self.capacity, dtype=np.int64),
               "window.topics": np.array(sorted(self._topics), dtype=str)}
        for i, name in enumerate(sorted(self._topics)):
            w = self._topics[name]
            pairs = np.fromiter(chain.from_iterable(w.heap), dtype=np.int64, count=2 * len(w.heap)).reshape(-1, 2)
            out[f"window.{i}.stamps"], out[f"window.{i}.keys"] = pairs[:, 0].copy(), pairs[:, 1].copy()
            out[f"window.{i}.horizon"] = np.array(w.horizon, dtype=np.int64)
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], capacity: int | None = None) -> DetectionWindow:
        """A window restored from :meth:`to_arrays`; with a smaller ``capacity`` the oldest are
        evicted (raising the horizon), never dropped silently."""
        window = cls(int(arrays["window.capacity"]) if capacity is None else capacity)
        for i, name in enumerate(np.atleast_1d(arrays["window.topics"]).tolist()):
            w = window._topics.setdefault(str(name), _TopicWindow())
            stamps, keys = arrays[f"window.{i}.stamps"], arrays[f"window.{i}.keys"]
            if stamps.shape != keys.shape:
                raise ValueError(f"window of topic {name!r}: {stamps.size} stamps but {keys.size} identities")
            w.heap = list(zip(stamps.tolist(), keys.tolist(), strict=True))
            heapq.heapify(w.heap)
            w.stamps = {k: s for s, k in w.heap}
            w.horizon = int(arrays[f"window.{i}.horizon"])
            while len(w.heap) > window.capacity:
                old_stamp, old_key = heapq.heappop(w.heap)
                del w.stamps[old_key]
                w.horizon = max(w.horizon, old_stamp)
        return window
