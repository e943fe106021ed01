"""The results page's re-planning section: paired differences and the reading, on hand-made results."""

import numpy as np

from search_planner.evaluation.monte_carlo import EvaluationResult
from search_planner.evaluation.replan_study import ReplanComparison, comparison_table, plot_comparisons
from search_planner.evaluation.results_page import _reading

METHODS = ("proposed", "entropy", "none")


def _result(error, perf, replan):
    return EvaluationResult("separate", 4, 0, {m: np.array(error[m], float) for m in METHODS},
                            {m: np.array(perf[m], float) for m in METHODS}, 0.0, replan=replan)


def _comparison():
    base = {"proposed": [1.0, 2.0, 3.0, 4.0], "entropy": [1.0, 1.0, 1.0, 1.0], "none": [2.0, 2.0, 2.0, 2.0]}
    perf = {m: [5.0, 5.0, 5.0, 5.0] for m in METHODS}
    # proposed: error lower by 0.5, 0.5, 0.5, 0.7 (paired mean 0.55, sd 0.1 -> s.e. 0.05, 95 % half width
    # 1.96 x 0.05 = 0.0980); entropy: one trial differs by +0.1 (mean +0.025, s.e. 0.025, half width 0.0490:
    # the interval contains 0, within noise); none: unchanged
    err2 = {"proposed": [0.5, 1.5, 2.5, 3.3], "entropy": [1.0, 1.1, 1.0, 1.0], "none": [2.0, 2.0, 2.0, 2.0]}
    return ReplanComparison("study", _result(base, perf, "never"), _result(err2, perf, "pass"))


def test_table_paired_differences():
    rows = comparison_table(_comparison())
    proposed = next(r for r in rows if r.startswith("| proposed"))
    assert "| -0.5500 [-0.6480, -0.4520] |" in proposed and "| 100.0% |" in proposed
    # open-loop error mean 2.5 of 1, 2, 3, 4: s = 1.2910, half width 1.96 x 1.2910 / 2 = 1.2652
    assert proposed.startswith("| proposed | 2.5000 [1.2348, 3.7652] | 1.9500 [")
    entropy = next(r for r in rows if r.startswith("| entropy"))
    assert "| +0.0250 [-0.0240, 0.0740] |" in entropy and "| 25.0% |" in entropy


def test_reading_says_what_changed():
    text = _reading(_comparison())
    assert "`proposed`: 100.0% of the trials end differently; error better: -0.5500 [-0.6480, -0.4520]" in text
    assert "`entropy`: 25.0% of the trials end differently; error unchanged within noise" in text
    assert "`none`: no trial changes" in text


def test_figure_is_written(tmp_path):
    path = plot_comparisons([_comparison()], tmp_path / "replan.png")
    assert path.exists() and path.stat().st_size > 10_000
