"""``search-planner robustness``: the paper's orderings over random region layouts (docs/trade-studies.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from search_planner.cli.common import add_command, at_least, emit
from search_planner.cli.sweep_command import add_parallel_arguments, chunk_mapper, scenario_document


def run(args: argparse.Namespace) -> int:
    from search_planner.evaluation.progress import ProgressBar
    from search_planner.evaluation.robustness import run_robustness
    from search_planner.evaluation.trade_report import format_robustness, write_robustness
    from search_planner.model.scenario import parse_scenario

    at_least(args.layouts, 1, "--layouts")
    at_least(args.trials, 1, "--trials")
    at_least(args.jobs, 1, "--jobs")
    at_least(args.seed, 0, "--seed")
    document, name = scenario_document(args.scenario)
    parse_scenario(document, name)  # a bad base scenario: exit 2 before any layout
    progress = None if args.json or not ProgressBar.wanted() else ProgressBar("robustness layouts")
    summary, per_layout = run_robustness(document, name, args.layouts, args.trials, args.seed,
                                         chunk_mapper(args.jobs, args.scheduler), progress)
    written = write_robustness(summary, per_layout, Path(args.out)) if args.out else []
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
