"""``search-planner schema scenario``: the JSON Schema of the scenario file (docs/scenario-file.md "Editor set-up")."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from search_planner.cli.common import add_command
from search_planner.model.scenario_file import ScenarioFile

JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"
SCHEMAS = {"scenario": ScenarioFile}


def json_schema(which: str) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of one of :data:`SCHEMAS`."""
    return {"$schema": JSON_SCHEMA_DIALECT, **SCHEMAS[which].model_json_schema()}


def schema_text(which: str) -> str:
    """The schema as the packaged ``.schema.json`` files hold it (sorted keys, 2-space indent)."""
    return json.dumps(json_schema(which), indent=2, sort_keys=True) + "\n"


def run(args: argparse.Namespace) -> None:
    text = schema_text(args.which)
    if args.output:
        Path(args.output).write_text(text)
    else:
        sys.stdout.write(text)


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "schema", "print the JSON Schema of a file the package reads", run, scenario=False)
    p.add_argument("which", choices=tuple(SCHEMAS), help="which file: scenario")
    p.add_argument("--output", metavar="FILE", help="write the schema to FILE instead of stdout")
