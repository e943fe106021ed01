"""``search-planner`` command line (SPEC §8). Every subcommand takes ``--json``."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from typing import Any

from .scenario import ScenarioError, load_scenario


class UsageError(ValueError):
    """A command-line value that is out of range; reported like a scenario error."""


def _emit(args: argparse.Namespace, payload: dict[str, Any], text: Callable[[], str]) -> None:
    if args.json:
        json.dump(payload, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(text())


def _cmd_inspect(args: argparse.Namespace) -> None:
    from .inspect_report import format_inspection, inspect_scenario

    scenario = load_scenario(args.scenario)
    report = inspect_scenario(scenario)
    _emit(args, report, lambda: format_inspection(scenario, report))


def _cmd_plan(args: argparse.Namespace) -> None:
    from .lanes import PlanError
    from .plan_report import format_plan
    from .planning import MethodError, Planner

    scenario = load_scenario(args.scenario)
    try:
        result = Planner(scenario).plan(args.vehicle, args.method, exact=args.exact)
    except (MethodError, PlanError) as exc:
        raise UsageError(f"--vehicle {args.vehicle} --method {args.method}: {exc}") from None
    _emit(args, result.to_json(), lambda: format_plan(scenario, result))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="search-planner",
        description="Plan AUV search and environment-characterization missions "
                    "(Yetkin, Lutz, Stilwell: Environmental Information Improves Robotic Search Performance).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help_: str, func: Callable[[argparse.Namespace], None]) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_, description=help_)
        p.add_argument("scenario", metavar="SCENARIO",
                       help="a scenario YAML file or a packaged scenario's name (e.g. 'paper')")
        p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
        p.set_defaults(func=func)
        return p

    command("inspect", "show the model tables of a scenario: likelihoods, V_k, A_i(k), C_i(k), R_i(y), J(E)",
            _cmd_inspect)
    plan = command("plan", "plan a vehicle's path (exact optimum of its objective, SPEC §5)", _cmd_plan)
    plan.add_argument("--vehicle", choices=("search", "characterization", "combined"), default="search",
                      help="which mission to plan (default: search)")
    plan.add_argument("--method", choices=("proposed", "entropy", "lawnmower", "no-env"), default="proposed",
                      help="planning objective (default: proposed)")
    plan.add_argument("--exact", action="store_true",
                      help="characterization gain with exact Pbar (enumeration) instead of sampling")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except (ScenarioError, UsageError) as exc:
        print(f"search-planner: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
