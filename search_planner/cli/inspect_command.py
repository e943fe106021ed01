"""``search-planner inspect``: the model tables of a scenario (docs/cli.md)."""

from __future__ import annotations

import argparse

from search_planner.cli.common import add_command, emit
from search_planner.model.scenario import load_scenario


def run(args: argparse.Namespace) -> None:
    from search_planner.cli.inspect_report import format_inspection, inspect_scenario

    scenario = load_scenario(args.scenario)
    report = inspect_scenario(scenario)
    emit(args, report, lambda: format_inspection(scenario, report))


def register(sub: argparse._SubParsersAction) -> None:
    add_command(sub, "inspect", "show the model tables of a scenario: likelihoods, V_k, A_i(k), C_i(k), R_i(y), J(E)",
                run)
