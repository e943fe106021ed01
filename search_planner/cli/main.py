"""``search-planner`` command line (docs/cli.md): one module per subcommand, each with ``register``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from search_planner.cli import (
    bag_commands,
    evaluate_command,
    graph_commands,
    inspect_command,
    plan_command,
    robustness_command,
    schema_command,
    sweep_command,
)
from search_planner.cli.common import UsageError
from search_planner.model.scenario import ScenarioError

COMMANDS = (inspect_command, plan_command, evaluate_command, sweep_command, robustness_command, bag_commands,
            schema_command, graph_commands)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="search-planner",
        description="Plan AUV search and environment-characterization missions "
                    "(Yetkin, Lutz, Stilwell: Environmental Information Improves Robotic Search Performance).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.register(sub)
    return parser


PATH_OPTIONS = ("state", "geojson", "geotiff", "figures", "out", "output", "scenario")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        for option in PATH_OPTIONS:  # an empty "$VAR" must not read as "option not given"
            if getattr(args, option, None) == "":
                raise UsageError(f"{option} = '': an empty path")
        status = args.func(args)
    except (ScenarioError, UsageError) as exc:
        print(f"search-planner: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError:  # numpy's _ArrayMemoryError too: the tables of a very large mission
        print("search-planner: error: not enough memory for this scenario's tables: lower the budget, max_visits, "
              "characterization_trials or --trials", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into head
        sys.stderr.close()
        return 0
    return status or 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
