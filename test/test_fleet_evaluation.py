"""``evaluate`` on fleets (docs/fleets.md "Interfaces"): separate mode re-plans the fleet per trial on
the characterization beliefs; a one-vehicle fleet evaluates exactly as the single mission; combined
mode flies the combined mission as before; with --replan pass each vehicle re-plans within its band."""

import copy
import json
import subprocess
import sys

import numpy as np
import yaml

from search_planner.evaluation.fleet_flight import fly_fleet_replanning
from search_planner.evaluation.monte_carlo import Evaluation
from search_planner.evaluation.visit_beliefs import VisitBeliefs
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import parse_scenario
from search_planner.planning.fleet import optimise_fleet
from search_planner.planning.fleet_planner import fleet_missions
from search_planner.planning.objectives import search_values
from search_planner.planning.planner import Planner
from test.test_fleet_cli import DOC


def _single_and_one_vehicle() -> tuple[dict, dict]:
    """DOC's vehicle south as the single search mission, and as a one-vehicle fleet."""
    single = copy.deepcopy(DOC)
    single["missions"]["search"] = {"budget": 9, "start": {"row": 0, "side": "west"}, "end": {"row": 0, "col": -1},
                                    "max_visits": 2}
    one = copy.deepcopy(DOC)
    one["missions"]["search"]["vehicles"] = [DOC["missions"]["search"]["vehicles"][1]]
    return single, one


def test_one_vehicle_fleet_evaluates_as_the_single_mission():
    single, one = _single_and_one_vehicle()
    for mode in ("separate", "combined"):
        a = Evaluation(parse_scenario(single), mode).run(4, 3)
        b = Evaluation(parse_scenario(one), mode).run(4, 3)
        for method in a.error:
            assert np.array_equal(a.error[method], b.error[method]) and np.array_equal(a.performance[method],
                                                                                     b.performance[method])


def test_separate_mode_replans_the_fleet_on_each_trials_beliefs():
    scenario = parse_scenario(DOC)
    evaluation = Evaluation(scenario, "separate", methods=("proposed",))
    truth, tables = evaluation.draws(0, 5)
    beliefs = VisitBeliefs.of(scenario, tables)
    counts, *_ = evaluation.fly(tables, truth, "proposed", 0, 5, beliefs)
    env_counts = evaluation.counts["proposed"]
    belief = beliefs.environment_belief(env_counts)
    values = search_values(evaluation.planner.model, belief, 2).reshape(4, 3, 3)
    plan = optimise_fleet([n for n, _ in scenario.fleet], fleet_missions(scenario), values)
    assert np.array_equal(counts, plan.visit_counts().ravel())
    assert counts.sum() > 0


def test_replan_pass_one_vehicle_fleet_is_the_single_mission():
    single, one = _single_and_one_vehicle()
    a = Evaluation(parse_scenario(single), "separate", replan="pass").run(3, 2)
    b = Evaluation(parse_scenario(one), "separate", replan="pass").run(3, 2)
    for method in a.error:
        assert np.array_equal(a.error[method], b.error[method])
        assert np.array_equal(a.performance[method], b.performance[method])


def test_replan_pass_each_vehicle_stays_in_its_band():
    scenario = parse_scenario(DOC)
    planner = Planner(scenario)
    evaluation = Evaluation(scenario, "separate", planner, replan="pass", methods=("none",))
    plan = evaluation.paths["none"]
    bands = {v.name: v.band for v in plan.fleet.vehicles}
    for index in range(4):
        truth, tables = evaluation.draws(index, 11)
        evidence = CellEvidence.empty(scenario)
        moves = fly_fleet_replanning(planner, plan, "proposed", evidence, tables)
        visits = evidence.search_visits.reshape(4, 3)
        inside = np.zeros(4, bool)
        for band in bands.values():
            if band is not None:
                inside[band[0]: band[1] + 1] = True
        assert visits[~inside].sum() == 0 and visits.max() <= 2  # only bands are measured, the cap holds
        assert all(m <= budget for m, budget in zip(moves, (7, 9, 2), strict=True))
        # the z of each visit is the pre-drawn one: the evidence's likelihood is that of those z's
        assert visits.sum() > 0


def test_cli_evaluate_replan_pass_on_a_fleet(tmp_path):
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(DOC))
    run = subprocess.run([sys.executable, "-m", "search_planner", "evaluate", str(path), "--mode", "separate",
                          "--trials", "2", "--replan", "pass", "--json"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["replan"] == "pass" and out["trials"] == 2
