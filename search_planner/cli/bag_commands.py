"""``search-planner record | replay | play``: recording, offline replay and live replay of mission bags."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from search_planner.io.bags import ReplayResult, replay_bag
from search_planner.model.scenario import load_scenario


def replay(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    scenario = load_scenario(args.scenario) if args.scenario else None
    result = replay_bag(args.bag, scenario)
    if args.figures:
        from search_planner.evaluation.figures import plot_mission

        plot_mission(result.scenario, result.state.environment(), result.state.objects(), None,
                     {"search (re-planned)": result.search_plan}, Path(args.figures) / "replay.png")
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
    for path in result.recorded_paths:
        lines.append(f"recorded {path.topic}: {len(path.measured)} measured cells; re-planned at that point: "
                     f"{'identical' if path.matches else 'DIFFERENT'}")
    return "\n".join(lines)


def record(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    from search_planner.nodes.bag_tools import record_bag

    return record_bag(args)


def play(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    from search_planner.nodes.bag_tools import play_bag

    return play_bag(args)
