"""``search-planner robustness``: the paper's orderings over random region layouts (docs/trade-studies.md)."""

from __future__ import annotations

import argparse

from search_planner.cli.common import (
    MAX_LAYOUTS,
    UsageError,
    add_command,
    at_least,
    at_most,
    check_study_counts,
    emit,
    output_folder,
)
from search_planner.cli.sweep_command import add_parallel_arguments, chunk_mapper, scenario_mapping


def run(args: argparse.Namespace) -> int:
    from search_planner.evaluation.monte_carlo import MODES, check_flown_missions
    from search_planner.evaluation.progress import ProgressBar
    from search_planner.evaluation.robustness import run_robustness
    from search_planner.evaluation.trade_report import format_robustness, write_robustness
    from search_planner.model.scenario import parse_scenario

    at_least(args.layouts, 1, "--layouts")
    at_most(args.layouts, MAX_LAYOUTS, "--layouts")
    check_study_counts(args)
    document, name, base_dir = scenario_mapping(args.scenario)
    scenario = parse_scenario(document, name, base_dir)  # a bad base scenario: exit 2 before any layout
    for mode in MODES:
        check_flown_missions(scenario, mode)
    if "regions" not in document or "layout" not in document:
        raise UsageError(f"scenario = {args.scenario!r}: robustness draws random region layouts, so the "
                         "scenario must give regions and layout (not environment_prior)")
    if len(document["regions"]) > scenario.rows * scenario.cols:
        raise UsageError(f"scenario = {args.scenario!r}: {len(document['regions'])} regions do not fit in a "
                         f"{scenario.rows}x{scenario.cols} grid (a random layout gives every region a cell)")
    out = output_folder(args.out, "--out")
    progress = None if args.json or not ProgressBar.wanted() else ProgressBar("robustness layouts")
    summary, per_layout = run_robustness(document, name, args.layouts, args.trials, args.seed,
                                         chunk_mapper(args.jobs, args.scheduler), progress)
    written = write_robustness(summary, per_layout, out) if out else []
    emit(args, {**summary, "per_layout": per_layout}, lambda: format_robustness(summary, args.trials, written))
    return 1 if summary["failed"] else 0


def register(sub: argparse._SubParsersAction) -> None:
    robustness = add_command(sub, "robustness", "how often the paper's orderings hold over random region layouts",
                             run)
    robustness.add_argument("--layouts", type=int, required=True, help="number of random layouts")
    robustness.add_argument("--trials", type=int, required=True, help="Monte Carlo trials per layout and mode")
    robustness.add_argument("--seed", type=int, default=0, help="seed of the layouts and their trials (default 0)")
    add_parallel_arguments(robustness)
    robustness.add_argument("--out", metavar="DIR", help="write robustness.json (every layout) and the plot there")
