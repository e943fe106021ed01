"""A planner node's state file (docs/reliability.md "Planner state files"): the flight it has
published, so that a restarted planner resumes the mission where the vehicle is.

The file is a :mod:`search_planner.io.belief_file` archive (same header, checksum, atomic write)
under its own format name. It holds the vehicle, the mission it was written for, the passes
completed, and up to two flights (the last published path and the one before, which the vehicle
may still be flying): each is the plan (the continuation state it starts from, its passes) and
the latest waypoint the vehicle has reached on it. A path's cells are not stored: they are the
plan's waypoints, so a restored flight is the flight the node had.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from search_planner.io.belief_file import StateFileError, read_state, write_state
from search_planner.model.fingerprint import model_fingerprint
from search_planner.model.scenario import Scenario
from search_planner.planning.base import LanePlan, Pass, PlanError
from search_planner.planning.lanes import LanesModel, LaneState
from search_planner.planning.planner import PlanResult

FORMAT = "search_planner planner state"
VERSION = 1
FLIGHTS = ("flight", "previous")
_NONE = -1  # an absent col or last_pass_row in the stored state numbers


@dataclass(frozen=True)
class SavedFlight:
    """A published plan and the latest waypoint of its path the vehicle has reached."""

    result: PlanResult
    reached: int


@dataclass(frozen=True)
class PlannerState:
    """What a planner needs to resume: its vehicle, the passes completed and its two flights."""

    vehicle: str
    passes: int = 0
    flight: SavedFlight | None = None
    previous: SavedFlight | None = None


def mission_key(scenario: Scenario, vehicle: str) -> str:
    """The mission a state file is written for: the vehicle's mission and the grid's rotation
    (the model itself is the file's fingerprint)."""
    return f"{scenario.mission(vehicle)!r} rotation={scenario.rotation!r}"


def _text(value: str) -> np.ndarray:
    return np.array(value)


def _state_arrays(prefix: str, state: LaneState | None) -> dict[str, np.ndarray]:
    if state is None:
        return {}
    numbers = [state.used, state.row, _NONE if state.col is None else state.col, state.side,
               _NONE if state.last_pass_row is None else state.last_pass_row]
    arrays = {f"{prefix}.start": np.array(numbers, dtype=np.int64)}
    if state.visits is not None:
        arrays[f"{prefix}.start_visits"] = np.asarray(state.visits, dtype=np.int64)
    return arrays


def _flight_arrays(prefix: str, flight: SavedFlight) -> dict[str, np.ndarray]:
    r = flight.result
    passes = np.array([[p.row, p.cells] for p in r.plan.passes], dtype=np.int64).reshape(-1, 2)
    return {f"{prefix}.method": _text(r.method), f"{prefix}.passes": passes,
            f"{prefix}.lead": np.array(r.plan.lead, dtype=np.int64),
            f"{prefix}.objective": np.array(r.objective, dtype=np.float64),
            f"{prefix}.optimal": np.array(r.optimal), f"{prefix}.reached": np.array(flight.reached, dtype=np.int64),
            **_state_arrays(prefix, r.lanes.state)}


def state_arrays(state: PlannerState, scenario: Scenario) -> dict[str, np.ndarray]:
    """The entries of a state file holding ``state``."""
    arrays = {"vehicle": _text(state.vehicle), "mission": _text(mission_key(scenario, state.vehicle)),
              "passes": np.array(state.passes, dtype=np.int64)}
    for prefix in FLIGHTS:
        flight = getattr(state, prefix)
        if flight is not None:
            arrays.update(_flight_arrays(prefix, flight))
    return arrays


def write_planner_state(path: str | Path, scenario: Scenario, state: PlannerState) -> None:
    """Write ``state`` atomically and durably (belief_file.write_state)."""
    write_state(path, model_fingerprint(scenario), state_arrays(state, scenario), FORMAT, VERSION)


def _integer(arrays: dict[str, np.ndarray], name: str, shape: tuple = ()) -> np.ndarray:
    a = arrays[name]
    if not np.issubdtype(a.dtype, np.integer) or (shape is not None and a.shape != shape):
        raise ValueError(f"{name} is not an integer array of shape {shape}")
    return a


def _saved_flight(arrays: dict[str, np.ndarray], prefix: str, scenario: Scenario, vehicle: str) -> SavedFlight:
    lanes = LanesModel.for_mission(scenario, scenario.mission(vehicle))
    if f"{prefix}.start" in arrays:
        used, row, col, side, last = (int(v) for v in _integer(arrays, f"{prefix}.start", (5,)))
        visits = arrays.get(f"{prefix}.start_visits")
        if visits is not None:
            visits = _integer(arrays, f"{prefix}.start_visits", (scenario.rows, scenario.cols))
        lanes = lanes.continuation(LaneState(used, row, None if col == _NONE else col, side,
                                             None if last == _NONE else last, visits))
    passes = _integer(arrays, f"{prefix}.passes", None)
    if passes.ndim != 2 or passes.shape[1] != 2:
        raise ValueError(f"{prefix}.passes has shape {passes.shape}, expected (n, 2)")
    plan = LanePlan(tuple(Pass(int(r), int(c)) for r, c in passes), int(_integer(arrays, f"{prefix}.lead")))
    lanes.validate(plan)
    result = PlanResult(vehicle, str(arrays[f"{prefix}.method"]), lanes, plan,
                        float(arrays[f"{prefix}.objective"]), bool(arrays[f"{prefix}.optimal"]), 0.0)
    reached = int(_integer(arrays, f"{prefix}.reached"))
    if not 0 <= reached <= len(result.positions):
        raise ValueError(f"{prefix}.reached = {reached}: the path has {len(result.positions)} moves")
    return SavedFlight(result, reached)


def read_planner_state(path: str | Path, scenario: Scenario, vehicle: str) -> PlannerState:
    """The state in ``path`` for ``vehicle`` on ``scenario``; :class:`StateFileError` naming the
    path and the reason if the file is unreadable, corrupt, not a planner state file, or written
    for another scenario model, vehicle or mission. The file is never changed."""
    arrays = read_state(path, model_fingerprint(scenario), FORMAT, VERSION)

    def fail(reason: str) -> StateFileError:
        return StateFileError(f"state file {path}: {reason}")

    try:
        written_for = str(arrays["vehicle"])
        if written_for != vehicle:
            raise fail(f"written for the {written_for} vehicle, this planner plans the {vehicle} vehicle")
        if str(arrays["mission"]) != mission_key(scenario, vehicle):
            raise fail(f"written for another {vehicle} mission ({arrays['mission']}; this scenario's is "
                       f"{mission_key(scenario, vehicle)})")
        flights = {prefix: _saved_flight(arrays, prefix, scenario, vehicle) if f"{prefix}.passes" in arrays else None
                   for prefix in FLIGHTS}
        passes = int(_integer(arrays, "passes"))
        if passes < 0:
            raise ValueError(f"passes = {passes}")
    except StateFileError:
        raise
    except (KeyError, ValueError, TypeError, PlanError) as exc:
        raise fail(f"inconsistent contents ({type(exc).__name__}: {exc})") from None
    if flights["flight"] is None and flights["previous"] is not None:
        raise fail("inconsistent contents (a previous flight without a current one)")
    return PlannerState(vehicle, passes, flights["flight"], flights["previous"])
