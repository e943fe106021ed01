"""V_k, A_i(k) and C_i(k) against explicit enumeration and hand values."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from search_planner.model.accuracy import accuracy_given_environment, anticipated_accuracy
from search_planner.model.environment_loss import bayes_environment_estimate
from search_planner.model.likelihood import class_likelihood
from search_planner.model.scenario import load_scenario
from search_planner.model.sensor_model import SensorModel
from test.reference import bayes_estimate, lik, v_k

PAPER = [(0.65, 0.40), (0.80, 0.30), (0.95, 0.05)]
UNIFORM3 = [1 / 3] * 3


def test_v1_w1_by_hand():
    # With the hand table of test_likelihood, max_x P(z|x)/3 is 0.6 (z=0), 0.474 (z=1) and, for every
    # z >= 2, the x=2 term 0.37446 * 0.4^(z-2), which sums to 0.37446 / 0.6 = 0.6241.
    # V_1(w1) = (0.6 + 0.474 + 0.6241) / 3.
    model = SensorModel(load_scenario("paper"), 3)
    assert model.v_table[0, 1] == pytest.approx((0.6 + 0.474 + 0.6241) / 3, abs=1e-12)


@pytest.mark.parametrize("j", range(3))
def test_v1_paper_by_enumeration(j):
    d, f = PAPER[j]
    model = SensorModel(load_scenario("paper"), 3)
    assert model.v_table[j, 0] == pytest.approx(1 / 3)
    assert model.v_table[j, 1] == pytest.approx(v_k(d, f, UNIFORM3, 1), abs=1e-13)


@pytest.mark.parametrize("k", [2, 3])
def test_vk_by_enumeration_of_sequences(k):
    d, f = PAPER[1]
    zmax = 40 if k == 2 else 26  # dropped mass < 3 * 0.3**24 ~ 1e-12 of the sum
    table = accuracy_given_environment(class_likelihood(np.array([d]), np.array([f]), 2),
                                       np.array(UNIFORM3), k)
    assert table[0, k] == pytest.approx(v_k(d, f, UNIFORM3, k, zmax=zmax), abs=1e-10)


def test_anticipated_accuracy_is_prior_average():
    model = SensorModel(load_scenario("paper"), 3)
    prior = np.array([[0.4, 0.3, 0.3]])
    a = model.anticipated_accuracy(prior)
    for k in range(4):
        assert a[0, k] == pytest.approx(sum(p * model.v_table[j, k] for j, p in enumerate(prior[0])))


@settings(max_examples=40, deadline=None)
@given(d=st.floats(0.05, 1.0), f=st.floats(0.0, 0.9), prior=st.lists(st.floats(0.01, 1.0), min_size=2, max_size=4))
def test_vk_non_decreasing_in_k(d, f, prior):
    p = np.array(prior) / sum(prior)
    table = accuracy_given_environment(class_likelihood(np.array([d]), np.array([f]), p.size - 1), p, 4)
    assert np.all(np.diff(table[0]) >= -1e-12)
    assert np.all(table <= 1 + 1e-12)


def _combined_reference(prior_env, envs, a, obj_prior, k, over, under):
    """C(k) by enumerating z- and y-sequences (z truncated far out) with loops."""
    m, n_x = len(envs), len(obj_prior)
    total = 0.0
    for zseq in itertools.product(range(14), repeat=k):
        lz = [[obj_prior[x] * np.prod([lik(z, x, *envs[j]) for z in zseq]) for x in range(n_x)] for j in range(m)]
        pz = [sum(row) for row in lz]
        w_val = [max(row) / pz[j] if pz[j] > 0 else 0.0 for j, row in enumerate(lz)]
        for yseq in itertools.product(range(m), repeat=k):
            py_w = [np.prod([a[y][j] for y in yseq]) for j in range(m)]
            joint = sum(prior_env[j] * pz[j] * py_w[j] for j in range(m))
            py = sum(prior_env[j] * py_w[j] for j in range(m))
            post = [prior_env[j] * py_w[j] / py for j in range(m)]
            est = bayes_estimate(post, w_val, over, under)
            total += joint * w_val[est]
    return total


@pytest.mark.parametrize("k", [1, 2])
def test_combined_accuracy_by_enumeration(k):
    scn = load_scenario("small")
    model = SensorModel(scn, 2)
    envs = list(zip(scn.detection, scn.false_alarm, strict=True))
    prior = np.array([[0.5, 0.5], [0.9, 0.1], [0.2, 0.8]])
    c = model.combined_accuracy(prior)
    for i in range(3):
        ref = _combined_reference(prior[i], envs, scn.env_sensor, scn.object_prior, k, scn.over, scn.under)
        # z truncated at 13 with F <= 0.3: dropped mass < k * 0.3**12 ~ 1e-6 relative; the rest is exact
        assert c[i, k] == pytest.approx(ref, abs=2e-6)


def test_combined_equals_anticipated_where_environment_known():
    # A known environment: delta* is always the true one, so C_i(k) = A_i(k).
    model = SensorModel(load_scenario("paper"), 3)
    prior = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(model.combined_accuracy(prior), anticipated_accuracy(prior, model.v_table), atol=1e-12)


def test_bayes_estimate_matches_brute_force_on_paper_prior():
    model = SensorModel(load_scenario("paper"), 3)
    for prior in ([0.15, 0.2, 0.65], [0.4, 0.3, 0.3], [0.15, 0.8, 0.05], [0.05, 0.05, 0.9]):
        got = int(bayes_environment_estimate(np.array(prior), model.v1, 3.0, 1.0))
        assert got == bayes_estimate(prior, list(model.v1), 3.0, 1.0)
