"""The fleet keys of a scenario (docs/fleets.md): missions.search.vehicles parsed, and every bad
fleet refused naming its key (exit 2 on the command line)."""

import subprocess
import sys

import pytest
import yaml

from search_planner.model.scenario import ScenarioError, load_scenario, parse_scenario
from test.test_survey_area_scenario import base


def fleet(*vehicles: dict, **search) -> dict:
    doc = base()
    doc["missions"]["search"] = {"max_visits": 2, "vehicles": list(vehicles), **search}
    return doc


def test_vehicles_are_parsed_in_order_with_the_shared_cap():
    doc = fleet({"name": "a", "budget": 30, "start": {"row": 2, "side": "east"}},
                {"name": "b_2", "budget": {"km": 0.012}, "end": {"row": 0, "col": -1}})
    doc["grid"]["resolution"] = 1.0
    s = parse_scenario(doc)
    assert [name for name, _ in s.fleet] == ["a", "b_2"]
    a, b = (m for _, m in s.fleet)
    assert (a.budget, a.start_row, a.start_side, a.max_visits, a.end) == (30, 2, "east", 2, None)
    assert (b.budget, b.start_row, b.start_side, b.max_visits, b.end) == (12, 0, "west", 2, (0, -1))
    assert s.mission("search") == a  # the first vehicle stands for the fleet elsewhere
    assert parse_scenario(base()).fleet == ()


def test_packaged_fleet():
    s = load_scenario("fleet")
    assert (s.rows, s.cols) == (60, 60)
    assert len(s.fleet) == 3
    assert len({m.budget for _, m in s.fleet}) == 3 and len({(m.start_row, m.start_side) for _, m in s.fleet}) == 3


@pytest.mark.parametrize(("doc", "key"), [
    (fleet({"name": "a", "budget": 5}, {"name": "a", "budget": 6}), "missions.search.vehicles[1].name = 'a'"),
    (fleet({"name": "1a", "budget": 5}), "missions.search.vehicles[0].name"),
    (fleet({"name": "a-b", "budget": 5}), "missions.search.vehicles[0].name"),
    (fleet(), "missions.search.vehicles"),
    (fleet({"name": "a"}), "missions.search.vehicles[0].budget"),
    (fleet({"name": "a", "budget": 5, "start": {"row": 9}}), "missions.search.vehicles[0].start.row = 9"),
    (fleet({"name": "a", "budget": 5}, budget=10), "missions.search.budget = 10"),
    (fleet({"name": "a", "budget": 5}, start={"row": 0}), "missions.search.start"),
    (fleet({"name": "a", "budget": 5, "bogus": 1}), "missions.search.vehicles[0].bogus"),
])
def test_bad_fleets_are_refused_naming_the_key(doc, key):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(doc)
    assert str(err.value).startswith(key), str(err.value)


def test_a_start_on_a_row_without_a_run_is_refused():
    doc = fleet({"name": "a", "budget": 5}, {"name": "b", "budget": 5, "start": {"row": 3}})
    doc["area"] = {"exterior": [[0, 0], [5, 0], [5, 2], [0, 2]]}  # rows 0, 1 only (1 m cells)
    doc["grid"]["resolution"] = 1.0
    with pytest.raises(ScenarioError, match=r"^missions\.search\.vehicles\[1\]\.start\.row = 3: row 3 has no survey"):
        parse_scenario(doc)


def test_a_mission_without_budget_or_vehicles_is_refused():
    doc = base()
    del doc["missions"]["search"]["budget"]
    with pytest.raises(ScenarioError, match=r"^missions\.search\.budget"):
        parse_scenario(doc)


def test_cli_exit_code_two_one_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(fleet({"name": "a", "budget": 5}, {"name": "a", "budget": 6})))
    run = subprocess.run([sys.executable, "-m", "search_planner", "inspect", str(path)], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert run.stderr.strip().count("\n") == 0 and "missions.search.vehicles[1].name" in run.stderr
