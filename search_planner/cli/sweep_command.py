"""``search-planner sweep``: the Monte Carlo study over a grid of scenario edits (docs/trade-studies.md)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from search_planner.cli.common import UsageError, add_command, check_study_counts, emit, output_folder
from search_planner.model.scenario import ScenarioError, scenario_document


def scenario_mapping(source: str) -> tuple[dict[str, Any], str, Path]:
    """The scenario's YAML mapping, default name and base folder (model.scenario.scenario_document),
    refused with exit 2 unless the file is a mapping."""
    document, name, base_dir = scenario_document(source)
    if not isinstance(document, dict):
        raise ScenarioError(f"scenario = {source!r}: must be a mapping")
    return document, name, base_dir


def chunk_mapper(jobs: int, scheduler: str | None):
    """``mapper(func, chunks, progress=)`` on ``jobs`` local processes or the Dask cluster at ``scheduler``."""
    from search_planner.parallel import ClusterError, map_chunks

    def mapper(func, chunks, progress=None):
        try:
            return map_chunks(func, chunks, jobs=jobs, scheduler=scheduler, progress=progress)
        except ClusterError as exc:
            raise UsageError(f"--scheduler {scheduler}: {exc}") from None

    return mapper


def add_parallel_arguments(parser: argparse.ArgumentParser) -> None:
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=int, default=1, help="local worker processes (results do not depend on it)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask cluster (tcp://host:port)")


def run(args: argparse.Namespace) -> int:
    from search_planner.evaluation.progress import ProgressBar
    from search_planner.evaluation.sweep import SweepError, parse_axis, run_sweep, unflown_keys
    from search_planner.evaluation.trade_report import format_sweep, write_sweep

    check_study_counts(args)
    document, name, base_dir = scenario_mapping(args.scenario)
    out = output_folder(args.out, "--out")
    try:
        axes = [parse_axis(text) for text in args.set]
        progress = None if args.json or not ProgressBar.wanted() else ProgressBar(f"sweep {args.mode}")
        payload = run_sweep(document, name, axes, args.mode, args.trials, args.seed,
                            chunk_mapper(args.jobs, args.scheduler), progress, base_dir=base_dir)
    except SweepError as exc:
        raise UsageError(str(exc)) from None
    written = write_sweep(payload, [a.key for a in axes], args.mode, out) if out else []
    emit(args, payload, lambda: format_sweep(payload, args.mode, written))
    for key in unflown_keys(axes, args.mode):
        print(f"search-planner: warning: --set {key}: the {args.mode} mode does not fly "
              f"missions.{key.split('.')[1]}, so this edit changes no result", file=sys.stderr)
    failed = [p for p in payload["points"] if "error" in p]
    for point in failed:
        print(f"search-planner: sweep point {json.dumps(point['set'])} failed: {point['error']}", file=sys.stderr)
    return 1 if failed else 0


def register(sub: argparse._SubParsersAction) -> None:
    sweep = add_command(sub, "sweep", "the Monte Carlo study over a grid of scenario-file edits", run)
    sweep.add_argument("--mode", choices=("separate", "combined"), required=True,
                       help="separate: characterization vehicle then search vehicle; combined: one vehicle")
    sweep.add_argument("--set", action="append", required=True, metavar="KEY=V1,V2,...",
                       help="a dotted scenario key and its values (a single value for a list key sets every "
                            "entry); several --set make a grid")
    sweep.add_argument("--trials", type=int, required=True, help="Monte Carlo trials per point")
    sweep.add_argument("--seed", type=int, default=0, help="seed of every point's trials (default 0)")
    add_parallel_arguments(sweep)
    sweep.add_argument("--out", metavar="DIR", help="write sweep.csv, sweep.json and the plot there")
