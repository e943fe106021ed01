"""``search-planner plan``: one vehicle's proven-optimal path, or with ``--state`` the rest of a
mission in flight (docs/cli.md, docs/state-file.md)."""

from __future__ import annotations

import argparse

from search_planner.cli.common import UsageError, add_command, at_least, emit, output_folder
from search_planner.model.scenario import load_scenario


def run(args: argparse.Namespace) -> None:
    from search_planner.cli.plan_report import format_plan
    from search_planner.parallel import ClusterError
    from search_planner.planning.base import PlanError
    from search_planner.planning.plan_accuracy import mean_accuracy
    from search_planner.planning.planner import MethodError, Planner

    at_least(args.jobs, 1, "--jobs")
    scenario = load_scenario(args.scenario)
    figure = _figure_path(args.figure)
    state = evidence = None
    if args.state:
        from search_planner.io.mission_state import StateError, load_mission_state

        try:
            resolved = load_mission_state(args.state).resolve(scenario, args.vehicle)
        except StateError as exc:
            raise UsageError(f"--state {args.state}: {exc}") from None
        state, evidence = resolved.state, resolved.evidence
    fleet = bool(scenario.fleet) and args.vehicle == "search"
    if fleet and state is not None:
        raise UsageError(f"--state {args.state}: re-planning a fleet from a state file is not supported yet "
                         "(docs/fleets.md)")
    try:
        planner = Planner(scenario, jobs=args.jobs, scheduler=args.scheduler)
        if fleet:
            from search_planner.planning.fleet_planner import plan_fleet

            result = plan_fleet(planner, args.method)
        else:
            result = planner.plan(args.vehicle, args.method, exact=args.exact, state=state, evidence=evidence)
    except ClusterError as exc:
        raise UsageError(str(exc)) from None
    except (MethodError, PlanError) as exc:
        where = f" --state {args.state}" if args.state else ""
        raise UsageError(f"--vehicle {args.vehicle} --method {args.method}{where}: {exc}") from None
    if args.geojson:
        from search_planner.cli.geo_output import write_geojson

        write_geojson(args.geojson, scenario, result, scenario.env_prior, evidence)
    accuracy = mean_accuracy(scenario, result, scenario.env_prior, planner.model, evidence)
    if figure:
        from search_planner.evaluation.figures import plot_fleet, plot_plan

        (plot_fleet if fleet else plot_plan)(scenario, result, figure, accuracy)
    emit(args, plan_json(scenario, result, accuracy), lambda: format_plan(scenario, result, accuracy))


def plan_json(scenario, result, accuracy) -> dict:
    """The ``plan --json`` object: the plan, its length (and duration) and its mean cell accuracies."""
    from search_planner.model.units import units_json

    return {**result.to_json(), **units_json(scenario, result.cost),
            "mean_cell_accuracy": None if accuracy is None else accuracy.area,
            "mean_searched_cell_accuracy": None if accuracy is None else accuracy.searched}


def _figure_path(value: str | None):
    """``--figure FILE`` (``.png`` added when it has no suffix), its folder checked before planning."""
    if value is None:
        return None
    from pathlib import Path

    path = Path(value) if Path(value).suffix else Path(value).with_suffix(".png")
    output_folder(str(path.parent), "--figure")
    return path


def register(sub: argparse._SubParsersAction) -> None:
    plan = add_command(sub, "plan", "plan a vehicle's path (the proven optimum of its objective)", run)
    plan.add_argument("--vehicle", choices=("search", "characterization", "combined"), default="search",
                      help="which mission to plan (default: search)")
    plan.add_argument("--method", choices=("proposed", "entropy", "lawnmower", "no-env", "calibrated"),
                      default="proposed",
                      help="planning objective (default: proposed)")
    plan.add_argument("--exact", action="store_true",
                      help="characterization gain with exact Pbar (enumeration) instead of sampling")
    plan.add_argument("--jobs", type=int, default=1,
                      help="processes for the characterization gain's sampled Pbar (results do not depend on it)")
    plan.add_argument("--scheduler", metavar="ADDRESS",
                      help="sample Pbar on the Dask cluster at ADDRESS, e.g. tcp://10.0.0.5:8786 (docs/cluster.md; "
                           "results as with --jobs 1)")
    plan.add_argument("--state", metavar="STATE.yaml",
                      help="re-plan a mission in flight: the rest of the mission from this state file "
                           "(position, moves used, detections so far; docs/state-file.md)")
    plan.add_argument("--figure", metavar="FILE",
                      help="also draw the path over the prior's most likely seabed types (PNG)")
    plan.add_argument("--geojson", metavar="FILE",
                      help="also write the path and its measured cells as GeoJSON (lon/lat; needs grid.crs)")
