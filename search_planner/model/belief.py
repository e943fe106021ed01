"""The per-cell belief a belief server keeps (docs/ros.md), pure numpy: validated detections in,
``P(E | y^k)`` and ``P(x | z^k, y^k)`` out, atomic persistence to a file.

The state is the per-cell log-likelihood of every applied detection (:class:`CellEvidence`), so
the belief does not depend on the order detections arrive in and a restart from the state file
loses nothing.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.likelihood import search_likelihood
from search_planner.model.posterior import environment_posterior
from search_planner.model.scenario import Scenario

SEARCH, ENVIRONMENT = "search", "environment"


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
    row, col = scenario.cell_of(x, y)
    if not scenario.contains(row, col):
        raise DetectionError(f"({x:.3f}, {y:.3f}) is outside the grid (cell row {row}, col {col})")
    return row * scenario.cols + col, z


@dataclass
class BeliefCounters:
    applied: int = 0
    dropped: int = 0


class BeliefState:
    """Beliefs of every cell of one scenario, updated one detection at a time."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.evidence = CellEvidence.empty(scenario)
        self.counters = BeliefCounters()
        self._log_lik_z: dict[int, np.ndarray] = {}  # z -> log P(z | x, w) [m, X], computed once
        with np.errstate(divide="ignore"):
            self._log_lik_y = np.log(scenario.env_sensor)  # [y, w]

    def _search_log_likelihood(self, z: int) -> np.ndarray:
        table = self._log_lik_z.get(z)
        if table is None:
            s = self.scenario
            with np.errstate(divide="ignore"):
                table = np.log(search_likelihood(z, s.detection, s.false_alarm, s.max_count))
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
        elif kind == ENVIRONMENT:
            if not 0 <= v < s.n_env:
                raise DetectionError(f"environment index {v} outside 0..{s.n_env - 1}")
            if s.env_sensor[v] @ self.cell_environment(cell) <= 0.0:
                raise DetectionError(f"environment {v} is impossible under cell {cell}'s belief")
        else:
            raise DetectionError(f"unknown detection kind {kind!r}")
        return v

    def apply_located(self, kind: str, frame_id: str, x: float, y: float, z: float) -> None:
        """Locate and apply a detection; a drop is counted and raises :class:`DetectionError`."""
        try:
            cell, value = locate_detection(self.scenario, frame_id, x, y, z)
        except DetectionError:
            self.counters.dropped += 1
            raise
        self.apply(kind, cell, value)

    def apply(self, kind: str, cell: int, value: float) -> None:
        """Apply one detection, or count it as dropped and raise :class:`DetectionError`."""
        try:
            v = self.check(kind, cell, value)
        except DetectionError:
            self.counters.dropped += 1
            raise
        if kind == SEARCH:
            self.evidence.log_lik_z[cell] += self._search_log_likelihood(v)
            self.evidence.search_visits[cell] += 1
        else:
            self.evidence.log_lik_y[cell] += self._log_lik_y[v]
            self.evidence.environment_visits[cell] += 1
        self.counters.applied += 1

    def reset(self) -> None:
        self.evidence = CellEvidence.empty(self.scenario)
        self.counters = BeliefCounters()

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

    def save(self, path: str | Path) -> None:
        """Write the state atomically (temporary file, fsync, rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, log_lik_z=self.evidence.log_lik_z, log_lik_y=self.evidence.log_lik_y,
                         applied=self.counters.applied, dropped=self.counters.dropped,
                         shape=np.array([self.scenario.rows, self.scenario.cols, self.scenario.n_env,
                                         self.scenario.max_count + 1]))
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def load(self, path: str | Path) -> None:
        """Restore a state written by :meth:`save` for the same grid; ``ValueError`` if it does not fit."""
        with np.load(Path(path)) as data:
            expected = [self.scenario.rows, self.scenario.cols, self.scenario.n_env, self.scenario.max_count + 1]
            if data["shape"].tolist() != expected:
                raise ValueError(f"state file {path}: grid {data['shape'].tolist()} does not match the scenario's "
                                 f"{expected}")
            self.evidence = CellEvidence(data["log_lik_z"].copy(), data["log_lik_y"].copy())
            self.counters = BeliefCounters(int(data["applied"]), int(data["dropped"]))
