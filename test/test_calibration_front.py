"""The calibration front (docs/calibration.md): dominance of a rival, shares of layouts, the page's
generated block, and a small front of real runs on `small`."""

import numpy as np
import pytest

from search_planner.evaluation.calibration_front import comparison, front_summary, layout_shares, run_front
from search_planner.evaluation.calibration_page import BEGIN, END, plane_section, replace_generated, results_section
from search_planner.evaluation.intervals import wilson_ci
from search_planner.model.scenario import load_scenario

N = 400


def _pair(rng, d_err, d_perf):
    rival_err, rival_perf = rng.exponential(1.0, N), rng.normal(40.0, 1.0, N)
    err, perf = rival_err + d_err + rng.normal(0, 0.01, N), rival_perf + d_perf + rng.normal(0, 0.01, N)
    return err, perf, rival_err, rival_perf


@pytest.mark.parametrize(("d_err", "d_perf", "dominates"), [
    (-0.1, 0.0, True),   # errs less (interval below 0), performs the same within noise
    (0.0, 0.5, True),    # performs better, errs the same
    (-0.1, -0.5, False),  # errs less but performs worse
    (0.05, 0.5, False),  # performs better but errs more
])
def test_dominance_needs_both_no_worse_and_one_significantly_better(d_err, d_perf, dominates):
    rng = np.random.default_rng(3)
    err, perf, rival_err, rival_perf = _pair(rng, d_err, d_perf)
    if d_err == 0.0:
        err = rival_err.copy()
    if d_perf == 0.0:
        perf = rival_perf.copy()
    assert comparison(err, perf, rival_err, rival_perf)["dominates"] is dominates


def test_the_same_path_does_not_dominate():
    rng = np.random.default_rng(4)
    err, perf = rng.exponential(1.0, N), rng.normal(40.0, 1.0, N)
    result = comparison(err, perf, err.copy(), perf.copy())
    assert not result["dominates"] and result["error_difference_ci"] == [0.0, 0.0]


def test_layout_shares_count_the_layouts_with_some_dominating_weight():
    layouts = [{"index": i, "combined": {"proposed": [], "entropy": [5.0] if i < 3 else [], "lawnmower": [20.0],
                                         "no-env": [0.0]}} for i in range(8)]
    layouts.append({"index": 8, "error": "ValueError: broken"})
    shares = layout_shares(layouts)
    assert shares["layouts"] == 8 and len(shares["failed"]) == 1
    assert shares["combined"]["entropy"]["count"] == 3
    assert shares["combined"]["entropy"]["ci"] == list(wilson_ci(3, 8))
    assert shares["combined"]["lawnmower"]["share"] == 1.0 and shares["combined"]["proposed"]["share"] == 0.0


def test_generated_block_replaces_only_itself():
    prose = f"# Title\n\nOwn words.\n\n{BEGIN}\nold numbers\n{END}\n\n## After\n"
    page = replace_generated(prose, ["new numbers"])
    assert page == f"# Title\n\nOwn words.\n\n{BEGIN}\nnew numbers\n{END}\n\n## After\n"
    assert replace_generated("", ["x"]) == f"{BEGIN}\nx\n{END}\n"


def test_small_front_starts_at_proposed_and_reaches_zero_error():
    """On `small` (combined): μ = 0 is proposed's point exactly; no cell of `small` has a known
    environment (E > 0 everywhere), so with a huge weight no cell is worth searching: error and
    performance 0 in every trial. The page names every rival."""
    s = load_scenario("small")
    front = run_front(s, "combined", (0.0, 1e6), 40, seed=2)
    summary = front_summary(front)
    assert summary["front"][0]["error_mean"] == summary["rivals"]["proposed"]["error_mean"]
    assert summary["front"][0]["perf_mean"] == summary["rivals"]["proposed"]["perf_mean"]
    assert summary["verdicts"]["proposed"]["dominating_weights"] == []
    huge = front.calibrated[1]
    assert not np.any(huge.error["calibrated"]) and not np.any(huge.performance["calibrated"])
    text = "\n".join(plane_section([summary], "figures/x.png"))
    assert all(f"- {rival}:" in text for rival in ("proposed", "entropy", "lawnmower", "no-env"))
    rows = [line for line in results_section([summary], "figures/x.png") if line.startswith("| combined (40) |")]
    assert [row.split(" | ")[1] for row in rows] == ["proposed", "entropy", "lawnmower", "no-env"]
    assert rows[0].split(" | ")[2:4] == ["not dominated", "0"]  # μ = 0 is proposed itself: never better


def test_proxy_plane_coordinates_obey_the_bounds():
    """μ = 0 is proposed's path; for every path |Σ E[d_i]| ≤ Σ E|d_i| (Jensen, cell by cell) and
    |E[Σ d_i]| ≤ √E[(Σ d_i)²]; a larger
    weight never raises the proxy error nor the value (the front is monotone: each weight's path is
    optimal for its own trade-off)."""
    from search_planner.evaluation.calibration_front import proxy_plane
    from search_planner.evaluation.calibration_page import proxy_section

    plane = proxy_plane(load_scenario("small"), (0.0, 0.5, 2.0, 1e6))
    assert plane["front"][0]["value"] == plane["rivals"]["proposed"]["value"]
    for c in [*plane["rivals"].values(), *plane["front"]]:
        assert abs(c["signed"]) <= c["error"] + 1e-12 and abs(c["signed"]) <= c["rms"] + 1e-12
    errors = [p["error"] for p in plane["front"]]
    values = [p["value"] for p in plane["front"]]
    assert errors == sorted(errors, reverse=True) and values == sorted(values, reverse=True)
    assert errors[-1] == 0.0
    summary = {"rivals": {r: {"error_mean": 0.1} for r in plane["rivals"]},
               "front": [{"weight": p["weight"], "error_mean": 0.1} for p in plane["front"]]}
    table = [line for line in proxy_section(plane, summary) if line.startswith("| ")][1:]  # below the header
    assert [row.split(" | ")[0][2:] for row in table][:4] == ["proposed", "entropy", "lawnmower", "calibrated μ=0"]


def test_sweep_over_the_calibration_weight():
    """`sweep --set calibration_weight=0,1000000`: at 0 calibrated is proposed in every number; at 10⁶ it
    searches nothing on `small` (every cell's forecast can be wrong), so its error and performance are 0."""
    import yaml

    from search_planner.evaluation.sweep import parse_axis, run_sweep
    from search_planner.model.scenario import scenario_text

    payload = run_sweep(yaml.safe_load(scenario_text("small")), "small", [parse_axis("calibration_weight=0,1000000")],
                        "combined", 30, 5, lambda f, chunks, progress=None: [f(c) for c in chunks])
    zero, huge = (p["result"]["methods"] for p in payload["points"])
    assert zero["calibrated"] == zero["proposed"]
    assert huge["calibrated"]["error_mean"] == 0.0 and huge["calibrated"]["perf_mean"] == 0.0
    assert huge["proposed"] == zero["proposed"]  # the weight changes calibrated only
