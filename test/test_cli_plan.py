"""``search-planner plan`` (docs/cli.md), checked against ``inspect``'s tables and the motion rules."""

import json
import math
import subprocess
import sys
from collections import Counter

import pytest

from search_planner.cli.main import main


def run_json(capsys, *argv):
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize(("vehicle", "table"), [("search", "cell_accuracy"), ("combined", "combined_accuracy")])
def test_plan_objective_matches_inspect(capsys, vehicle, table):
    tables = run_json(capsys, "inspect", "paper")
    plan = run_json(capsys, "plan", "paper", "--vehicle", vehicle)
    assert set(plan) == {"positions", "measured", "cost", "objective", "optimal", "seconds", "length_m",
                         "mean_cell_accuracy", "mean_searched_cell_accuracy"}
    assert plan["optimal"] is True
    assert plan["cost"] == len(plan["positions"]) <= 60
    visits = Counter(tuple(c) for c in plan["measured"])
    assert max(visits.values()) <= 3
    expected = sum(math.log(tables[table][r * 10 + c][visits.get((r, c), 0)]) for r in range(10) for c in range(10))
    assert plan["objective"] == pytest.approx(expected, abs=1e-9)
    # every measured cell is a position inside the grid; outside positions are lane cells
    inside = [tuple(p) for p in plan["positions"] if 0 <= p[1] < 10]
    assert Counter(inside) == visits
    assert all(p[1] in (-1, 10) for p in plan["positions"] if not 0 <= p[1] < 10)


def test_paper_facts_of_the_reconstructed_layout(capsys):
    """docs/scenarios.md: the facts the paper states about its (unpublished) layout."""
    from search_planner.model.scenario import load_scenario

    regions = load_scenario("paper").region_names

    def visited(vehicle, method):
        plan = run_json(capsys, "plan", "paper", "--vehicle", vehicle, "--method", method)
        return [regions[r * 10 + c] for r, c in plan["measured"]], plan

    lawn, lawn_plan = visited("combined", "lawnmower")
    assert lawn[0] == "A1" and lawn_plan["optimal"] is False
    char_prop, _ = visited("characterization", "proposed")
    char_ent, _ = visited("characterization", "entropy")
    assert "A1" not in char_prop and "A1" not in char_ent
    assert "A3" in char_ent and "A3" not in char_prop
    _, combined = visited("combined", "proposed")
    _, no_env = visited("combined", "no-env")
    assert combined["positions"] == no_env["positions"]
    search = {tuple(c) for c in visited("search", "proposed")[1]["measured"]}
    characterized = {tuple(c) for c in run_json(capsys, "plan", "paper", "--vehicle", "characterization")["measured"]}
    assert characterized <= search  # it characterizes where the search will go


def test_plan_text_and_errors():
    run = subprocess.run([sys.executable, "-m", "search_planner", "plan", "small", "--vehicle", "combined"],
                         capture_output=True, text=True)
    assert run.returncode == 0 and "pass 1" in run.stdout and "proven optimal" in run.stdout
    run = subprocess.run([sys.executable, "-m", "search_planner", "plan", "small", "--method", "entropy"],
                         capture_output=True, text=True)
    assert run.returncode == 2 and "not defined for the 'search' vehicle" in run.stderr
    assert "Traceback" not in run.stderr
    run = subprocess.run([sys.executable, "-m", "search_planner", "plan", "--help"], capture_output=True, text=True)
    assert run.returncode == 0 and "--vehicle" in run.stdout


def test_infeasible_budget_is_a_clear_error(tmp_path):
    from pathlib import Path

    import yaml

    doc = yaml.safe_load((Path(__file__).resolve().parents[1] / "search_planner/scenarios/small.yaml").read_text())
    doc["missions"]["search"]["budget"] = 0
    path = tmp_path / "zero.yaml"
    path.write_text(yaml.safe_dump(doc))
    run = subprocess.run([sys.executable, "-m", "search_planner", "plan", str(path), "--json"],
                         capture_output=True, text=True)
    assert run.returncode == 2 and "budget 0 is too small" in run.stderr and run.stdout == ""


def test_jobs_spread_sampled_pbar_with_the_same_plan(capsys):
    """``--jobs 2`` samples P̄ on two processes: the same characterization plan as ``--jobs 1``."""
    one = run_json(capsys, "plan", "paper", "--vehicle", "characterization", "--jobs", "1")
    two = run_json(capsys, "plan", "paper", "--vehicle", "characterization", "--jobs", "2")
    assert (one["objective"], one["measured"]) == (two["objective"], two["measured"])
    run = subprocess.run([sys.executable, "-m", "search_planner", "plan", "small", "--jobs", "0"],
                         capture_output=True, text=True)
    assert run.returncode == 2 and "--jobs = 0: must be >= 1" in run.stderr and "Traceback" not in run.stderr
