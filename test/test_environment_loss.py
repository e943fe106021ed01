"""The over/under loss, the Bayes estimate delta* (eq. optimalEhat) and R(y)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from search_planner.model.environment_loss import (
    bayes_environment_estimate,
    expected_loss,
    linear_loss,
    uncertainty_reduction,
)
from test.reference import expected_loss as ref_loss

VALUES = np.array([0.2, 0.5, 0.9])  # already ascending: w1 < w2 < w3


def test_linear_loss_names_costs_by_meaning():
    # estimate better than truth (0.9 vs 0.5): over * 0.4; worse (0.5 vs 0.9): under * 0.4
    assert linear_loss(0.5, 0.9, over=3.0, under=1.0) == pytest.approx(1.2)
    assert linear_loss(0.9, 0.5, over=3.0, under=1.0) == pytest.approx(0.4)
    assert linear_loss(0.5, 0.5, over=3.0, under=1.0) == 0.0


@pytest.mark.parametrize(
    ("belief", "expected"),
    [
        ([0.25, 0.25, 0.5], 1),  # F(1) = 0.25 = tau exactly -> l = 1 -> w2
        ([0.30, 0.30, 0.4], 0),  # F(1) = 0.3 > tau: no n qualifies -> w1 (the lowest)
        ([0.10, 0.10, 0.8], 2),  # F(2) = 0.2 <= tau -> l = 2 -> w3
        ([0.00, 0.25, 0.75], 2),  # F(1) = 0, F(2) = 0.25 = tau -> l = 2 -> w3
        ([1.00, 0.00, 0.00], 0),
        ([0.00, 0.00, 1.00], 2),
    ],
)
def test_bayes_estimate_crafted(belief, expected):
    # over = 3, under = 1: tau = under / (under + over) = 0.25
    assert int(bayes_environment_estimate(np.array(belief), VALUES, over=3.0, under=1.0)) == expected


def test_bayes_estimate_uses_value_order_not_index_order():
    # values [0.9, 0.2, 0.5]: order w2 < w3 < w1. belief [0.5, 0.25, 0.25]:
    # F(1) = q(w2) = 0.25 <= tau, F(2) = 0.5 > tau -> l = 1 -> second in order = w3 (index 2)
    got = bayes_environment_estimate(np.array([0.5, 0.25, 0.25]), np.array([0.9, 0.2, 0.5]), 3.0, 1.0)
    assert int(got) == 2


def test_bayes_estimate_tau_one_third_tie():
    # over = 2, under = 1: tau = 1/3; uniform belief: F(1) = 1/3 = tau -> w2
    got = bayes_environment_estimate(np.full(3, 1 / 3), VALUES, over=2.0, under=1.0)
    assert int(got) == 1


def test_bayes_estimate_ties_in_value_are_stable():
    # w1 and w2 tie in value; stable order keeps w1 first: F(1) = 0.2 <= 0.25, F(2) = 0.4 -> w2
    got = bayes_environment_estimate(np.array([0.2, 0.2, 0.6]), np.array([0.5, 0.5, 0.9]), 3.0, 1.0)
    assert int(got) == 1


@settings(max_examples=200, deadline=None)
@given(q=st.lists(st.floats(0.0, 1.0), min_size=2, max_size=5), data=st.data(),
       over=st.floats(0.1, 10.0), under=st.floats(0.1, 10.0))
def test_bayes_estimate_minimises_expected_loss(q, data, over, under):
    if sum(q) == 0:
        q[0] = 1.0
    q = [v / sum(q) for v in q]
    values = data.draw(st.lists(st.floats(0.0, 1.0), min_size=len(q), max_size=len(q)))
    est = int(bayes_environment_estimate(np.array(q), np.array(values), over, under))
    best = min(ref_loss(q, values, e, over, under) for e in range(len(q)))
    assert ref_loss(q, values, est, over, under) <= best + 1e-9
    assert expected_loss(np.array(q), np.array(values), np.array(est), over, under) == pytest.approx(
        ref_loss(q, values, est, over, under), abs=1e-12)


def _reduction_reference(prior, a, values, over, under):
    from test.reference import bayes_estimate
    m = len(prior)
    risk0 = ref_loss(prior, values, bayes_estimate(prior, values, over, under), over, under)
    out = []
    for y in range(m):
        py = sum(a[y][j] * prior[j] for j in range(m))
        if py == 0:
            out.append(0.0)
            continue
        post = [a[y][j] * prior[j] / py for j in range(m)]
        out.append(risk0 - ref_loss(post, values, bayes_estimate(post, values, over, under), over, under))
    return out


def test_reduction_matches_reference():
    a = np.array([[0.9, 0.04, 0.03], [0.05, 0.92, 0.03], [0.05, 0.04, 0.94]])
    prior = np.array([[0.4, 0.3, 0.3], [0.15, 0.2, 0.65], [1.0, 0.0, 0.0]])
    got = uncertainty_reduction(prior, a, VALUES, 3.0, 1.0)
    for i in range(3):
        np.testing.assert_allclose(got[i], _reduction_reference(list(prior[i]), a, list(VALUES), 3.0, 1.0),
                                   atol=1e-12)
    np.testing.assert_array_equal(got[2], 0.0)  # known environment: nothing to reduce


def test_reduction_zero_where_y_impossible():
    a = np.array([[1.0, 0.0], [0.0, 1.0]])  # perfect sensor
    got = uncertainty_reduction(np.array([[1.0, 0.0]]), a, np.array([0.3, 0.8]), 3.0, 1.0)
    assert got[0, 1] == 0.0


@settings(max_examples=150, deadline=None)
@given(m=st.integers(2, 4), data=st.data())
def test_expected_reduction_non_negative(m, data):
    prior = np.array(data.draw(st.lists(st.floats(0.0, 1.0), min_size=m, max_size=m))) + 1e-9
    prior /= prior.sum()
    a = np.array(data.draw(st.lists(st.lists(st.floats(0.01, 1.0), min_size=m, max_size=m), min_size=m, max_size=m)))
    a /= a.sum(axis=0, keepdims=True)
    values = np.array(data.draw(st.lists(st.floats(0.0, 1.0), min_size=m, max_size=m)))
    over, under = data.draw(st.floats(0.1, 5.0)), data.draw(st.floats(0.1, 5.0))
    r = uncertainty_reduction(prior[None], a, values, over, under)[0]
    p_y = a @ prior
    assert float(p_y @ r) >= -1e-12
