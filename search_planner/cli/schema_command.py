"""``search-planner schema scenario|state``: the JSON Schema of the scenario file
(docs/scenario-file.md "Editor set-up") or of the re-planning state file (docs/state-file.md)."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path
from typing import Any

from search_planner.cli.common import UsageError, add_command

JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"
# file -> the pydantic model that defines it (imported when asked for)
SCHEMAS = {"scenario": "search_planner.model.scenario_file:ScenarioFile",
           "state": "search_planner.io.mission_state:MissionStateFile"}


def json_schema(which: str) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of one of :data:`SCHEMAS`."""
    module, name = SCHEMAS[which].split(":")
    model = getattr(importlib.import_module(module), name)
    return {"$schema": JSON_SCHEMA_DIALECT, **model.model_json_schema()}


def schema_text(which: str) -> str:
    """The schema as the packaged ``.schema.json`` files hold it (sorted keys, 2-space indent)."""
    return json.dumps(json_schema(which), indent=2, sort_keys=True) + "\n"


def run(args: argparse.Namespace) -> None:
    text = schema_text(args.which)
    if args.output:
        try:
            Path(args.output).write_text(text)
        except OSError as exc:
            raise UsageError(f"--output {args.output}: cannot write ({exc.strerror or exc})") from None
    else:
        sys.stdout.write(text)


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "schema", "print the JSON Schema of a file the package reads", run, scenario=False)
    p.add_argument("which", choices=tuple(SCHEMAS), help="scenario (the scenario YAML) or state (a mission state file)")
    p.add_argument("--output", metavar="FILE", help="write the schema to FILE instead of stdout")
