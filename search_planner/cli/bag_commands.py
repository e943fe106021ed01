"""``search-planner record | replay | play``: recording, offline replay and live replay of mission bags."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from search_planner.cli.common import UsageError, add_command, emit, output_folder
from search_planner.model.scenario import load_scenario

if TYPE_CHECKING:
    from search_planner.io.bags import ReplayResult


def replay(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    from search_planner.io.bags import replay_bag

    figures = output_folder(args.figures, "--figures")
    if not Path(args.bag).exists():  # before looking for the scenario recorded in it
        raise UsageError(f"bag {args.bag}: does not exist")
    scenario = load_scenario(args.scenario) if args.scenario else None
    from search_planner.evaluation.progress import ProgressBar

    progress = ProgressBar("re-planning the recorded paths") if ProgressBar.wanted() else None
    result = replay_bag(args.bag, scenario, progress=progress)
    if figures:
        from search_planner.evaluation.figures import plot_mission

        plot_mission(result.scenario, result.state.environment(), result.state.objects(), result.truth,
                     {"search, planned on the final belief": result.search_plan}, figures / "replay.png",
                     flown=result.tracks or None, title=f"replay of {Path(args.bag).name}",
                     accuracy=result.accuracy)
    if args.geojson or args.geotiff:
        from search_planner.cli.geo_output import write_geojson, write_geotiffs

        if args.geojson:
            write_geojson(args.geojson, result.scenario, result.search_plan, result.state.environment())
        if args.geotiff:
            write_geotiffs(args.geotiff, result.scenario, result.state.environment(), result.state.objects())
    return result.to_json(), format_replay(args.bag, result)


def format_replay(bag: str, result: ReplayResult) -> str:
    s, state, plan = result.scenario, result.state, result.search_plan
    certainty = state.object_certainty()
    lines = [f"replay of {bag} on scenario {s.name}: {state.counters.applied} detections applied, "
             f"{state.counters.dropped} dropped",
             f"final belief: mean object certainty {certainty.mean():.4f} (prior {s.object_prior.max():.4f}), "
             f"cells with a detection {int((state.evidence.log_lik_z != 0).any(axis=(1, 2)).sum())}",
             f"search plan on the final belief: cost {plan.cost}, objective {plan.objective:.6f}, "
             f"{len(plan.measured)} measurements"]
    if result.accuracy is not None:
        a = result.accuracy.to_json()
        lines.append(f"with the recorded ground truth, over the {a['searched_cells']} searched cells: anticipated "
                     f"accuracy {a['mean_anticipated_cell_accuracy']:.4f} a cell (log sum {a['anticipated_log']:.4f}),"
                     f" actual {a['mean_actual_cell_accuracy']:.4f} (log sum {a['actual_log']:.4f}), error "
                     f"{a['error']:.4f}")
    else:
        lines.append("no ground truth in the bag (ground_truth/environment): actual accuracy not known")
    for vehicle, track in result.tracks.items():
        mission = s.mission(result.search_plan.vehicle if vehicle == "search" else vehicle)  # search or combined
        start = (mission.start_row, -1 if mission.start_side == "west" else s.cols)
        if track[0] != start:
            lines.append(f"note: the {vehicle} track starts at {track[0]}, not at the mission start {start}: the "
                         "recording began late (its first poses, and the evidence then, are missing), so the "
                         "first re-plans may differ")
    paths = result.recorded_paths
    same = sum(p.matches for p in paths)
    lines.append(f"recorded paths: {len(paths)}, re-planned from the vehicle's state and the evidence of the moment: "
                 f"{same} the same, {len(paths) - same} different")
    shown = paths if len(paths) <= MAX_LISTED else [p for p in paths if not p.matches][:MAX_LISTED]
    for path in shown:
        lines.append(f"  {path.topic} at {path.stamp:.3f} s: {len(path.measured)} measured cells; re-planned: "
                     f"{'the same' if path.matches else 'DIFFERENT'}")
    if len(shown) < len(paths) - same:
        lines.append(f"  ... {len(paths) - same - len(shown)} more different (all in --json)")
    return "\n".join(lines)


MAX_LISTED = 20  # recorded paths listed one a line; past that only the different ones


def record(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    from search_planner.nodes.bag_tools import record_bag

    return record_bag(args)


def play(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    from search_planner.nodes.bag_tools import play_bag

    return play_bag(args)


Handler = Callable[[argparse.Namespace], tuple[dict[str, Any], str]]


def _command(handler: Handler) -> Callable[[argparse.Namespace], None]:
    def run(args: argparse.Namespace) -> None:
        from search_planner.io.bags import BagError

        try:
            payload, text = handler(args)
        except BagError as exc:
            raise UsageError(str(exc)) from None
        except ImportError as exc:
            raise UsageError(f"{handler.__name__} needs ROS 2 (rclpy) installed: {exc}") from None
        emit(args, payload, lambda: text)

    return run


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "replay", "rebuild the belief from a bag's detections without a ROS graph, and re-plan",
                    _command(replay), scenario=False)
    p.add_argument("bag", metavar="BAG", help="a rosbag2 folder (MCAP or sqlite3)")
    p.add_argument("--scenario", help="scenario file or packaged name (default: the one recorded in the bag)")
    p.add_argument("--figures", metavar="DIR", help="write replay.png: final beliefs and the re-planned path")
    p.add_argument("--geojson", metavar="FILE",
                   help="write the re-planned search path and its cells as GeoJSON (lon/lat; needs grid.crs)")
    p.add_argument("--geotiff", metavar="DIR",
                   help="write the final belief as GeoTIFFs in the scenario's CRS (needs grid.crs)")
    p = add_command(sub, "record", "record the mission topics of a running graph to a rosbag2 bag",
                    _command(record), scenario=False)
    p.add_argument("bag", metavar="BAG", help="the bag folder to create")
    p.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="storage format (mcap)")
    p.add_argument("--scenario", help="scenario to store in the bag (so replay needs no --scenario)")
    p.add_argument("--mode", choices=("separate", "combined"), default="separate", help="the mission's mode")
    p.add_argument("--duration", type=float, help="seconds to record (default: until Ctrl-C)")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                   help="ROS arguments, e.g. --ros-args -r __ns:=/auv1")
    p = add_command(sub, "play", "publish a bag's detections into a running graph at the recorded (or a scaled) rate",
                    _command(play), scenario=False)
    p.add_argument("bag", metavar="BAG", help="a rosbag2 folder")
    p.add_argument("--rate", type=float, default=1.0, help="speed-up of the recorded timing; 0: at once")
    p.add_argument("--wait", type=float, default=5.0, help="seconds to wait for subscribers")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                   help="ROS arguments, e.g. --ros-args -r __ns:=/auv1")
