"""The results page's verdict columns and wording (docs/trade-studies.md): "A beats B" only where the
paired 95 % interval excludes 0, on synthetic trials whose answer is known by construction."""

import numpy as np

from search_planner.evaluation.monte_carlo import Evaluation, EvaluationResult
from search_planner.evaluation.results_page import comparisons_table, differences_section
from search_planner.model.scenario import load_scenario

N = 2000


def _combined():
    """proposed errs less than lawnmower (half its error in every trial); ties entropy exactly on
    average (±0.001 alternating); performs better than entropy by 1 in every trial; lawnmower's
    performance differs from proposed's by ±0.5 alternating (mean 0); no-env is proposed's path."""
    rng = np.random.default_rng(3)
    base = rng.exponential(1.0, N)
    wiggle = np.where(np.arange(N) % 2 == 0, 1.0, -1.0)
    perf = rng.normal(40.0, 1.0, N)
    errors = {"proposed": 0.5 * base, "entropy": 0.5 * base + 0.001 * wiggle, "lawnmower": base,
              "no-env": 0.5 * base}
    perfs = {"proposed": perf, "entropy": perf - 1.0, "lawnmower": perf + 0.5 * wiggle, "no-env": perf.copy()}
    return EvaluationResult(mode="combined", trials=N, seed=0, error=errors, performance=perfs, seconds=0.0)


def _row(rows, a, b):
    return [cell.strip() for cell in next(r for r in rows if r.startswith(f"| {a} − {b} |")).strip("|").split("|")]


def test_verdict_columns_follow_the_paired_intervals():
    rows = comparisons_table(_combined())
    _, _, errs_less, _, performs_better = _row(rows, "proposed", "lawnmower")
    assert (errs_less, performs_better) == ("proposed", "not distinguishable")
    _, _, errs_less, _, performs_better = _row(rows, "proposed", "entropy")
    assert (errs_less, performs_better) == ("not distinguishable", "proposed")
    _, _, errs_less, _, performs_better = _row(rows, "proposed", "no-env")
    assert (errs_less, performs_better) == ("not distinguishable", "identical in every trial")
    _, _, errs_less, _, _ = _row(rows, "entropy", "lawnmower")
    assert errs_less == "entropy"


def test_the_differences_section_states_only_what_the_intervals_allow():
    evaluation = Evaluation(load_scenario("small"), "combined")
    text = "\n".join(differences_section({"combined": _combined()}, evaluation, 0.1, 100))
    assert "not distinguishable from entropy's" in text and "above lawnmower's" in text
    assert "below" not in text.split("The error is")[0]
