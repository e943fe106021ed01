"""``search-planner evaluate``: the Monte Carlo study of the planning methods (docs/evaluation.md)."""

from __future__ import annotations

import argparse
import time

from search_planner.cli.common import UsageError, add_command, check_study_counts, emit, output_folder
from search_planner.model.scenario import load_scenario


def run(args: argparse.Namespace) -> None:
    from search_planner.evaluation.monte_carlo import Evaluation, check_flown_missions
    from search_planner.evaluation.progress import ProgressBar
    from search_planner.evaluation.report import format_evaluation
    from search_planner.parallel import ClusterError

    check_study_counts(args)
    figures = output_folder(args.figures, "--figures")
    start = time.perf_counter()
    scenario = load_scenario(args.scenario)
    check_flown_missions(scenario, args.mode)
    evaluation = Evaluation(scenario, args.mode, replan=args.replan)
    label = f"evaluate {args.mode}" + (" --replan pass" if args.replan == "pass" else "")
    progress = None if args.json or not ProgressBar.wanted() else ProgressBar(label)
    try:
        result = evaluation.run(args.trials, args.seed, jobs=args.jobs, progress=progress, scheduler=args.scheduler)
    except ClusterError as exc:
        raise UsageError(str(exc)) from None
    written = []
    if figures:
        from search_planner.evaluation.figures import evaluation_figures

        written = evaluation_figures(scenario, evaluation.paths, result, figures)
    result.seconds = time.perf_counter() - start
    emit(args, result.to_json(), lambda: format_evaluation(scenario, result, written))


def register(sub: argparse._SubParsersAction) -> None:
    evaluate = add_command(sub, "evaluate", "Monte Carlo study of the planning methods (paper §VII)", run)
    evaluate.add_argument("--mode", choices=("separate", "combined"), required=True,
                          help="separate: characterization vehicle then search vehicle; combined: one vehicle")
    evaluate.add_argument("--trials", type=int, required=True, help="number of Monte Carlo trials")
    evaluate.add_argument("--seed", type=int, default=0, help="seed of the trials (default 0)")
    evaluate.add_argument("--jobs", type=int, default=1, help="worker processes (results do not depend on it)")
    evaluate.add_argument("--replan", choices=("never", "pass"), default="never",
                          help="never: paths planned before the mission (default); pass: every optimising "
                               "vehicle re-plans the rest of its mission after each completed pass, on all "
                               "measurements so far (docs/replanning.md)")
    evaluate.add_argument("--scheduler", metavar="ADDRESS",
                          help="run the trials on the Dask cluster at ADDRESS, e.g. tcp://10.0.0.5:8786 "
                               "(docs/cluster.md; results as with --jobs 1)")
    evaluate.add_argument("--figures", metavar="DIR", help="write the paths, histograms and belief maps as PNGs")
