"""``evaluate`` on fleets (docs/fleets.md "Interfaces"): separate mode re-plans the fleet per trial on
the characterization beliefs; a one-vehicle fleet evaluates exactly as the single mission; combined
mode flies the combined mission as before; closed loop on a fleet is refused."""

import copy
import subprocess
import sys

import numpy as np
import yaml

from search_planner.evaluation.monte_carlo import Evaluation
from search_planner.evaluation.visit_beliefs import VisitBeliefs
from search_planner.model.scenario import parse_scenario
from search_planner.planning.fleet import optimise_fleet
from search_planner.planning.fleet_planner import fleet_missions
from search_planner.planning.objectives import search_values
from test.test_fleet_cli import DOC


def test_one_vehicle_fleet_evaluates_as_the_single_mission():
    single = copy.deepcopy(DOC)
    single["missions"]["search"] = {"budget": 9, "start": {"row": 0, "side": "west"}, "end": {"row": 0, "col": -1},
                                    "max_visits": 2}
    one = copy.deepcopy(DOC)
    one["missions"]["search"]["vehicles"] = [DOC["missions"]["search"]["vehicles"][1]]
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


def test_replan_pass_on_a_fleet_is_refused(tmp_path):
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(DOC))
    run = subprocess.run([sys.executable, "-m", "search_planner", "evaluate", str(path), "--mode", "separate",
                          "--trials", "2", "--replan", "pass"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 2 and "--replan pass on a fleet" in run.stderr and "Traceback" not in run.stderr
