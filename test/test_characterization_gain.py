"""Characterization gains: exact Pbar against brute force, the sampled estimate against Hoeffding."""

import itertools
import math

import numpy as np
import pytest

from search_planner.model.scenario import parse_scenario
from search_planner.planning.characterization_gain import (
    characterization_gain,
    measured_probability_exact,
    measured_probability_sampled,
    measurement_predictive,
)
from search_planner.planning.lane_optimizer import optimise_lanes
from search_planner.planning.objectives import search_values
from search_planner.planning.planner import Planner

# A sensor whose third column is the mean of the first two: every cell with a prior
# (a, a, 1 - 2a) then has the uniform predictive P(y) = (c0 + c1) / 2 = (1/3, 1/3, 1/3).
SINGULAR = [[0.6, 1 / 15, 1 / 3], [0.3, 11 / 30, 1 / 3], [0.1, 17 / 30, 1 / 3]]


def small_scenario(alphas, budget, sensor=None, trials=0, c_prime=0.0):
    rows, cols = 2, 3
    regions = {f"R{i}": [a, a, 1 - 2 * a] for i, a in enumerate(alphas)}
    return parse_scenario({
        "grid": {"rows": rows, "cols": cols},
        "objects": {"max_count": 2},
        "environments": [{"detection": 0.55, "false_alarm": 0.45}, {"detection": 0.8, "false_alarm": 0.25},
                         {"detection": 0.97, "false_alarm": 0.03}],
        "environment_sensor": {"matrix": sensor} if sensor else {"accuracy": [0.85, 0.8, 0.9]},
        "regions": regions,
        "layout": [" ".join(f"R{r * cols + c}" for c in range(cols)) for r in range(rows)],
        "loss": {"unsearched_weight": c_prime},
        "missions": {"search": {"budget": budget, "max_visits": 2}, "characterization": {"budget": 5},
                     "combined": {"budget": budget}},
        "characterization_trials": trials,
    })


def brute_force_pbar(scenario):
    """Pbar by running the full optimiser for every measurement combination of each row."""
    planner = Planner(scenario)
    search = planner.lanes("search")
    p_y, post = measurement_predictive(scenario.env_prior, scenario.env_sensor)
    k, m, cols = scenario.n_cells, scenario.n_env, scenario.cols
    pbar = np.zeros((k, m))
    for row in range(scenario.rows):
        cells = list(range(row * cols, (row + 1) * cols))
        for combo in itertools.product(range(m), repeat=cols):
            belief = scenario.env_prior.copy()
            for cell, y in zip(cells, combo, strict=True):
                belief[cell] = post[cell, y]
            values = search_values(planner.model, belief, search.max_visits).reshape(scenario.rows, cols, -1)
            measured = search.visit_counts(optimise_lanes(search, values).plan)[row] > 0
            for j, cell in enumerate(cells):
                weight = math.prod(p_y[other, combo[t]] for t, other in enumerate(cells) if other != cell)
                pbar[cell, combo[j]] += weight * measured[j]
    return pbar


MIXED = [0.463, 0.388, 0.241, 0.394, 0.297, 0.321]  # a prior whose Pbar is far from 0/1 at budget 4


@pytest.mark.parametrize(("alphas", "budget"), [(MIXED, 4), (MIXED, 7), ([0.1, 0.25, 0.4, 0.3, 0.15, 0.45], 9)])
def test_exact_pbar_equals_brute_force(alphas, budget):
    scenario = small_scenario(alphas, budget)
    planner = Planner(scenario)
    search = planner.lanes("search")
    p_y, post = measurement_predictive(scenario.env_prior, scenario.env_sensor)
    values = search_values(planner.model, scenario.env_prior, search.max_visits).reshape(2, 3, -1)
    exact = measured_probability_exact(search, values, p_y, post, planner.model.v_table)
    np.testing.assert_allclose(exact, brute_force_pbar(scenario), atol=1e-12)
    if budget == 4:
        assert np.mean((exact > 0.05) & (exact < 0.95)) > 0.5
    assert np.all((exact >= 0) & (exact <= 1 + 1e-12))


def test_sampled_pbar_within_hoeffding_bound():
    scenario = small_scenario([0.329, 0.11, 0.286, 0.297, 0.463, 0.053], 4, sensor=SINGULAR)
    planner = Planner(scenario)
    search = planner.lanes("search")
    p_y, post = measurement_predictive(scenario.env_prior, scenario.env_sensor)
    np.testing.assert_allclose(p_y, 1 / 3)  # the pooled draws are then distributed as the target
    values = search_values(planner.model, scenario.env_prior, search.max_visits).reshape(2, 3, -1)
    exact = measured_probability_exact(search, values, p_y, post, planner.model.v_table)
    assert np.any((exact > 0.05) & (exact < 0.95))  # the check is not a trivial 0/1 one
    trials = 2000
    sampled = measured_probability_sampled(search, values, p_y, post, planner.model.v_table, trials,
                                           np.random.default_rng(7))
    # Hoeffding, at least Nbar = 2000 Bernoulli draws per (cell, y), union bound over the 18 estimates:
    # P(any |Phat - Pbar| >= eps) <= 18 * 2 exp(-2 eps^2 Nbar) = 1e-6
    eps = math.sqrt(math.log(2 * 18 / 1e-6) / (2 * trials))
    assert np.max(np.abs(sampled - exact)) < eps


def test_sampling_is_reproducible_and_seeded():
    scenario = small_scenario(MIXED, 4, trials=20)
    a = Planner(scenario).characterization_gain(scenario.env_prior, seed=3)
    b = Planner(scenario).characterization_gain(scenario.env_prior, seed=3)
    c = Planner(scenario).characterization_gain(scenario.env_prior, seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_gain_formula_with_unsearched_weight():
    p_y = np.array([[0.5, 0.5]])
    reduction = np.array([[0.2, -0.1]])
    pbar = np.array([[1.0, 0.25]])
    # c' = 0: 0.5*0.2*1 + 0.5*(-0.1)*0.25 = 0.1 - 0.0125
    assert characterization_gain(p_y, reduction, pbar, 0.0)[0] == pytest.approx(0.0875)
    # c' = 0.4: indicator = Pbar + 0.4 (1 - Pbar) = [1, 0.55]: 0.1 - 0.0275
    assert characterization_gain(p_y, reduction, pbar, 0.4)[0] == pytest.approx(0.0725)


def _sequential_sampled_pbar(scenario, trials, rng):
    """Reference: the pooled estimator with one generator read row after row (as 4bc3659 did), each
    draw's search optimum found by the full optimiser on the beliefs with the row's draws applied."""
    planner = Planner(scenario)
    search = planner.lanes("search")
    p_y, post = measurement_predictive(scenario.env_prior, scenario.env_sensor)
    rows, cols, m = scenario.rows, scenario.cols, scenario.n_env
    pbar = np.zeros((rows * cols, m))
    for row in range(rows):
        cells = range(row * cols, (row + 1) * cols)
        cdf = np.cumsum(p_y[row * cols : (row + 1) * cols], axis=1)
        u = rng.random((cols, m, trials, cols))
        draws = np.minimum(np.sum(u[..., None] > cdf[None, None, None], axis=-1), m - 1)
        for i in range(cols):
            draws[i, :, :, i] = np.arange(m)[:, None]
        measured = np.zeros((cols, m, trials, cols), bool)
        for i, y, t in itertools.product(range(cols), range(m), range(trials)):
            belief = scenario.env_prior.copy()
            for j, cell in enumerate(cells):
                belief[cell] = post[cell, draws[i, y, t, j]]
            values = search_values(planner.model, belief, search.max_visits).reshape(rows, cols, -1)
            measured[i, y, t] = search.visit_counts(optimise_lanes(search, values).plan)[row] > 0
        for i in range(cols):
            for y in range(m):
                hits = [measured[i, y, t, i] for t in range(trials)]  # own draws, y fixed at i
                n_y, k_y = 0, 0
                for j in range(cols):  # pooled: other cells' draws that happened to give y at i
                    if j == i:
                        continue
                    for yy in range(m):
                        for t in range(trials):
                            if draws[j, yy, t, i] == y:
                                n_y += 1
                                k_y += measured[j, yy, t, i]
                pbar[row * cols + i, y] = (sum(hits) + k_y) / (trials + n_y)
    return pbar


def test_sampled_pbar_is_the_same_for_any_number_of_processes():
    scenario = small_scenario([0.329, 0.11, 0.286, 0.297, 0.463, 0.053], 4, sensor=SINGULAR)
    planner = Planner(scenario)
    search = planner.lanes("search")
    p_y, post = measurement_predictive(scenario.env_prior, scenario.env_sensor)
    values = search_values(planner.model, scenario.env_prior, search.max_visits).reshape(2, 3, -1)
    args = (search, values, p_y, post, planner.model.v_table, 30)
    reference = _sequential_sampled_pbar(scenario, 30, np.random.default_rng(11))
    one = measured_probability_sampled(*args, np.random.default_rng(11), jobs=1)
    two = measured_probability_sampled(*args, np.random.default_rng(11), jobs=2)
    np.testing.assert_array_equal(one, two)
    np.testing.assert_allclose(one, reference, rtol=0, atol=1e-15)
    assert 0 < np.count_nonzero((reference > 0) & (reference < 1))  # draws that change the plan
    # the caller's generator ends up where one sequential pass leaves it
    rng, seq = np.random.default_rng(11), np.random.default_rng(11)
    measured_probability_sampled(*args, rng, jobs=2)
    _sequential_sampled_pbar(scenario, 30, seq)
    assert rng.random() == seq.random()
