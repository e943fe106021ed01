"""``search-planner plan``: one vehicle's proven-optimal path (docs/cli.md)."""

from __future__ import annotations

import argparse

from search_planner.cli.common import UsageError, add_command, emit
from search_planner.model.scenario import load_scenario


def run(args: argparse.Namespace) -> None:
    from search_planner.cli.plan_report import format_plan
    from search_planner.planning.base import PlanError
    from search_planner.planning.planner import MethodError, Planner

    scenario = load_scenario(args.scenario)
    try:
        result = Planner(scenario).plan(args.vehicle, args.method, exact=args.exact)
    except (MethodError, PlanError) as exc:
        raise UsageError(f"--vehicle {args.vehicle} --method {args.method}: {exc}") from None
    if args.geojson:
        from search_planner.cli.geo_output import write_geojson

        write_geojson(args.geojson, scenario, result, scenario.env_prior)
    emit(args, result.to_json(), lambda: format_plan(scenario, result))


def register(sub: argparse._SubParsersAction) -> None:
    plan = add_command(sub, "plan", "plan a vehicle's path (the proven optimum of its objective)", run)
    plan.add_argument("--vehicle", choices=("search", "characterization", "combined"), default="search",
                      help="which mission to plan (default: search)")
    plan.add_argument("--method", choices=("proposed", "entropy", "lawnmower", "no-env"), default="proposed",
                      help="planning objective (default: proposed)")
    plan.add_argument("--exact", action="store_true",
                      help="characterization gain with exact Pbar (enumeration) instead of sampling")
    plan.add_argument("--geojson", metavar="FILE",
                      help="also write the path and its measured cells as GeoJSON (lon/lat; needs grid.crs)")
