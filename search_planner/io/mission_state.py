"""The state file of a mission in flight (docs/state-file.md): where the vehicle is, the moves it
has made and everything measured so far. Read with :func:`load_mission_state`, checked against a
scenario and a vehicle with :meth:`MissionStateFile.resolve`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, StrictInt, ValidationError, model_validator

from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import Scenario
from search_planner.planning.lanes import EAST, SIDE_INDEX, WEST, LaneState


class StateError(ValueError):
    """A state file that cannot describe the mission; the message names the key and value."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Position(_Strict):
    """An in-grid cell ``{row, col, heading}`` or an outside cell ``{row, side}``."""

    row: StrictInt
    col: StrictInt | None = None
    heading: Literal["east", "west"] | None = None
    side: Literal["east", "west"] | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> Position:
        if self.side is not None and (self.col is not None or self.heading is not None):
            raise ValueError("give {row, col, heading} (in-grid) or {row, side} (outside cell), not both")
        if self.side is None and (self.col is None or self.heading is None):
            raise ValueError("an in-grid position needs col and heading; an outside cell needs side")
        return self


class Detection(_Strict):
    """One measurement: ``value`` = the ``z`` count (search) or the 0-based environment index."""

    row: StrictInt
    col: StrictInt
    sensor: Literal["search", "environment"]
    # z: 0..10^6 as belief_server accepts (docs/model.md "Large counts"); an index: checked against m
    value: StrictInt = Field(ge=0, le=10**6)


class MissionStateFile(_Strict):
    """The file as written (docs/state-file.md)."""

    used: StrictInt = Field(ge=0)
    position: Position
    last_pass_row: StrictInt | None = None
    detections: list[Detection] = []

    def resolve(self, scenario: Scenario, vehicle: str) -> MissionState:
        """Check the state against ``scenario`` and ``vehicle``'s mission; the state and evidence."""
        mission = scenario.mission(vehicle)
        if self.used > mission.budget:
            raise StateError(f"used = {self.used}: over the {vehicle} mission's budget {mission.budget}")
        pos = self.position
        if not 0 <= pos.row < scenario.rows:
            raise StateError(f"position.row = {pos.row}: off the grid (rows 0..{scenario.rows - 1})")
        if pos.col is not None and not 0 <= pos.col < scenario.cols:
            raise StateError(f"position.col = {pos.col}: off the grid (cols 0..{scenario.cols - 1}; "
                             f"an outside cell is {{row, side}})")
        if pos.side is not None and self.last_pass_row is not None and not 0 <= self.last_pass_row < scenario.rows:
            raise StateError(f"last_pass_row = {self.last_pass_row}: off the grid (rows 0..{scenario.rows - 1})")
        evidence = CellEvidence.empty(scenario)
        for index, d in enumerate(self.detections):
            key = f"detections[{index}]"
            if not (0 <= d.row < scenario.rows and 0 <= d.col < scenario.cols):
                raise StateError(f"{key}: cell ({d.row}, {d.col}) is off the {scenario.rows}x{scenario.cols} grid")
            if not scenario.geometry.survey[d.row, d.col]:
                raise StateError(f"{key}: cell ({d.row}, {d.col}) is not a survey cell (docs/survey-areas.md): "
                                 "it is never measured")
            if d.sensor == "search" and d.value < 0:
                raise StateError(f"{key}.value = {d.value}: a search count z must be >= 0")
            if d.sensor == "environment" and not 0 <= d.value < scenario.n_env:
                raise StateError(f"{key}.value = {d.value}: an environment index must be in 0..{scenario.n_env - 1}")
            cell = np.array([d.row * scenario.cols + d.col])
            if d.sensor == "search":
                evidence.add_search(scenario, cell, np.array([d.value]))
            else:
                evidence.add_environment(scenario, cell, np.array([d.value]))
        counts = evidence.environment_visits if vehicle == "characterization" else evidence.search_visits
        visits = counts.reshape(scenario.rows, scenario.cols)
        if visits.max(initial=0) > mission.max_visits:
            r, c = np.unravel_index(int(np.argmax(visits)), visits.shape)
            kind = "environment" if vehicle == "characterization" else "search"
            raise StateError(f"detections: cell ({r}, {c}) has {visits[r, c]} {kind} measurements, over the "
                             f"{vehicle} mission's max_visits = {mission.max_visits}")
        if pos.side is None:
            state = LaneState(self.used, pos.row, pos.col, EAST if pos.heading == "east" else WEST, None, visits)
        else:
            state = LaneState(self.used, pos.row, None, SIDE_INDEX[pos.side], self.last_pass_row, visits)
        return MissionState(state, evidence)


@dataclass(frozen=True)
class MissionState:
    """A resolved state file: the vehicle's state (with its past visits) and the evidence."""

    state: LaneState
    evidence: CellEvidence


def _location(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "state"


def parse_mission_state(data: Any) -> MissionStateFile:
    """Validate a parsed YAML document; :class:`StateError` names the first bad key."""
    if not isinstance(data, dict):
        raise StateError(f"state: expected a mapping, got {type(data).__name__}")
    try:
        return MissionStateFile.model_validate(data)
    except ValidationError as exc:
        error = exc.errors()[0]
        loc = error["loc"]
        value = error.get("input")
        shown = "" if error["type"] == "missing" else f" = {value!r}"
        reason = {"greater_than_equal": f"must be >= {error.get('ctx', {}).get('ge')}",
                  "less_than_equal": f"must be <= {error.get('ctx', {}).get('le')}"}.get(error["type"], error["msg"])
        raise StateError(f"{_location(loc)}{shown}: {reason}") from None


def load_mission_state(path: str | Path) -> MissionStateFile:
    """Read and validate a state file."""
    try:
        text = Path(path).read_text()
    except UnicodeDecodeError as exc:
        raise StateError(f"state file {path}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
                         f"{exc.start})") from None
    except OSError as exc:
        raise StateError(f"state file {path}: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise StateError(f"state file {path}: not valid YAML ({exc.__class__.__name__})") from None
    return parse_mission_state(data)
