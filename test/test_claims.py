"""Verdict rules of the results page (docs/trade-studies.md "Verdicts"), on synthetic trials whose
answer is known by construction."""

import numpy as np

from search_planner.evaluation import claims
from search_planner.evaluation.monte_carlo import EvaluationResult

N = 4000


def _result(mode, errors, perfs):
    return EvaluationResult(mode=mode, trials=N, seed=0, error=errors, performance=perfs, seconds=0.0)


def _robust(share=0.9):
    entry = {"share": share, "count": int(share * 10), "ci": [0.6, 0.98]}
    return {"separate": {"proposed_beats_entropy": share, "ci": [0.6, 0.98], "significant": entry,
                         "significantly_worse": {"share": 0.0, "count": 0, "ci": [0, 0.3]}}}


def _separate_results(rng, proposed_scale):
    base = rng.exponential(1.0, N)
    noise = rng.normal(0, 0.01, N)
    # errors built so that the reductions are known: 1 - scale (proposed), 0.1 (entropy)
    errors = {"proposed": proposed_scale * base + noise, "entropy": 0.9 * base + noise, "none": base}
    perfs = {m: rng.normal(40, 1, N) for m in errors}
    sep = _result("separate", errors, perfs)
    comb_err = {m: 0.3 * base for m in ("proposed", "entropy", "lawnmower", "no-env")}
    comb_perf = {m: perfs["proposed"] - 1.0 for m in comb_err}  # separate performs better by exactly 1
    return {"separate": sep, "combined": _result("combined", comb_err, comb_perf)}


def test_error_side_and_record():
    comps = [{"a": "proposed", "b": "entropy", "error_difference_ci": [-0.3, -0.1]},
             {"a": "proposed", "b": "none", "error_difference_ci": [0.1, 0.2]},
             {"a": "entropy", "b": "none", "error_difference_ci": [-0.1, 0.1]}]
    assert claims.error_side(comps, "proposed", "entropy") == -1
    assert claims.error_side(comps, "none", "proposed") == -1  # the reversed pair flips the sign
    assert claims.error_side(comps, "entropy", "none") == 0
    assert claims.proposed_record(comps) == (["entropy"], ["none"])


def test_separate_verdicts_when_the_paper_holds():
    results = _separate_results(np.random.default_rng(0), proposed_scale=0.4)  # reduction 60 %
    bullets = claims.separate_claims(results, {}, _robust())
    (order, proposed, entropy, similar), (higher_error, better_perf) = (v for _, v in bullets)
    assert order.status == claims.REPRODUCED
    assert proposed.status == claims.REPRODUCED  # 60 % is inside the interval
    assert entropy.status == claims.NOT  # 10 % here, 16 % in the paper, a narrow interval
    assert similar.status == claims.REPRODUCED  # entropy removes 10 % <= 20 %
    assert higher_error.status == claims.REPRODUCED  # separate proposed 0.4 x base > combined 0.3 x base
    assert better_perf.status == claims.REPRODUCED


def test_separate_verdicts_when_it_does_not():
    results = _separate_results(np.random.default_rng(1), proposed_scale=0.95)  # proposed worse than entropy
    (order, proposed, *_), (higher_error, _) = (v for _, v in claims.separate_claims(results, {}, _robust(0.0)))
    assert order.status == claims.NOT
    assert proposed.status == claims.NOT
    assert higher_error.status == claims.REPRODUCED  # 0.95 x base > 0.3 x base


def test_conditions_come_from_sweep_points():
    results = _separate_results(np.random.default_rng(2), proposed_scale=0.95)
    good = _separate_results(np.random.default_rng(3), proposed_scale=0.4)["separate"].to_json()
    sweeps = {"separate": {"environment_sensor.accuracy": {"points": [
        {"set": {"environment_sensor.accuracy": 0.99}, "result": good},
        {"set": {"environment_sensor.accuracy": 0.8}, "result": results["separate"].to_json()}]}}}
    (order, proposed, *_), _ = (v for _, v in claims.separate_claims(results, sweeps, _robust(0.0)))
    assert order.status == claims.CONDITIONAL and "`accuracy=0.99`" in order.text and "0.8`" not in order.text
    assert proposed.status == claims.CONDITIONAL and "`accuracy=0.99`" in proposed.text


def test_overall_verdict_of_a_bullet():
    r, c, n = (claims.Verdict(s, "") for s in (claims.REPRODUCED, claims.CONDITIONAL, claims.NOT))
    assert claims._overall([r, r]) == claims.REPRODUCED
    assert claims._overall([n]) == claims.NOT
    assert claims._overall([r, c]) == claims.CONDITIONAL
    assert claims._overall([r, n]) == "partly reproduced"


def test_combined_paper_numbers_are_judged_against_the_intervals():
    """Errors built so that the reductions are the paper's (85/56/60 %) for two methods and far off
    for the third: the first two are reproduced, the third is not."""
    from search_planner.evaluation.monte_carlo import Evaluation
    from search_planner.model.scenario import load_scenario

    rng = np.random.default_rng(7)
    base = rng.exponential(1.0, N)
    noise = lambda: rng.normal(0, 0.001, N)  # noqa: E731
    errors = {"no-env": base, "proposed": 0.15 * base + noise(), "entropy": 0.44 * base + noise(),
              "lawnmower": 0.9 * base + noise()}
    perfs = {m: rng.normal(40, 1, N) for m in errors}
    result = _result("combined", errors, perfs)
    robust = {"combined": {"proposed_beats_entropy_and_lawnmower": 1.0, "ci": [0.9, 1.0],
                           "significant": {"share": 1.0, "count": 10, "ci": [0.9, 1.0]}}}
    bullets = claims.combined_claims(Evaluation(load_scenario("paper"), "combined"), result, result, 0.99, {}, robust)
    _, (order, *numbers, perf) = bullets[0]
    assert [v.status for v in numbers] == [claims.REPRODUCED, claims.REPRODUCED, claims.NOT]
    assert order.status == claims.REPRODUCED


def test_random_layouts_make_a_condition_only_beyond_chance():
    """Proposed errs more than its rivals on ``paper`` and at no sweep point: a significant share of
    layouts whose interval reaches down to the 2.5 % a one-sided verdict gets by chance (1 of 200)
    names no condition; 40 of 200 do."""
    from search_planner.evaluation.intervals import wilson_ci
    from search_planner.evaluation.monte_carlo import Evaluation
    from search_planner.model.scenario import load_scenario

    rng = np.random.default_rng(8)
    base = rng.exponential(1.0, N)
    errors = {"no-env": base, "proposed": 0.9 * base, "entropy": 0.5 * base, "lawnmower": 0.6 * base}
    result = _result("combined", errors, {m: rng.normal(40, 1, N) for m in errors})
    evaluation = Evaluation(load_scenario("paper"), "combined")
    statuses = {}
    for count in (1, 40):
        ci = list(wilson_ci(count, 200))
        robust = {"combined": {"proposed_beats_entropy_and_lawnmower": count / 200, "ci": ci,
                               "significant": {"share": count / 200, "count": count, "ci": ci}}}
        order = claims.combined_claims(evaluation, result, result, 0.99, {}, robust)[0][1][0]
        statuses[count] = order.status
        assert ("no more than" in order.text) == (count == 1)
    assert wilson_ci(1, 200)[0] < claims.CHANCE < wilson_ci(40, 200)[0]  # the two sides of the rule
    assert statuses == {1: claims.NOT, 40: claims.CONDITIONAL}
