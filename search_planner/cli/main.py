"""``search-planner`` command line (docs/cli.md). Every subcommand takes ``--json``."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from typing import Any

from search_planner.model.scenario import ScenarioError, load_scenario


class UsageError(ValueError):
    """A command-line value that is out of range; reported like a scenario error."""


def _emit(args: argparse.Namespace, payload: dict[str, Any], text: Callable[[], str]) -> None:
    if args.json:
        json.dump(payload, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(text())


def _cmd_inspect(args: argparse.Namespace) -> None:
    from search_planner.cli.inspect_report import format_inspection, inspect_scenario

    scenario = load_scenario(args.scenario)
    report = inspect_scenario(scenario)
    _emit(args, report, lambda: format_inspection(scenario, report))


def _cmd_plan(args: argparse.Namespace) -> None:
    from search_planner.cli.plan_report import format_plan
    from search_planner.planning.lanes import PlanError
    from search_planner.planning.planner import MethodError, Planner

    scenario = load_scenario(args.scenario)
    try:
        result = Planner(scenario).plan(args.vehicle, args.method, exact=args.exact)
    except (MethodError, PlanError) as exc:
        raise UsageError(f"--vehicle {args.vehicle} --method {args.method}: {exc}") from None
    _emit(args, result.to_json(), lambda: format_plan(scenario, result))


def _cmd_evaluate(args: argparse.Namespace) -> None:
    import time

    from search_planner.evaluation.monte_carlo import Evaluation
    from search_planner.evaluation.progress import ProgressBar
    from search_planner.evaluation.report import format_evaluation

    if args.trials < 1:
        raise UsageError(f"--trials = {args.trials}: must be >= 1")
    if args.jobs < 1:
        raise UsageError(f"--jobs = {args.jobs}: must be >= 1")
    if args.seed < 0:
        raise UsageError(f"--seed = {args.seed}: must be >= 0")
    start = time.perf_counter()
    scenario = load_scenario(args.scenario)
    evaluation = Evaluation(scenario, args.mode)
    progress = None if args.json or not ProgressBar.wanted() else ProgressBar(f"evaluate {args.mode}")
    result = evaluation.run(args.trials, args.seed, jobs=args.jobs, progress=progress)
    written = []
    if args.figures:
        from pathlib import Path

        from search_planner.evaluation.figures import evaluation_figures

        written = evaluation_figures(scenario, evaluation.paths, result, Path(args.figures))
    result.seconds = time.perf_counter() - start
    _emit(args, result.to_json(), lambda: format_evaluation(scenario, result, written))


def _bag_command(name: str) -> Callable[[argparse.Namespace], None]:
    def run(args: argparse.Namespace) -> None:
        import search_planner.cli.bag_commands as bag_commands
        from search_planner.io.bags import BagError

        try:
            payload, text = getattr(bag_commands, name)(args)
        except BagError as exc:
            raise UsageError(str(exc)) from None
        except ImportError as exc:
            raise UsageError(f"{name} needs ROS 2 (rclpy) installed: {exc}") from None
        _emit(args, payload, lambda: text)

    return run


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="search-planner",
        description="Plan AUV search and environment-characterization missions "
                    "(Yetkin, Lutz, Stilwell: Environmental Information Improves Robotic Search Performance).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help_: str, func: Callable[[argparse.Namespace], None],
                scenario: bool = True) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_, description=help_)
        if scenario:
            p.add_argument("scenario", metavar="SCENARIO",
                           help="a scenario YAML file or a packaged scenario's name (e.g. 'paper')")
        p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
        p.set_defaults(func=func)
        return p

    command("inspect", "show the model tables of a scenario: likelihoods, V_k, A_i(k), C_i(k), R_i(y), J(E)",
            _cmd_inspect)
    plan = command("plan", "plan a vehicle's path (the proven optimum of its objective)", _cmd_plan)
    plan.add_argument("--vehicle", choices=("search", "characterization", "combined"), default="search",
                      help="which mission to plan (default: search)")
    plan.add_argument("--method", choices=("proposed", "entropy", "lawnmower", "no-env"), default="proposed",
                      help="planning objective (default: proposed)")
    plan.add_argument("--exact", action="store_true",
                      help="characterization gain with exact Pbar (enumeration) instead of sampling")
    evaluate = command("evaluate", "Monte Carlo study of the planning methods (paper §VII)", _cmd_evaluate)
    evaluate.add_argument("--mode", choices=("separate", "combined"), required=True,
                          help="separate: characterization vehicle then search vehicle; combined: one vehicle")
    evaluate.add_argument("--trials", type=int, required=True, help="number of Monte Carlo trials")
    evaluate.add_argument("--seed", type=int, default=0, help="seed of the trials (default 0)")
    evaluate.add_argument("--jobs", type=int, default=1, help="worker processes (results do not depend on it)")
    evaluate.add_argument("--figures", metavar="DIR", help="write the paths, histograms and belief maps as PNGs")
    replay = command("replay", "rebuild the belief from a bag's detections without a ROS graph, and re-plan",
                     _bag_command("replay"), scenario=False)
    replay.add_argument("bag", metavar="BAG", help="a rosbag2 folder (MCAP or sqlite3)")
    replay.add_argument("--scenario", help="scenario file or packaged name (default: the one recorded in the bag)")
    replay.add_argument("--figures", metavar="DIR", help="write replay.png: final beliefs and the re-planned path")
    record = command("record", "record the mission topics of a running graph to a rosbag2 bag",
                     _bag_command("record"), scenario=False)
    record.add_argument("bag", metavar="BAG", help="the bag folder to create")
    record.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="storage format (mcap)")
    record.add_argument("--scenario", help="scenario to store in the bag (so replay needs no --scenario)")
    record.add_argument("--mode", choices=("separate", "combined"), default="separate", help="the mission's mode")
    record.add_argument("--duration", type=float, help="seconds to record (default: until Ctrl-C)")
    record.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                        help="ROS arguments, e.g. --ros-args -r __ns:=/auv1")
    play = command("play", "publish a bag's detections into a running graph at the recorded (or a scaled) rate",
                   _bag_command("play"), scenario=False)
    play.add_argument("bag", metavar="BAG", help="a rosbag2 folder")
    play.add_argument("--rate", type=float, default=1.0, help="speed-up of the recorded timing; 0: at once")
    play.add_argument("--wait", type=float, default=5.0, help="seconds to wait for subscribers")
    play.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                      help="ROS arguments, e.g. --ros-args -r __ns:=/auv1")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except (ScenarioError, UsageError) as exc:
        print(f"search-planner: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into head
        sys.stderr.close()
        return 0
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
