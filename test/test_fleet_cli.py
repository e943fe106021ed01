"""``plan --json`` on a fleet (docs/fleets.md): the vehicles' parts, the first vehicle at the top
level, the fleet objective against enumeration; the readable map and the figure."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from search_planner.model.scenario import parse_scenario
from search_planner.model.sensor_model import SensorModel
from search_planner.planning.fleet_planner import fleet_missions
from test.test_fleet import exhaustive_fleet
from test.test_fleet_scenario import fleet


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "search_planner", *args], capture_output=True, text=True,
                          timeout=300)


DOC = fleet({"name": "north", "budget": 7, "start": {"row": 3, "side": "east"}},
            {"name": "south", "budget": 9, "start": {"row": 0, "side": "west"}, "end": {"row": 0, "col": -1}},
            {"name": "spare", "budget": 2, "start": {"row": 1, "side": "west"}})
DOC["grid"]["cols"] = 3
DOC["layout"] = ["A A B", "B A A", "A B B", "B B A"]
DOC["regions"] = {"A": [0.7, 0.3], "B": [0.2, 0.8]}


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    path = tmp_path_factory.mktemp("fleet") / "fleet.yaml"
    path.write_text(yaml.safe_dump(DOC))
    run = cli("plan", str(path), "--json")
    assert run.returncode == 0, run.stderr
    return path, json.loads(run.stdout)


def test_plan_json_lists_every_vehicle(planned):
    _, out = planned
    assert [v["name"] for v in out["vehicles"]] == ["north", "south", "spare"]
    first = out["vehicles"][0]
    assert (out["positions"], out["measured"], out["cost"]) == (first["positions"], first["measured"], first["cost"])
    for v, budget in zip(out["vehicles"], (7, 9, 2), strict=True):
        assert v["cost"] == len(v["positions"]) <= budget
        if v["band"] is None:
            assert v["measured"] == []
        else:
            assert all(v["band"][0] <= r <= v["band"][1] for r, _ in v["measured"])
    assert out["vehicles"][1]["positions"][-1] == [0, -1]  # south flies to its recovery cell
    bands = [v["band"] for v in out["vehicles"] if v["band"]]
    assert all(a[1] < b[0] or b[1] < a[0] for a in bands for b in bands if a is not b)


def test_plan_json_objective_is_the_enumerated_fleet_optimum(planned):
    _, out = planned
    scenario = parse_scenario(DOC)
    accuracy = SensorModel.for_scenario(scenario).anticipated_accuracy(scenario.env_prior)[:, :3]  # A_i(k)
    expected = exhaustive_fleet(fleet_missions(scenario), np.log(accuracy.reshape(4, 3, 3)))
    assert out["optimal"] and out["objective"] == pytest.approx(expected, abs=1e-9)


def test_readable_plan_and_figure(planned, tmp_path):
    path, out = planned
    run = cli("plan", str(path), "--figure", str(tmp_path / "f.png"))
    assert run.returncode == 0, run.stderr
    text = run.stdout
    for v in out["vehicles"]:
        band = "no band" if v["band"] is None else f"band rows {v['band'][0]}..{v['band'][1]}"
        assert f"{v['name']}: {band}, cost {v['cost']}" in text
    owned = [line.split()[-1] for line in text.splitlines() if line[:3].strip().isdigit() and len(line.split()) == 3]
    assert set(owned) <= {"north", "south", "spare"} and owned
    assert (tmp_path / "f.png").stat().st_size > 10_000


def test_lawnmower_and_state_on_a_fleet_are_refused(planned, tmp_path):
    path, _ = planned
    run = cli("plan", str(path), "--method", "lawnmower")
    assert run.returncode == 2 and "lawnmower" in run.stderr and "Traceback" not in run.stderr
    state = tmp_path / "s.yaml"
    state.write_text("used: 0\nposition: {row: 3, side: east}\n")
    run = cli("plan", str(path), "--state", str(state))
    assert run.returncode == 2 and "fleet" in run.stderr and "Traceback" not in run.stderr
