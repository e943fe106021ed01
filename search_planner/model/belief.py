"""The per-cell belief a belief server keeps (docs/ros.md), pure numpy: validated detections in,
``P(E | y^k)`` and ``P(x | z^k, y^k)`` out, each detection applied at most once, persistence to a
versioned, fingerprinted state file (docs/reliability.md).

The state is the per-cell log-likelihood of every applied detection (:class:`CellEvidence`), so
the belief does not depend on the order detections arrive in, plus the identities of the detections
applied last (:class:`DetectionWindow`), so a resent detection is recognised, also after a restart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from search_planner.io.belief_file import StateFileError, read_state, write_state
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.detection_window import DEFAULT_CAPACITY, DUPLICATE, NEW, DetectionWindow, identity
from search_planner.model.fingerprint import model_fingerprint
from search_planner.model.likelihood import search_log_likelihood
from search_planner.model.posterior import environment_posterior
from search_planner.model.scenario import Scenario

SEARCH, ENVIRONMENT = "search", "environment"
# above: no sonar count of one visit; beyond it the log-likelihoods of a cell (sums of terms of
# order z log F) would lose the precision that tells the object counts apart (docs/model.md)
MAX_SEARCH_COUNT = 10**6


class DetectionError(ValueError):
    """A detection that must be dropped; the message says why."""


def locate_detection(scenario: Scenario, frame_id: str, x: float, y: float, z: float) -> tuple[int, float]:
    """(flat cell index, value) of a detection at ``(x, y)`` in ``frame_id`` (docs/ros.md), or
    :class:`DetectionError` if it is in another frame, non-finite or outside the grid (outside lane
    cells included). The value itself is checked by :meth:`BeliefState.check`."""
    if frame_id != scenario.frame_id:
        raise DetectionError(f"frame {frame_id!r} is not the grid's frame {scenario.frame_id!r}")
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise DetectionError(f"non-finite point ({x}, {y}, {z})")
    try:
        row, col = scenario.cell_of(x, y)
    except OverflowError:  # finite, but so far out that the cell index is not
        raise DetectionError(f"({x}, {y}) is outside the grid") from None
    if not scenario.contains(row, col):
        raise DetectionError(f"({x:.3f}, {y:.3f}) is outside the grid (cell row {row}, col {col})")
    if scenario.lanes is not None and not scenario.lanes.survey[row, col]:
        raise DetectionError(f"({x:.3f}, {y:.3f}) is outside the survey area (cell row {row}, col {col} is not "
                             "a survey cell: it is never measured)")
    return row * scenario.cols + col, z


@dataclass
class BeliefCounters:
    """Every detection received is counted once: ``applied + dropped + duplicates``; ``stale`` (a
    part of ``duplicates``) are those refused as older than the identity window's horizon."""

    applied: int = 0
    dropped: int = 0
    duplicates: int = 0
    stale: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class BeliefState:
    """Beliefs of every cell of one scenario, updated one detection at a time."""

    def __init__(self, scenario: Scenario, window: int = DEFAULT_CAPACITY) -> None:
        self.scenario = scenario
        self.fingerprint = model_fingerprint(scenario)
        self.evidence = CellEvidence.empty(scenario)
        self.counters = BeliefCounters()
        self.window = DetectionWindow(window)
        self._log_lik_z: dict[int, np.ndarray] = {}  # z -> log P(z | x, w) [m, X], computed once
        with np.errstate(divide="ignore"):
            self._log_lik_y = np.log(scenario.env_sensor)  # [y, w]

    def _search_log_likelihood(self, z: int) -> np.ndarray:
        table = self._log_lik_z.get(z)
        if table is None:
            s = self.scenario
            table = search_log_likelihood(z, s.detection, s.false_alarm, s.max_count)
            if len(self._log_lik_z) < 4096:
                self._log_lik_z[z] = table
        return table

    # ------------------------------------------------------------------ updates

    def check(self, kind: str, cell: int, value: float) -> int:
        """The integer measurement of a detection at flat ``cell``, or :class:`DetectionError`."""
        s = self.scenario
        if not 0 <= cell < s.n_cells:
            raise DetectionError(f"cell {cell} outside the grid (0..{s.n_cells - 1})")
        if not math.isfinite(value):
            raise DetectionError(f"value {value} is not finite")
        if value != round(value):
            raise DetectionError(f"value {value} is not an integer")
        v = int(round(value))
        if kind == SEARCH:
            if v < 0:
                raise DetectionError(f"search count {v} is negative")
            if v > MAX_SEARCH_COUNT:
                raise DetectionError(f"search count {value:g} is out of range (> {MAX_SEARCH_COUNT:,})")
        elif kind == ENVIRONMENT:
            if not 0 <= v < s.n_env:
                raise DetectionError(f"environment index {v} outside 0..{s.n_env - 1}")
            if s.env_sensor[v] @ self.cell_environment(cell) <= 0.0:
                raise DetectionError(f"environment {v} is impossible under cell {cell}'s belief")
        else:
            raise DetectionError(f"unknown detection kind {kind!r}")
        return v

    def receive(self, kind: str, stamp_ns: int, frame_id: str, x: float, y: float, z: float) -> str:
        """Apply a detection exactly once (docs/reliability.md "Exactly once"). It is validated first:
        an invalid one is counted as dropped and raises :class:`DetectionError`, whatever its stamp.
        A valid one is ``"new"`` if it was applied, ``"duplicate"`` or ``"stale"`` if its identity
        (kind, stamp, frame, position, value) says it was applied before (counted, not applied)."""
        try:
            cell, value = locate_detection(self.scenario, frame_id, x, y, z)
            v = self.check(kind, cell, value)
        except DetectionError:
            self.counters.dropped += 1
            raise
        key = identity(kind, stamp_ns, frame_id, x, y, z)
        verdict = self.window.classify(kind, stamp_ns, key)
        if verdict != NEW:
            self.counters.duplicates += 1
            self.counters.stale += verdict != DUPLICATE
            return verdict
        self._add(kind, cell, v)
        self.window.record(kind, stamp_ns, key)
        return verdict

    def apply(self, kind: str, cell: int, value: float) -> None:
        """Apply one detection, or count it as dropped and raise :class:`DetectionError`."""
        try:
            v = self.check(kind, cell, value)
        except DetectionError:
            self.counters.dropped += 1
            raise
        self._add(kind, cell, v)

    def _add(self, kind: str, cell: int, v: int) -> None:
        """Add a checked measurement ``v`` at ``cell`` (eqs. ``updated_search`` / ``updated_environment``)."""
        if kind == SEARCH:
            self.evidence.log_lik_z[cell] += self._search_log_likelihood(v)
            self.evidence.search_visits[cell] += 1
        else:
            self.evidence.log_lik_y[cell] += self._log_lik_y[v]
            self.evidence.environment_visits[cell] += 1
        self.counters.applied += 1

    def reset(self) -> None:
        """Back to the prior: no evidence, no counts, no remembered identities."""
        self.evidence = CellEvidence.empty(self.scenario)
        self.counters = BeliefCounters()
        self.window = DetectionWindow(self.window.capacity)

    # ------------------------------------------------------------------ views

    def environment(self) -> np.ndarray:
        """``P(E | y^k)`` ``[K, m]``."""
        return self.evidence.environment_belief(self.scenario)

    def cell_environment(self, cell: int) -> np.ndarray:
        """``P(E | y^k)`` of one cell ``[m]``."""
        return environment_posterior(self.evidence.log_lik_y[cell], self.scenario.env_prior[cell])[0]

    def objects(self) -> np.ndarray:
        """``P(x | z^k, y^k)`` ``[K, L+1]`` with the impossible-evidence rule."""
        return self.evidence.object_belief(self.scenario)

    def beliefs(self) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`environment` and :meth:`objects` together (one posterior computation)."""
        return self.evidence.beliefs(self.scenario)

    def object_certainty(self) -> np.ndarray:
        """``max_x P(x | z^k, y^k)`` ``[K]``."""
        return self.objects().max(axis=-1)

    # ------------------------------------------------------------------ persistence

    def to_arrays(self) -> dict[str, np.ndarray]:
        """A snapshot of everything the state holds as named arrays (copies): every field of the
        evidence, the counters and the identity window."""
        out = {f"evidence.{f.name}": np.array(getattr(self.evidence, f.name)) for f in fields(self.evidence)}
        out.update({f"counter.{k}": np.array(v, dtype=np.int64) for k, v in self.counters.as_dict().items()})
        out.update(self.window.to_arrays())
        return out

    def save(self, path: str | Path) -> None:
        """Write the state file atomically and durably (docs/reliability.md "State file")."""
        write_state(path, self.fingerprint, self.to_arrays())

    def load(self, path: str | Path) -> None:
        """Restore a state written by :meth:`save` for this scenario's model, or raise
        :class:`StateFileError` (the state is then unchanged)."""
        arrays = read_state(path, self.fingerprint)
        empty = CellEvidence.empty(self.scenario)
        try:
            evidence = {}
            for f in fields(empty):
                stored, expected = arrays[f"evidence.{f.name}"], getattr(empty, f.name)
                if stored.shape != expected.shape or stored.dtype != expected.dtype:
                    raise ValueError(f"evidence {f.name} is {stored.dtype}{list(stored.shape)}, the scenario "
                                     f"needs {expected.dtype}{list(expected.shape)}")
                if stored.dtype.kind == "f" and np.isnan(stored).any():
                    raise ValueError(f"evidence {f.name} holds NaN")
                evidence[f.name] = stored.copy()
            counters = BeliefCounters(**{f.name: int(arrays[f"counter.{f.name}"]) for f in fields(BeliefCounters)})
            window = DetectionWindow.from_arrays(arrays, self.window.capacity)
        except (KeyError, ValueError, TypeError) as exc:
            raise StateFileError(f"state file {path}: inconsistent contents ({type(exc).__name__}: {exc})") from exc
        self.evidence, self.counters, self.window = CellEvidence(**evidence), counters, window
