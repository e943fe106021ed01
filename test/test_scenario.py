"""Scenario loading and every validation error of docs/scenario-file.md."""

import copy
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from search_planner.model.scenario import (
    ScenarioError,
    load_scenario,
    packaged_scenarios,
    parse_scenario,
    scenario_text,
)

PAPER_YAML = Path(__file__).resolve().parents[1] / "search_planner" / "scenarios" / "paper.yaml"


@pytest.fixture
def doc():
    return yaml.safe_load(PAPER_YAML.read_text())


def test_paper_scenario_as_published():
    s = load_scenario("paper")
    assert (s.rows, s.cols, s.n_env, s.max_count) == (10, 10, 3, 2)
    np.testing.assert_allclose(s.detection, [0.65, 0.8, 0.95])
    np.testing.assert_allclose(s.false_alarm, [0.4, 0.3, 0.05])
    np.testing.assert_allclose(np.diag(s.env_sensor), [0.9, 0.92, 0.94])
    np.testing.assert_allclose(s.object_prior, [1 / 3] * 3)
    assert (s.over, s.under, s.unsearched_weight) == (3.0, 1.0, 0.0)
    assert [s.mission(v).budget for v in ("search", "characterization", "combined")] == [60, 35, 60]
    assert set(s.region_names) == {"A1", "A2", "A3", "A4", "A5"}
    assert s.cell_centre(0, 0) == (5.0, 5.0) and s.cell_centre(2, 3) == (35.0, 25.0)


def test_defaults(doc):
    for key in ("loss", "characterization_trials", "entropy_beta", "seed"):
        doc.pop(key)
    doc["objects"].pop("prior", None)
    for m in doc["missions"].values():
        m.pop("start")
        m.pop("max_visits")
    s = parse_scenario(doc)
    assert (s.over, s.under, s.unsearched_weight, s.characterization_trials, s.entropy_beta, s.seed) == (
        3.0, 1.0, 0.0, 20, 0.5, 0)
    assert [s.mission(v).max_visits for v in ("search", "characterization", "combined")] == [3, 1, 3]
    assert s.mission("search").start_row == 0 and s.mission("search").start_side == "west"


def test_packaged_scenarios_listed():
    assert {"paper", "small"} <= set(packaged_scenarios())


def _set(doc, path, value):
    node = doc
    for key in path[:-1]:
        node = node[key]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return doc


_DELETE = object()

BAD = [
    (("environments", 0, "detection"), 0.0, "environments[0].detection", "0.0"),
    (("environments", 0, "detection"), 1.2, "environments[0].detection", "1.2"),
    (("environments", 1, "false_alarm"), 1.0, "environments[1].false_alarm", "1.0"),
    (("environments", 1, "false_alarm"), -0.1, "environments[1].false_alarm", "-0.1"),
    (("environments", 1, "false_alarm"), float("nan"), "environments[1].false_alarm", "nan"),
    (("environments", 1, "detection"), "high", "environments[1].detection", "'high'"),
    (("regions", "A2"), [0.15, 0.20, 0.60], "regions.A2", "0.6"),
    (("regions", "A2"), [1.2, -0.2, 0.0], "regions.A2[0]", "1.2"),
    (("regions", "A2"), [0.5, 0.5], "regions.A2", "3 entries"),
    (("layout", 3), "A1 A1 A1 A1 A1 A1 A1 A1 A1", "layout[3]", "ragged"),
    (("layout", 4), "A1 A1 A1 A1 A1 A9 A1 A1 A1 A1", "layout[4][5]", "'A9'"),
    (("missions", "search", "budget"), -1, "missions.search.budget", "-1"),
    (("missions", "search", "budget"), 60.5, "missions.search.budget", "60.5"),
    (("missions", "combined", "max_visits"), 0, "missions.combined.max_visits", "0"),
    (("missions", "combined", "max_visits"), 2.0, "missions.combined.max_visits", "2.0"),
    (("missions", "search", "start", "side"), "north", "missions.search.start.side", "'north'"),
    (("missions", "search", "start", "row"), 10, "missions.search.start.row", "10"),
    (("grid", "rows"), 10.0, "grid.rows", "10.0"),
    (("grid", "rows"), True, "grid.rows", "True"),
    (("objects", "max_count"), 0, "objects.max_count", "0"),
    (("objects", "prior"), [0.5, 0.5], "objects.prior", "max_count + 1"),
    (("environment_sensor", "accuracy"), [0.9, 1.1, 0.9], "environment_sensor.accuracy[1]", "1.1"),
    (("environment_sensor",), {"matrix": [[0.9, 0.1, 0.0], [0.1, 0.8, 0.0], [0.0, 0.0, 1.0]]},
     "environment_sensor.matrix[*][1]", "0.9"),
    (("loss", "over"), 0.0, "loss.over", "0.0"),
    (("loss", "under"), -1.0, "loss.under", "-1.0"),
    (("loss", "unsearched_weight"), 1.0, "loss.unsearched_weight", "1.0"),
    (("entropy_beta",), 0.0, "entropy_beta", "0.0"),
    (("characterization_trials",), -3, "characterization_trials", "-3"),
    (("characterization_trials",), 2.5, "characterization_trials", "2.5"),
    (("colour",), "blue", "colour", "unknown key"),
    (("grid", "depth"), 3, "grid.depth", "unknown key"),
    (("missions", "search", "speed"), 3, "missions.search.speed", "unknown key"),
    (("environments", 2, "turbidity"), 3, "environments[2].turbidity", "unknown key"),
    (("layout",), _DELETE, "layout", "required"),
    (("missions", "combined"), _DELETE, "missions.combined", "required"),
    (("missions", "search", "budget"), _DELETE, "missions.search.budget", "required"),
]


@pytest.mark.parametrize(("path", "value", "key", "shown"), BAD, ids=[b[2] + ":" + str(b[1])[:12] for b in BAD])
def test_invalid_scenarios_name_key_and_value(doc, path, value, key, shown):
    bad = _set(copy.deepcopy(doc), path, value)
    with pytest.raises(ScenarioError) as err:
        parse_scenario(bad)
    assert key in str(err.value)
    assert shown in str(err.value)


def test_ragged_layout_row_count(doc):
    doc["layout"] = doc["layout"][:9]
    with pytest.raises(ScenarioError, match=r"layout.*10 rows"):
        parse_scenario(doc)


def test_not_a_mapping_and_bad_yaml(tmp_path):
    with pytest.raises(ScenarioError, match="must be a mapping"):
        parse_scenario([1, 2])
    bad = tmp_path / "bad.yaml"
    bad.write_text("grid: {rows: 3\n  cols: [")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="no packaged scenario"):
        load_scenario("no-such-scenario")


def test_cli_rejects_bad_scenario_without_traceback(doc, tmp_path):
    doc["environments"][0]["detection"] = 0.0
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    run = subprocess.run([sys.executable, "-m", "search_planner", "inspect", str(path), "--json"],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert "environments[0].detection = 0.0" in run.stderr
    assert "Traceback" not in run.stderr
    assert run.stdout == ""


def test_grid_crs_forms(doc):
    from pyproj import CRS

    doc["grid"].update(crs=32619, origin=[500000.0, 4700000.0])
    s = parse_scenario(doc)
    assert s.crs == "EPSG:32619" and s.crs_origin == (500000.0, 4700000.0) and s.origin == (0.0, 0.0)
    doc["grid"]["crs"] = CRS.from_epsg(32619).to_wkt()  # WKT, as a raster carries it
    assert CRS.from_user_input(parse_scenario(doc).crs).to_epsg() == 32619
    # GDAL-style WKT1 spells the metre as it likes: the unit's size, 1 m, is what counts
    doc["grid"]["crs"] = CRS.from_epsg(32619).to_wkt("WKT1_GDAL").replace('UNIT["metre",1', 'UNIT["Meter",1')
    assert 'UNIT["Meter",1' in doc["grid"]["crs"] and parse_scenario(doc).crs == doc["grid"]["crs"]
    doc["grid"].pop("crs")
    assert parse_scenario(doc).crs is None and parse_scenario(doc).origin == (500000.0, 4700000.0)


@pytest.mark.parametrize(("crs", "shown"), [
    (4326, "geographic"), ("EPSG:4979", "geographic"), ("not a crs", "not a CRS pyproj accepts"),
    (True, "expected a CRS string"), ("EPSG:4978", "not a projected CRS"),
    ("EPSG:2263", "has axes in US survey foot, not metres"),  # NAD83 / New York Long Island (ftUS)
    ("+proj=utm +zone=19 +units=km", "the CRS has axes in kilometre, not metres"),
    (-5, "grid.crs = -5: an EPSG code is an integer >= 1"), (0, "grid.crs = 0: an EPSG code"),
    (32619.0, "grid.crs = 32619.0: expected a CRS string"),
])
def test_grid_crs_refused(doc, crs, shown):
    doc["grid"]["crs"] = crs
    with pytest.raises(ScenarioError) as err:
        parse_scenario(doc)
    assert str(err.value).startswith("grid.crs = ") and shown in str(err.value)


@pytest.mark.parametrize(("path", "value", "message"), [
    (("environments", 0, "detection"), 0.0, "environments[0].detection = 0.0: must be in (0, 1]"),
    (("environments", 1, "false_alarm"), 1.0, "environments[1].false_alarm = 1.0: must be in [0, 1)"),
    (("loss", "unsearched_weight"), -0.5, "loss.unsearched_weight = -0.5: must be in [0, 1)"),
    (("regions", "A3", 2), 1.5, "regions.A3[2] = 1.5: must be in [0, 1]"),
    (("missions", "search", "budget"), -1, "missions.search.budget = -1: must be in [0, 100000]"),
    (("loss", "over"), 0, "loss.over = 0: must be > 0"),
])
def test_range_messages_state_the_documented_range(doc, path, value, message):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(_set(copy.deepcopy(doc), path, value))
    assert str(err.value) == message


def test_files_that_are_not_scenarios_are_refused(tmp_path, capsys):
    """Bytes that are not UTF-8, and a directory, are refused with exit 2 and the reason; the same
    for a state file that is not UTF-8."""
    from search_planner.cli.main import main

    binary = tmp_path / "bin.yaml"
    binary.write_bytes(b"\xff\xfe\x00bad")
    for argv, shown in ((["inspect", str(binary)], "not UTF-8 text (byte 0xff at offset 0)"),
                        (["inspect", str(tmp_path)], "is a directory, not a scenario file"),
                        (["plan", "small", "--state", str(binary)], "state file")):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert shown in err and "Traceback" not in err


def test_mission_bounds_and_a_cap_above_the_budget(doc, capsys, tmp_path):
    """Budgets, caps and N-bar have upper bounds (so no table outgrows memory: exit 2, not a
    traceback); a visit cap above the budget is the budget, which changes no plan."""
    from search_planner.cli.main import main

    for path, value, shown in ((("missions", "search", "budget"), 10**10, "must be in [0, 100000]"),
                               (("missions", "search", "max_visits"), 101, "must be in [1, 100]"),
                               (("characterization_trials",), 10**9, "must be in [0, 1000000]")):
        with pytest.raises(ScenarioError, match=re.escape(shown)):
            parse_scenario(_set(copy.deepcopy(doc), path, value))
    small = yaml.safe_load(scenario_text("small"))  # budget 14: a cap of 14 still plans in a second
    capped = _set(copy.deepcopy(small), ("missions", "search", "max_visits"), 100)
    s = parse_scenario(capped)
    from search_planner.planning.planner import Planner

    assert s.mission("search").max_visits == 100  # as written (inspect's kmax)
    assert Planner(s).lanes("search").max_visits == s.mission("search").budget  # what the optimiser uses
    (tmp_path / "capped.yaml").write_text(yaml.safe_dump(capped))
    (tmp_path / "exact.yaml").write_text(yaml.safe_dump(
        _set(copy.deepcopy(small), ("missions", "search", "max_visits"), s.mission("search").budget)))
    plans = []
    for name in ("capped.yaml", "exact.yaml"):
        assert main(["plan", str(tmp_path / name), "--json"]) == 0
        plan = json.loads(capsys.readouterr().out)
        plan.pop("seconds")
        plans.append(plan)
    assert plans[0] == plans[1]
