"""The expected forecast error ``E_i(k)`` of the calibrated method (docs/model.md "Expected
forecast error"): against plain enumeration of measurement sequences and truths, and against a
Monte Carlo estimate scored with the study's own estimators (``monte_carlo.accuracies``)."""

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from search_planner.evaluation.monte_carlo import Evaluation, accuracies
from search_planner.evaluation.simulation import Truth
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import ScenarioError, load_scenario, parse_scenario, scenario_text
from search_planner.planning.planner import Planner
from test.reference import bayes_estimate, lik, z_range

FLOOR = 1e-12


def reference_error(s, prior_env, past_z, past_y, k, combined, moment="abs"):
    """E|log â − log a| (``moment`` "signed": E[log â − log a], "square": E[(log â − log a)²]) by
    loops over the truth (x, e) and every z- and y-sequence of ``k`` visits, given the past
    measurements ``past_z``, ``past_y`` of the cell; 0 for a cell never searched."""
    if not past_z and k == 0:
        return 0.0
    xs, ws = range(s.max_count + 1), range(s.n_env)
    d, f, a = s.detection, s.false_alarm, s.env_sensor

    def lz(zs, x, j):
        return math.prod(lik(z, x, d[j], f[j]) for z in zs)

    def ly(ys, j):
        return math.prod(a[y][j] for y in ys)

    joint = {(x, e): s.object_prior[x] * prior_env[e] * lz(past_z, x, e) * ly(past_y, e) for x in xs for e in ws}
    norm = sum(joint.values())
    zs_values = z_range(max(f), s.max_count, 1e-14)
    total = 0.0
    for (x, e), mass in joint.items():
        for zs in itertools.product(zs_values, repeat=k):
            p_z = math.prod(lik(z, x, d[e], f[e]) for z in zs)
            for ys in itertools.product(ws, repeat=k if combined else 0):
                p_y = math.prod(a[y][e] for y in ys)
                all_z, all_y = past_z + list(zs), past_y + list(ys)
                post = []  # P(x' | all z, w_j), all zeros where impossible
                for j in ws:
                    terms = [s.object_prior[v] * lz(all_z, v, j) for v in xs]
                    post.append([t / sum(terms) if sum(terms) > 0 else 0.0 for t in terms])
                env = [prior_env[j] * ly(all_y, j) for j in ws]
                env = [v / sum(env) for v in env]
                if combined:
                    values = [max(p) for p in post]
                    hat = values[bayes_estimate(env, values, s.over, s.under)]
                else:
                    weights = [env[j] if sum(post[j]) > 0 else 0.0 for j in ws]
                    hat = max(sum(weights[j] * post[j][v] for j in ws) / sum(weights) for v in xs)
                gap = math.log(max(hat, FLOOR)) - math.log(max(max(post[e]), FLOOR))
                gap = {"abs": abs(gap), "signed": gap, "square": gap * gap}[moment]
                total += mass / norm * p_z * p_y * gap
    return total


@pytest.mark.parametrize("moment", ["abs", "signed", "square"])
@pytest.mark.parametrize("combined", [True, False])
def test_mission_start_error_equals_enumeration(combined, moment):
    s = load_scenario("small")
    table = Planner(s).model.forecast_error(s.env_prior, 2, combined, moment)
    for cell in (0, 2, 3):  # regions M, U, S
        for k in range(3):
            expected = reference_error(s, s.env_prior[cell], [], [], k, combined, moment)
            assert table[cell, k] == pytest.approx(expected, abs=1e-10), (cell, k)
    if moment == "signed":  # the signed error is not the absolute one: errors of both signs occur
        assert np.any(table[:, 1:] < 0)


@pytest.mark.parametrize("combined", [True, False])
def test_in_flight_error_equals_enumeration(combined):
    s = load_scenario("small")
    model = Planner(s).model
    evidence = CellEvidence.empty(s)
    past = {0: ([1, 0], [1]), 5: ([2], []), 7: ([], [0, 0]), 10: ([0], [1, 0])}
    for cell, (zs, ys) in past.items():
        if zs:
            evidence.add_search(s, np.full(len(zs), cell), np.array(zs))
        if ys:
            evidence.add_environment(s, np.full(len(ys), cell), np.array(ys))
    table = model.forecast_error_given(model.evidence_groups(evidence, s.env_prior), s.env_prior, 2, combined)
    for cell in (*past, 1):
        zs, ys = past.get(cell, ([], []))
        for k in range(3):
            assert table[cell, k] == pytest.approx(reference_error(s, s.env_prior[cell], zs, ys, k, combined),
                                                   abs=1e-10), (cell, k)
    assert table[5, 0] > 0 and table[7, 0] == 0.0  # searched before: scored even with no further visit


@pytest.mark.parametrize("combined", [True, False])
def test_error_matches_monte_carlo_of_the_scored_estimators(combined):
    """Per cell of each paper region: the mean |log â − log a| of simulated visits, â and a from the
    study's ``accuracies``, within 4 standard errors of ``E_i(k)``."""
    s = load_scenario("paper")
    table = Planner(s).model.forecast_error(s.env_prior, 3, combined)
    rng = np.random.default_rng(7)
    n = 40_000
    for cell in sorted({s.region_names.index(r) for r in set(s.region_names)}):
        prior = np.broadcast_to(s.env_prior[cell], (n, s.n_env))
        for k in (1, 2, 3):
            env = np.array([rng.choice(s.n_env, p=s.env_prior[cell]) for _ in range(n)])
            objects = rng.choice(s.max_count + 1, size=n, p=s.object_prior)
            evidence = CellEvidence(np.zeros((n, s.n_env, s.max_count + 1)), np.zeros((n, s.n_env)))
            cells = np.arange(n)
            for _ in range(k):
                z = rng.binomial(objects, s.detection[env]) + rng.geometric(1.0 - s.false_alarm[env]) - 1
                evidence.add_search(s, cells, z)
                if combined:
                    u = rng.random(n)
                    y = np.minimum((u[:, None] > np.cumsum(s.env_sensor[:, env].T, axis=1)).sum(axis=1), s.n_env - 1)
                    evidence.add_environment(s, cells, y)
            post, p_z = evidence.object_posteriors(s)
            belief = evidence.environment_belief_on(prior)
            mode, method = ("combined", "proposed") if combined else ("separate", "proposed")
            hat, actual = accuracies(s, mode, method, post, p_z, belief, Truth(env, objects))
            gap = np.abs(np.log(np.maximum(hat, FLOOR)) - np.log(np.maximum(actual, FLOOR)))
            se = gap.std(ddof=1) / math.sqrt(n)
            assert abs(gap.mean() - table[cell, k]) < 4 * se + 1e-12, (s.region_names[cell], k, gap.mean(), se)


def test_zero_weight_plans_are_proposed_plans():
    s = replace(load_scenario("paper"), calibration_weight=0.0)
    planner = Planner(s)
    for vehicle in ("combined", "search"):
        assert planner.plan(vehicle, "calibrated").plan == planner.plan(vehicle, "proposed").plan
    for mode in ("combined", "separate"):
        result = Evaluation(s, mode).run(6, seed=3)
        np.testing.assert_array_equal(result.error["calibrated"], result.error["proposed"])
        np.testing.assert_array_equal(result.performance["calibrated"], result.performance["proposed"])
    replanned = Evaluation(s, "combined", replan="pass").run(3, seed=3)
    np.testing.assert_array_equal(replanned.error["calibrated"], replanned.error["proposed"])


def test_a_large_weight_searches_only_where_the_forecast_is_exact():
    """With μ = 1000 the combined vehicle trades everything for calibration: it searches only A1
    cells (environment known, E = 0), and its forecast error is 0 in every trial."""
    s = replace(load_scenario("paper"), calibration_weight=1000.0)
    evaluation = Evaluation(s, "combined")
    searched = evaluation.counts["calibrated"] > 0
    assert searched.any() and {s.region_names[i] for i in np.flatnonzero(searched)} == {"A1"}
    result = evaluation.run(20, seed=1)
    assert np.all(result.error["calibrated"] == 0.0)


@pytest.mark.parametrize("value", [-0.5, float("nan"), "high"])
def test_calibration_weight_is_validated(value):
    import yaml

    doc = yaml.safe_load(scenario_text("paper"))
    doc["calibration_weight"] = value
    with pytest.raises(ScenarioError, match="calibration_weight"):
        parse_scenario(doc)
    doc["calibration_weight"] = 2.5
    assert parse_scenario(doc).calibration_weight == 2.5


def test_plan_command_offers_calibrated(capsys):
    """`plan --method calibrated`: the objective is Σ_i [log C_i(k_i) − μ E_i(k_i)] of the path's
    visit counts (μ = 1 in `small`), and the characterization vehicle refuses the method (exit 2)."""
    import json
    from collections import Counter

    from search_planner.cli.main import main

    assert main(["plan", "small", "--vehicle", "combined", "--method", "calibrated", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    s = load_scenario("small")
    model = Planner(s).model
    log_c = np.log(model.combined_accuracy(s.env_prior, 2))
    error = model.forecast_error(s.env_prior, 2, True)
    visits = Counter(tuple(c) for c in plan["measured"])
    expected = sum(log_c[r * s.cols + c, visits.get((r, c), 0)] - error[r * s.cols + c, visits.get((r, c), 0)]
                   for r in range(s.rows) for c in range(s.cols))
    assert plan["optimal"] is True and plan["objective"] == pytest.approx(expected, abs=1e-9)
    assert main(["plan", "small", "--vehicle", "characterization", "--method", "calibrated"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "calibrated" in err[0]
