"""Monte Carlo evaluation (docs/evaluation.md): means against exact expectations by enumeration (CLT bound),
reproducibility across seeds and job counts, figures."""

import itertools
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from search_planner.evaluation.monte_carlo import MODES, Evaluation
from search_planner.model.scenario import parse_scenario
from search_planner.planning.planner import Planner
from test.reference import bayes_estimate, lik

Z_MAX = 14  # F <= 0.3 and L = 1: the dropped tail is below 0.3**14 ~ 5e-8


def tiny():
    """Two cells (2 rows x 1 column), two environments, one visit per cell."""
    return parse_scenario({
        "name": "tiny",
        "grid": {"rows": 2, "cols": 1},
        "objects": {"max_count": 1, "prior": [0.55, 0.45]},
        "environments": [{"detection": 0.6, "false_alarm": 0.3}, {"detection": 0.92, "false_alarm": 0.1}],
        "environment_sensor": {"accuracy": [0.8, 0.85]},
        "regions": {"P": [0.5, 0.5], "Q": [0.3, 0.7]},
        "layout": ["P", "Q"],
        "missions": {"search": {"budget": 2, "max_visits": 1}, "characterization": {"budget": 1, "max_visits": 1},
                     "combined": {"budget": 4, "max_visits": 1}},
        "characterization_trials": 0,
    })


def _posterior_x(zs, env, scn):
    joint = [scn.object_prior[x] * math.prod(lik(z, x, scn.detection[env], scn.false_alarm[env]) for z in zs)
             for x in range(scn.max_count + 1)]
    total = sum(joint)
    return [j / total for j in joint]


def _env_posterior(ys, prior, scn):
    joint = [prior[j] * math.prod(scn.env_sensor[y][j] for y in ys) for j in range(scn.n_env)]
    return [v / sum(joint) for v in joint]


def _cell_outcome(zs, ys, e, prior, scn, estimator):
    """(log anticipated, log actual) of one searched cell, written from docs/evaluation.md by hand."""
    actual = max(_posterior_x(zs, e, scn))
    per_env = [_posterior_x(zs, j, scn) for j in range(scn.n_env)]
    belief = _env_posterior(ys, prior, scn)
    if estimator == "mixture":
        anticipated = max(sum(belief[j] * per_env[j][x] for j in range(scn.n_env)) for x in range(scn.max_count + 1))
    else:
        w = [max(p) for p in per_env]
        anticipated = w[bayes_estimate(belief, w, scn.over, scn.under)]
    return math.log(anticipated), math.log(actual)


def exact_moments(scn, evaluation, method, combined):
    """E[err], E[err^2], E[perf], E[perf^2] by enumerating truths and measurements."""
    planner = Planner(scn)
    k = scn.n_cells
    log_prior = math.log(max(scn.object_prior))
    moments = np.zeros(4)
    cell_states = [[(e, x, scn.env_prior[i][e] * scn.object_prior[x]) for e in range(scn.n_env)
                    for x in range(scn.max_count + 1)] for i in range(k)]
    for truth in itertools.product(*cell_states):
        p_truth = math.prod(t[2] for t in truth)
        if combined:
            counts = evaluation.counts[method]
            uses_y = method != "no-env"
            estimator = "mixture" if method == "no-env" else "w"
            char_cells = [i for i in range(k) for _ in range(counts[i])] if uses_y else []
        else:
            char_counts = evaluation.counts[method] if method != "none" else np.zeros(k, int)
            char_cells = [i for i in range(k) for _ in range(char_counts[i])]
            estimator = "mixture"
        for ys in itertools.product(range(scn.n_env), repeat=len(char_cells)):
            p_y = math.prod(scn.env_sensor[y][truth[i][0]] for y, i in zip(ys, char_cells, strict=True))
            y_of = {i: [y for y, c in zip(ys, char_cells, strict=True) if c == i] for i in range(k)}
            if combined:
                search_counts = evaluation.counts[method]
            elif method == "none":
                search_counts = evaluation.counts["none"]
            else:
                belief = np.array([_env_posterior(y_of[i], scn.env_prior[i], scn) for i in range(k)])
                search_counts = planner.plan("search", "proposed", env_belief=belief).visit_counts().ravel()
            searched = [i for i in range(k) if search_counts[i]]
            for zs in itertools.product(range(Z_MAX + 1), repeat=len(searched)):
                p_z = math.prod(lik(z, truth[i][1], scn.detection[truth[i][0]], scn.false_alarm[truth[i][0]])
                                for z, i in zip(zs, searched, strict=True))
                hat = act = 0.0
                for z, i in zip(zs, searched, strict=True):
                    lh, la = _cell_outcome([z], y_of[i], truth[i][0], scn.env_prior[i], scn, estimator)
                    hat, act = hat + lh, act + la
                err, perf = abs(hat - act), act - len(searched) * log_prior
                moments += p_truth * p_y * p_z * np.array([err, err**2, perf, perf**2])
    return moments


@pytest.mark.parametrize("mode", ["combined", "separate"])
def test_monte_carlo_means_match_exact_expectations(mode):
    scn = tiny()
    evaluation = Evaluation(scn, mode)
    trials = 3000
    result = evaluation.run(trials, seed=11)
    for method in MODES[mode]:
        e_err, e_err2, e_perf, e_perf2 = exact_moments(scn, evaluation, method, mode == "combined")
        sd_err, sd_perf = math.sqrt(max(e_err2 - e_err**2, 0)), math.sqrt(max(e_perf2 - e_perf**2, 0))
        # CLT: the mean of 3000 trials lies within 4 standard errors with probability 1 - 6e-5
        assert abs(result.error[method].mean() - e_err) <= 4 * sd_err / math.sqrt(trials) + 1e-6, method
        assert abs(result.performance[method].mean() - e_perf) <= 4 * sd_perf / math.sqrt(trials) + 1e-6, method
        assert sd_err > 0 and sd_perf > 0


def _evaluate_json(*argv):
    run = subprocess.run([sys.executable, "-m", "search_planner", "evaluate", *argv, "--json"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    out.pop("seconds")
    return out


@pytest.mark.parametrize("mode", ["combined", "separate"])
def test_same_seed_same_json_for_any_jobs(mode):
    one = _evaluate_json("small", "--mode", mode, "--trials", "450", "--seed", "5", "--jobs", "1")
    two = _evaluate_json("small", "--mode", mode, "--trials", "450", "--seed", "5", "--jobs", "2")
    assert one == two
    assert set(one["methods"]) == set(MODES[mode]) and one["trials"] == 450
    for row in one["methods"].values():
        assert set(row) == {"error_mean", "error_median", "perf_mean", "perf_median", "error_reduction",
                            "error_mean_ci", "perf_mean_ci", "error_reduction_ci"}
    other = _evaluate_json("small", "--mode", mode, "--trials", "450", "--seed", "6")
    assert other != one
    baseline = "none" if mode == "separate" else "no-env"
    assert one["methods"][baseline]["error_reduction"] == 0.0


def test_same_path_gives_same_performance():
    # combined proposed and no-env fly the same path on the paper scenario: with common random
    # numbers their actual performance is identical trial by trial (paper Figs. 4 b.1 and b.4)
    from search_planner.model.scenario import load_scenario

    evaluation = Evaluation(load_scenario("paper"), "combined")
    assert np.array_equal(evaluation.counts["proposed"], evaluation.counts["no-env"])
    result = evaluation.run(30, seed=1)
    np.testing.assert_array_equal(result.performance["proposed"], result.performance["no-env"])
    assert not np.array_equal(result.error["proposed"], result.error["no-env"])


def test_figures_are_valid_pngs(tmp_path):
    run = subprocess.run([sys.executable, "-m", "search_planner", "evaluate", "small", "--mode", "separate",
                          "--trials", "40", "--figures", str(tmp_path)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    import matplotlib.image as mpimg

    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["small_separate_beliefs.png", "small_separate_histograms.png", "small_separate_paths.png"]
    for name in names:
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
        image = mpimg.imread(tmp_path / name)
        assert image.shape[0] > 100 and image.shape[1] > 100
        assert image[..., :3].std() > 0.05  # not a blank canvas


@pytest.mark.parametrize(("argv", "message"), [
    (["--trials", "0"], "--trials = 0"), (["--trials", "1"], "--trials = 1: must be >= 2 (a 95 % interval"),
    (["--trials", "10000001"], "--trials = 10000001: must be <= 10,000,000"),
    (["--trials", "5", "--jobs", "0"], "--jobs = 0")])
def test_bad_arguments(argv, message):
    run = subprocess.run([sys.executable, "-m", "search_planner", "evaluate", "small", "--mode", "combined", *argv],
                         capture_output=True, text=True)
    assert run.returncode == 2 and message in run.stderr and "Traceback" not in run.stderr
