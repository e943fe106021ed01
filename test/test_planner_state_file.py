"""The planners' state file (docs/reliability.md "Planner state files"): a round trip restores the
flight exactly; a file that is not this planner's is refused naming the path and the reason, and
is left byte-for-byte untouched."""

from __future__ import annotations

import copy
import dataclasses
import io
import zipfile

import numpy as np
import pytest
import yaml

from search_planner.io.belief_file import StateFileError, read_state, write_state
from search_planner.io.planner_state import (
    FORMAT,
    PlannerState,
    SavedFlight,
    read_planner_state,
    state_arrays,
    write_planner_state,
)
from search_planner.model.belief import BeliefState
from search_planner.model.fingerprint import model_fingerprint
from search_planner.model.scenario import load_scenario, parse_scenario, scenario_text
from search_planner.planning.lanes import EAST, LanePlan, LaneState, Pass
from search_planner.planning.planner import Planner, PlanResult

SMALL = load_scenario("small")


def edited(change) -> object:
    doc = copy.deepcopy(yaml.safe_load(scenario_text("small")))
    change(doc)
    return parse_scenario(doc)


@pytest.fixture(scope="module")
def flights():
    """A search path written by hand (row 0 west to east, row 1 back, one cell of row 2: 13 moves)
    and the planner's continuation after its first 6 moves, with one extra visit on (1, 1)
    counted against the cap."""
    planner = Planner(SMALL)
    lanes = planner.lanes("search")
    plan = LanePlan((Pass(0, 4), Pass(1, 4), Pass(2, 1)))
    first = PlanResult("search", "lawnmower", lanes, plan, -3.0, False, 0.0)
    assert first.positions == [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 4), (1, 3), (1, 2), (1, 1), (1, 0),
                               (1, -1), (2, -1), (2, 0)]
    state = planner.state_on_path(first, 6)
    visits = np.array(state.visits)
    visits[1, 1] += 1
    second = planner.plan("search", "proposed", state=dataclasses.replace(state, visits=visits))
    return first, second


def test_round_trip_restores_both_flights(tmp_path, flights):
    first, second = flights
    # the continuation starts after 4 cells of row 0 and the exit (5 moves) and one move down the
    # east column: on row 1's outside cell east, the last pass over row 0
    start = second.lanes.state
    assert (start.used, start.row, start.col, start.side, start.last_pass_row) == (6, 1, None, EAST, 0)
    assert start.visits.tolist() == [[1, 1, 1, 1], [0, 1, 0, 0], [0, 0, 0, 0]]
    saved = PlannerState("search", 1, SavedFlight(second, 2), SavedFlight(first, 6))
    path = tmp_path / "planner.npz"
    write_planner_state(path, SMALL, saved)
    back = read_planner_state(path, SMALL, "search")
    assert (back.vehicle, back.passes) == ("search", 1)
    for got, want in ((back.flight, saved.flight), (back.previous, saved.previous)):
        assert got.reached == want.reached
        assert got.result.plan == want.result.plan and got.result.lanes == want.result.lanes
        assert (got.result.method, got.result.objective, got.result.optimal) == (
            want.result.method, want.result.objective, want.result.optimal)
        assert got.result.positions == want.result.positions
    assert back.flight.result.lanes.state == LaneState(6, 1, None, EAST, 0, start.visits)
    assert back.previous.result.lanes.state is None  # the open-loop path starts at the mission start


def test_a_planner_without_a_path_round_trips(tmp_path):
    path = tmp_path / "planner.npz"
    write_planner_state(path, SMALL, PlannerState("characterization"))
    assert read_planner_state(path, SMALL, "characterization") == PlannerState("characterization", 0, None, None)


def _refused(path, scenario=SMALL, vehicle="search") -> str:
    before = path.read_bytes()
    with pytest.raises(StateFileError) as caught:
        read_planner_state(path, scenario, vehicle)
    assert path.read_bytes() == before  # never touched
    message = str(caught.value)
    assert message.startswith(f"state file {path}: ") and "\n" not in message
    return message


def test_foreign_and_corrupt_files_are_refused(tmp_path, flights):
    first, _ = flights
    path = tmp_path / "planner.npz"
    write_planner_state(path, SMALL, PlannerState("search", 0, SavedFlight(first, 3)))
    good = path.read_bytes()
    # another vehicle's planner, another mission, another scenario model
    assert "written for the search vehicle, this planner plans the characterization vehicle" in _refused(
        path, vehicle="characterization")
    longer = edited(lambda d: d["missions"]["search"].update(budget=16))
    assert "written for another search mission" in _refused(path, longer)
    other_model = edited(lambda d: d["objects"].update(prior=[0.5, 0.5]))
    assert "another scenario model" in _refused(path, other_model)
    # the same mission in a survey area whose no-go zone takes row 2's east end off its run: its
    # model (the surveyed cells are part of the fingerprint) is not the file's
    no_go = edited(lambda d: d.update(no_go=[{"exterior": [[15.0, 10.0], [20.0, 10.0], [20.0, 15.0], [15.0, 15.0]]}]))
    assert no_go.lanes.run_end[2] < SMALL.geometry.run_end[2] and no_go.mission("search") == SMALL.mission("search")
    assert "another scenario model" in _refused(path, no_go)
    # a belief server's state file is not a planner's
    belief = tmp_path / "belief.npz"
    BeliefState(SMALL).save(belief)
    assert "not a planner state file (format search_planner belief state)" in _refused(belief)
    # empty, truncated, garbage, one flipped byte
    for case, data in (("empty", b""), ("truncated", good[: len(good) // 2]), ("garbage", b"x" * 300)):
        path.write_bytes(data)
        assert "unreadable or truncated" in _refused(path), case
    with zipfile.ZipFile(io.BytesIO(good)) as archive:  # the last byte of flight.reached's stored data
        entry = archive.getinfo("flight.reached.npy")
        last = entry.header_offset + 30 + len(entry.filename) + len(entry.extra) + entry.compress_size - 1
    flipped = bytearray(good)
    flipped[last] ^= 0x01
    path.write_bytes(bytes(flipped))
    assert "unreadable or truncated (BadZipFile: Bad CRC-32" in _refused(path)
    # a well-formed archive with one entry rewritten under the old header and checksum
    path.write_bytes(good)
    with np.load(path) as data:
        entries = {name: data[name] for name in data.files}
    entries["flight.reached"] = np.array(4)
    np.savez(path, **entries)
    assert "checksum mismatch: the file is corrupt" in _refused(path)


def test_another_version_and_inconsistent_contents_are_refused(tmp_path, flights):
    first, _ = flights
    path = tmp_path / "planner.npz"
    arrays = state_arrays(PlannerState("search", 0, SavedFlight(first, 3)), SMALL)
    write_state(path, model_fingerprint(SMALL), arrays, FORMAT, 2)
    assert "format version 2; this release reads version 1" in _refused(path)
    # well-formed archives (checksums right) whose contents do not make a flight: the hand-written
    # path has 13 moves, so there is no waypoint 14; a pass over row 3 of a 3-row grid; negative passes
    for entries, reason in (({"flight.reached": np.array(14)}, "flight.reached = 14: the path has 13 moves"),
                            ({"flight.passes": np.array([[3, 4]])}, "row 3 outside 0..2"),
                            ({"passes": np.array(-1)}, "passes = -1")):
        write_state(path, model_fingerprint(SMALL), {**arrays, **entries}, FORMAT, 1)
        message = _refused(path)
        assert "inconsistent contents (" in message and reason in message, message
    missing = {k: v for k, v in arrays.items() if k != "flight.lead"}
    write_state(path, model_fingerprint(SMALL), missing, FORMAT, 1)
    assert "inconsistent contents (KeyError" in _refused(path)
    # the belief server's reader refuses a planner's file too
    write_planner_state(path, SMALL, PlannerState("search"))
    with pytest.raises(StateFileError, match="not a belief state file"):
        read_state(path, model_fingerprint(SMALL))
