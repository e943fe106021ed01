"""The intervals ``evaluate`` reports cover the exact expectations (worked out by enumeration in
test_evaluation.exact_moments) about 95 % of the time, over many independent seeds."""

import numpy as np
import pytest

from search_planner.evaluation.monte_carlo import BASELINE, MODES, Evaluation
from test.test_evaluation import exact_moments, tiny

SEEDS = 80  # a 95 % interval covers in >= 68 of 80 seeds with probability > 0.999; one of half the
MIN_HITS = 68  # width covers only ~ 67 % of the time, so it fails here
TRIALS = 200


@pytest.mark.parametrize("mode", ["combined", "separate"])
def test_reported_intervals_cover_exact_means(mode):
    scn = tiny()
    evaluation = Evaluation(scn, mode)
    exact = {m: exact_moments(scn, evaluation, m, mode == "combined") for m in MODES[mode]}
    true_reduction = {m: 1 - exact[m][0] / exact[BASELINE[mode]][0] for m in MODES[mode]}
    hits = {(m, key): 0 for m in MODES[mode] for key in ("error", "perf", "reduction")}
    for seed in range(SEEDS):
        summary = evaluation.run(TRIALS, seed=1000 + seed).summary()
        for m in MODES[mode]:
            row = summary[m]
            hits[m, "error"] += row["error_mean_ci"][0] <= exact[m][0] <= row["error_mean_ci"][1]
            hits[m, "perf"] += row["perf_mean_ci"][0] <= exact[m][2] <= row["perf_mean_ci"][1]
            hits[m, "reduction"] += (row["error_reduction_ci"][0] - 1e-12 <= true_reduction[m]
                                     <= row["error_reduction_ci"][1] + 1e-12)
    for (m, key), n in hits.items():
        assert n >= MIN_HITS, (m, key, n)


def test_json_has_an_interval_for_every_mean_and_reduction():
    result = Evaluation(tiny(), "combined").run(500, seed=3)
    err = result.error["proposed"]
    row = result.to_json()["methods"]["proposed"]
    half = 1.959963984540054 * np.std(err, ddof=1) / np.sqrt(err.size)
    assert row["error_mean_ci"] == pytest.approx([err.mean() - half, err.mean() + half], abs=1e-12)
    for key in ("error_mean_ci", "perf_mean_ci", "error_reduction_ci"):
        low, high = row[key]
        assert low <= row[key.removesuffix("_ci")] <= high
    assert result.to_json()["methods"]["no-env"]["error_reduction_ci"] == [0.0, 0.0]
