"""The published JSON Schema of the scenario file: up to date, printed by the CLI, and agreeing
with the parser on valid and invalid files."""

import copy
import json
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest
import yaml

from search_planner.cli.schema_command import schema_text
from search_planner.model.scenario import ScenarioError, packaged_scenarios, parse_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "search_planner" / "scenarios"
PACKAGED_SCHEMA = SCENARIOS / "scenario.schema.json"


def validator():
    schema = json.loads(PACKAGED_SCHEMA.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_packaged_schema_is_up_to_date():
    assert PACKAGED_SCHEMA.read_text() == schema_text("scenario"), (
        "regenerate: search-planner schema scenario --output search_planner/scenarios/scenario.schema.json")


def test_cli_prints_the_schema():
    run = subprocess.run([sys.executable, "-m", "search_planner", "schema", "scenario"], capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 0 and run.stderr == ""
    assert json.loads(run.stdout) == json.loads(PACKAGED_SCHEMA.read_text())


@pytest.mark.parametrize("name", packaged_scenarios())
def test_packaged_scenarios_carry_the_schema_comment_and_validate(name):
    text = (SCENARIOS / f"{name}.yaml").read_text()
    assert text.splitlines()[0] == "# yaml-language-server: $schema=./scenario.schema.json"
    validator().validate(yaml.safe_load(text))


@pytest.mark.parametrize(("path", "value"), [
    (("missions", "search", "budget"), -1),
    (("missions", "search", "budget"), 60.5),
    (("environments", 0, "detection"), 0.0),
    (("environments", 1, "false_alarm"), 1.0),
    (("grid", "rows"), True),
    (("grid", "depth"), 3),
    (("missions", "search", "start", "side"), "north"),
    (("regions", "A2", 0), 1.2),
    (("environment_prior",), {"tif": "x.tif"}),
    (("grid", "crs"), [32619]),
    (("grid", "crs"), -5),
    (("grid", "crs"), 0),
    (("grid", "rotation"), 400.0),
    (("area",), {"exterior": [[0.0, 0.0], [1.0, 1.0]]}),
    (("area",), {"points": [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]}),
    (("no_go",), {"exterior": [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]}),
    (("missions", "search", "end"), {"row": 0, "col": -2}),
    (("missions", "search", "end"), {"row": 0}),
])
def test_schema_and_parser_both_refuse(path, value):
    doc = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    bad = copy.deepcopy(doc)
    node = bad
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    assert list(validator().iter_errors(bad)), "the schema accepts it"
    with pytest.raises(ScenarioError):
        parse_scenario(bad)


def test_state_schema_agrees_with_the_state_parser():
    from search_planner.cli.schema_command import json_schema
    from search_planner.io.mission_state import StateError, parse_mission_state

    schema = json_schema("state")
    jsonschema.Draft202012Validator.check_schema(schema)
    check = jsonschema.Draft202012Validator(schema)
    good = {"used": 12, "position": {"row": 2, "col": 3, "heading": "east"},
            "detections": [{"row": 2, "col": 3, "sensor": "search", "value": 1}]}
    check.validate(good)
    parse_mission_state(good)
    for bad in ({**good, "used": "12"}, {**good, "used": -1}, {**good, "colour": 1},
                {**good, "detections": [{"row": 2, "col": 3, "sensor": "sonar", "value": 1}]},
                {**good, "detections": [{"row": 2, "col": 3, "sensor": "search", "value": -1}]}):
        assert list(check.iter_errors(bad))
        with pytest.raises(StateError):
            parse_mission_state(bad)


@pytest.mark.parametrize("target", ["missing/schema.json", "."])
def test_schema_output_that_cannot_be_written_is_refused(tmp_path, target):
    out = tmp_path / target  # a folder that does not exist; a directory
    run = subprocess.run([sys.executable, "-m", "search_planner", "schema", "state", "--output", str(out)],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert run.stderr.count("\n") == 1 and f"--output {out}: cannot write" in run.stderr
    assert run.stdout == ""
