"""``search-planner plan --state`` (docs/state-file.md): continuations and every refusal."""

import copy
import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from search_planner.cli.main import main
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import load_scenario
from search_planner.planning.exhaustive import best_plan
from search_planner.planning.lanes import EAST, LanesModel, LaneState
from search_planner.planning.planner import Planner

# small: 3x4 grid, 2 environments, search/combined budget 14, max_visits 2; characterization budget 9, 1 visit
GOOD = {
    "used": 3,
    "position": {"row": 0, "col": 2, "heading": "east"},
    "detections": [
        {"row": 0, "col": 0, "sensor": "search", "value": 1},
        {"row": 0, "col": 1, "sensor": "search", "value": 0},
        {"row": 0, "col": 2, "sensor": "search", "value": 2},
        {"row": 0, "col": 2, "sensor": "environment", "value": 1},
    ],
}


def _write(tmp_path, data):
    path = tmp_path / "state.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _plan(capsys, tmp_path, data, *extra):
    code = main(["plan", "small", "--state", _write(tmp_path, data), "--json", *extra])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_state_plan_is_the_exhaustive_optimum_of_the_continuation(capsys, tmp_path):
    code, out, _ = _plan(capsys, tmp_path, GOOD, "--vehicle", "combined")
    assert code == 0
    plan = json.loads(out)
    # rebuild the continuation independently of the CLI: state, evidence, values, brute force
    s = load_scenario("small")
    ev = CellEvidence.empty(s)
    ev.add_search(s, np.array([0, 1, 2]), np.array([1, 0, 2]))
    ev.add_environment(s, np.array([2]), np.array([1]))
    visits = np.zeros((3, 4), int)
    visits[0, :3] = 1
    lanes = LanesModel(3, 4, 0, 0, 14, 2, LaneState(3, 0, 2, EAST, None, visits))
    values = Planner(s).cell_values("combined", "proposed", s.env_prior, evidence=ev).reshape(3, 4, -1)
    best, value = best_plan(lanes, values)
    assert plan["objective"] == pytest.approx(value, abs=1e-9)
    assert plan["cost"] == len(plan["positions"]) <= 14 - 3
    assert plan["positions"] == [list(p) for p in lanes.positions(best)]
    assert plan["positions"][0] in ([0, 3], [])  # the next cell ahead of (0, 2) heading east


def test_outside_state_with_last_pass_row(capsys, tmp_path):
    data = {"used": 5, "position": {"row": 0, "side": "east"}, "last_pass_row": 0, "detections": []}
    code, out, _ = _plan(capsys, tmp_path, data)
    assert code == 0
    plan = json.loads(out)
    assert plan["cost"] <= 9
    # either way the first move is down the east column: to row 1, or the U-turn via (1, 4) that
    # re-running row 0 right after its pass needs; entering row 0 at once ((0, 3)) is not allowed
    assert plan["positions"][0] == [1, 4]


BAD = [
    ("unknown key", lambda d: d.update(speed=3), "speed"),
    ("unknown position key", lambda d: d["position"].update(col_=1), "position.col_"),
    ("missing used", lambda d: d.pop("used"), "used"),
    ("used negative", lambda d: d.update(used=-1), "used = -1: must be >= 0"),
    ("used over budget", lambda d: d.update(used=15), "used = 15"),
    ("used not an integer", lambda d: d.update(used=2.5), "used = 2.5"),
    ("row off the grid", lambda d: d["position"].update(row=3), "position.row = 3"),
    ("col off the grid", lambda d: d["position"].update(col=4), "position.col = 4"),
    ("col on a lane", lambda d: d["position"].update(col=-1), "position.col = -1"),
    ("bad heading", lambda d: d["position"].update(heading="north"), "position.heading"),
    ("no heading", lambda d: d["position"].pop("heading"), "position"),
    ("both kinds", lambda d: d["position"].update(side="east"), "position"),
    ("outside row off the grid", lambda d: d.update(position={"row": -1, "side": "west"}), "position.row = -1"),
    ("last_pass_row off", lambda d: d.update(position={"row": 0, "side": "west"}, last_pass_row=7),
     "last_pass_row = 7"),
    ("detection off the grid", lambda d: d["detections"].append({"row": 0, "col": 9, "sensor": "search", "value": 0}),
     "detections[4]"),
    ("z negative", lambda d: d["detections"][0].update(value=-2), "detections[0].value = -2"),
    ("z not an integer", lambda d: d["detections"][0].update(value=1.5), "detections[0].value = 1.5"),
    ("y out of range", lambda d: d["detections"][3].update(value=2), "detections[3].value = 2"),
    ("y negative", lambda d: d["detections"][3].update(value=-1), "detections[3].value = -1"),
    ("unknown sensor", lambda d: d["detections"][1].update(sensor="sonar"), "detections[1].sensor = 'sonar'"),
    ("unknown detection key", lambda d: d["detections"][1].update(time=3), "detections[1].time"),
    ("over max_visits", lambda d: d["detections"].extend([{"row": 0, "col": 1, "sensor": "search", "value": 0}] * 2),
     "cell (0, 1) has 3 search measurements"),
    ("not a mapping", lambda d: (d.clear()), "state"),
]


@pytest.mark.parametrize("why,change,needle", BAD, ids=[b[0] for b in BAD])
def test_bad_state_is_refused_naming_the_key(capsys, tmp_path, why, change, needle):
    data = copy.deepcopy(GOOD)
    change(data)
    code, out, err = _plan(capsys, tmp_path, data if data else [1, 2])
    assert code == 2, why
    assert out == ""
    assert err.count("\n") == 1 and needle in err, err


def test_characterization_caps_count_environment_measurements(capsys, tmp_path):
    data = copy.deepcopy(GOOD)
    data["detections"].append({"row": 0, "col": 2, "sensor": "environment", "value": 0})
    code, _, err = _plan(capsys, tmp_path, data, "--vehicle", "characterization", "--method", "entropy")
    assert code == 2 and "cell (0, 2) has 2 environment measurements" in err
    code, _, _ = _plan(capsys, tmp_path, data, "--vehicle", "search")  # 1 z there: fine for search
    assert code == 0


def test_lawnmower_state_off_its_path(capsys, tmp_path):
    # the lawnmower of small starts west on row 0: after 3 moves it is at (0, 2) heading east (GOOD)
    code, out, _ = _plan(capsys, tmp_path, GOOD, "--vehicle", "combined", "--method", "lawnmower")
    assert code == 0 and json.loads(out)["positions"][:2] == [[0, 3], [0, 4]]
    off = copy.deepcopy(GOOD)
    off["position"]["row"] = 1
    code, out, err = _plan(capsys, tmp_path, off, "--vehicle", "combined", "--method", "lawnmower")
    assert code == 2 and "position" in err and "lawnmower" in err


def test_missing_or_broken_file_is_one_line(tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text("used: [1, 2\n")
    for path in (str(tmp_path / "nope.yaml"), str(bad)):
        done = subprocess.run([sys.executable, "-m", "search_planner", "plan", "small", "--state", path, "--json"],
                              capture_output=True, text=True)
        assert done.returncode == 2
        assert done.stdout == "" and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr


def test_a_count_beyond_what_belief_server_accepts_is_refused(capsys, tmp_path):
    """A search count above 10^6 (beyond int64 too) is refused naming the detection, before it can
    wrap round or overflow in the tables."""
    data = copy.deepcopy(GOOD)
    for value in (10**6 + 1, 2**63, 10**20):
        data["detections"][0]["value"] = value
        code, _, err = _plan(capsys, tmp_path, data)
        assert code == 2 and f"detections[0].value = {value}: must be <= 1000000" in err and "Traceback" not in err
