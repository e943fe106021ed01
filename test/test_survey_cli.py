"""plan, evaluate (both modes, re-planning per pass), sweep and robustness on a scenario file with a
survey area (docs/survey-areas.md "A worked example"): no measurement off the area's runs."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from search_planner.model.scenario import load_scenario
from test.test_survey_area_scenario import worked_example


@pytest.fixture(scope="module")
def area_file(tmp_path_factory):
    doc = worked_example()
    doc["missions"]["characterization"]["budget"] = 9
    path = tmp_path_factory.mktemp("area") / "area.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _cli(*argv) -> dict:
    run = subprocess.run([sys.executable, "-m", "search_planner", *argv, "--json"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


@pytest.mark.parametrize("vehicle,method", [("search", "proposed"), ("combined", "lawnmower"),
                                            ("characterization", "proposed")])
def test_plan_measures_only_survey_cells_and_flies_home(area_file, vehicle, method):
    scenario = load_scenario(str(area_file))
    out = _cli("plan", str(area_file), "--vehicle", vehicle, "--method", method)
    survey = scenario.geometry.survey
    assert out["measured"] and all(survey[r, c] for r, c in out["measured"])
    assert out["positions"][-1] == [3, 5]  # the recovery cell
    assert out["cost"] == len(out["positions"]) <= scenario.mission(vehicle).budget


@pytest.mark.parametrize("mode", ["separate", "combined"])
@pytest.mark.parametrize("replan", ["never", "pass"])
def test_evaluate_on_an_area(area_file, mode, replan):
    out = _cli("evaluate", str(area_file), "--mode", mode, "--trials", "30", "--seed", "4", "--replan", replan)
    assert out["replan"] == replan
    methods = {"separate": ["proposed", "entropy", "none"], "combined": ["proposed", "entropy", "lawnmower", "no-env"]}
    for method in methods[mode]:
        assert np.isfinite(out["methods"][method]["error_mean"])


def test_sweep_and_robustness_on_an_area(area_file):
    sweep = _cli("sweep", str(area_file), "--mode", "combined", "--set", "missions.combined.budget=12,20",
                 "--trials", "20")
    assert [p["set"] for p in sweep["points"]] == [{"missions.combined.budget": 12}, {"missions.combined.budget": 20}]
    assert all(p["result"] is not None for p in sweep["points"])
    robustness = _cli("robustness", str(area_file), "--layouts", "2", "--trials", "10")
    assert robustness["layouts"] == 2 and robustness["failed"] == []
