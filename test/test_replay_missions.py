"""Replays of missions flown in closed loop (docs/bags.md "Offline replay"): every recorded path planned
again from the vehicle's state then, on the evidence then, is the path the planner published; the
flown tracks and the ground truth come from the bag."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from rosbags.rosbag2 import Reader  # noqa: E402

from search_planner.io.bags import replay_bag, typestore  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.planning.flight_state import state_from_track, state_on_path  # noqa: E402
from search_planner.planning.planner import Planner  # noqa: E402

BIN = Path(sys.executable).parent


# moves a second: on `small` the characterization vehicle has 3 moves left after its first pass and
# the search vehicle 2 after its second, so at 40 moves/s a re-plan had 50-75 ms to arrive before the
# vehicle had finished (a late one is rightly not made): a fresh-clone CI run got 3 paths, not 4.
# At 3 moves/s the windows are 0.7-1 s (docs/reliability.md "Test suite reliability").
SPEEDS = {"small": 3.0, "paper": 40.0}


def fly(folder: Path, scenario: str) -> Path:
    bag = folder / f"{scenario}_bag"
    run = subprocess.run([str(BIN / "bringup"), "--ros-args", "-p", f"scenario:={scenario}", "-p",
                          f"speed:={SPEEDS[scenario]}",
                          "-p", f"record:={bag}", "-p", f"figure:={folder / 'm.png'}"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    return bag


@pytest.mark.parametrize("scenario", ["small", "paper"])
def test_every_path_of_a_closed_loop_mission_replans_the_same(tmp_path, scenario):
    bag = fly(tmp_path, scenario)
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    s = load_scenario(scenario)
    # the tracks are recorded: one pose for the start and one a move, each vehicle flying its whole budget
    assert counts["/search/pose"] == s.mission("search").budget + 1
    assert counts["/characterization/pose"] == s.mission("characterization").budget + 1
    run = subprocess.run([sys.executable, "-m", "search_planner", "replay", str(bag), "--json", "--figures",
                          str(tmp_path / "figs")], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    paths = out["recorded_paths"]
    assert len(paths) == counts["/search/path"] + counts["/characterization/path"] >= 4  # re-planned in flight
    assert all(set(p) == {"topic", "stamp", "measured", "replanned_measured", "same"} for p in paths)
    assert [p["same"] for p in paths] == [True] * len(paths), [p for p in paths if not p["same"]]
    # the flown search track measures what the belief holds: one search detection a measured cell
    flown = out["flown"]["search"]
    measured = [tuple(c) for c in flown[1:] if 0 <= c[1] < s.cols]
    progress = []
    replayed = replay_bag(bag, progress=lambda done, total: progress.append((done, total)))
    assert len(measured) == int(np.asarray(replayed.state.evidence.search_visits).sum())
    assert progress == [(i, len(paths)) for i in range(1, len(paths) + 1)]  # one step a re-planned path
    truth = out["ground_truth"]
    assert truth["searched_cells"] == len(set(measured))
    assert truth["mean_actual_cell_accuracy"] == pytest.approx(np.exp(truth["actual_log"] / truth["searched_cells"]))
    assert (tmp_path / "figs" / "replay.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = subprocess.run([sys.executable, "-m", "search_planner", "replay", str(bag)], capture_output=True,
                          text=True, timeout=300).stdout
    assert f"{len(paths)} the same, 0 different" in text and "actual" in text


def test_a_replanned_path_differs_when_the_bag_is_altered(tmp_path):
    """The comparison can fail: re-planned with another objective (no-env ignores the seabed), some
    recorded path is reported different."""
    bag = fly(tmp_path, "small")
    store = typestore()
    with Reader(bag) as reader:
        first = next(store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages()
                     if c.topic == "/search/path")
    assert len(first.poses) > 2
    result = replay_bag(bag, method="no-env")  # not the method that was flown
    assert not all(p.matches for p in result.recorded_paths)


def test_state_from_the_track_is_the_state_on_the_path():
    """The vehicle's state from its reported cells equals the state after the same moves of its plan."""
    s = load_scenario("paper")
    planner = Planner(s)
    result = planner.plan("search")
    lanes = result.lanes
    track = [lanes.start_cell(), *result.positions]
    for moves in (0, 1, 9, 10, 11, 25, len(result.positions)):
        expected = state_on_path(lanes, result.plan, moves)
        got = state_from_track(lanes, track[: moves + 1])
        assert (got.used, got.row, got.col, got.side) == (expected.used, expected.row, expected.col, expected.side)
        assert got.col is not None or got.last_pass_row == expected.last_pass_row
        np.testing.assert_array_equal(got.visits, expected.visits)
