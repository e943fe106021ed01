"""Entropy gains J(E), J^X and the Bayes updates with the impossible-evidence rule."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from search_planner.model.entropy import entropy, environment_entropy_gain, object_entropy_gain
from search_planner.model.likelihood import class_likelihood, search_likelihood
from search_planner.model.posterior import (
    environment_posterior,
    mixture_object_posterior,
    object_posterior_given_environment,
)
from test.reference import lik, z_range


def test_environment_entropy_gain_is_binary_channel_information():
    # Uniform prior over 2 environments through a symmetric sensor of accuracy a:
    # J = H(E) - E_y H(E|y) = log 2 - H_b(a) (mutual information of a binary symmetric channel).
    for acc in (0.6, 0.9, 0.99):
        a = np.array([[acc, 1 - acc], [1 - acc, acc]])
        hb = -(acc * math.log(acc) + (1 - acc) * math.log(1 - acc))
        assert environment_entropy_gain(np.array([[0.5, 0.5]]), a)[0] == pytest.approx(math.log(2) - hb)


def test_known_environment_has_no_entropy_gain():
    a = np.array([[0.9, 0.05, 0.03], [0.05, 0.92, 0.03], [0.05, 0.03, 0.94]])
    assert environment_entropy_gain(np.array([[1.0, 0.0, 0.0]]), a)[0] == pytest.approx(0.0, abs=1e-15)


def test_object_entropy_gain_single_environment_by_enumeration():
    d, f, prior = 0.8, 0.3, [0.5, 0.3, 0.2]
    h0 = -sum(p * math.log(p) for p in prior)
    expected_h = 0.0
    for z in z_range(f, 2):
        joint = [prior[x] * lik(z, x, d, f) for x in range(3)]
        pz = sum(joint)
        expected_h += -sum(j * math.log(j / pz) for j in joint if j > 0)
    cl = class_likelihood(np.array([d]), np.array([f]), 2)
    got = object_entropy_gain(np.array([[1.0]]), cl, np.array(prior), np.array([[1.0]]), 1)[0]
    assert got == pytest.approx(h0 - expected_h, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(zs=st.lists(st.integers(0, 8), min_size=1, max_size=5),
       prior=st.lists(st.floats(0.01, 1), min_size=3, max_size=3))
def test_posteriors_are_distributions_and_order_free(zs, prior):
    d = np.array([0.65, 0.8, 0.95])
    f = np.array([0.4, 0.3, 0.05])
    p = np.array(prior) / sum(prior)
    with np.errstate(divide="ignore"):
        log_lik = np.log(search_likelihood(np.array(zs), d, f, 2)).sum(axis=-1)
        log_rev = np.log(search_likelihood(np.array(zs[::-1]), d, f, 2)).sum(axis=-1)
    post, ev = object_posterior_given_environment(log_lik, p)
    np.testing.assert_allclose(post.sum(axis=-1), 1.0)
    assert np.all(post >= 0) and np.all(ev > 0)
    np.testing.assert_allclose(object_posterior_given_environment(log_rev, p)[0], post, atol=1e-12)
    # sequential = batch
    seq = p
    for z in zs:
        seq, _ = object_posterior_given_environment(np.log(search_likelihood(z, d, f, 2)), seq)
    np.testing.assert_allclose(seq, post, atol=1e-10)


def test_impossible_evidence_drops_the_environment():
    # w1 has no false alarms: z = 3 > L = 2 is impossible there, so only w2 remains.
    d, f = np.array([0.9, 0.8]), np.array([0.0, 0.3])
    prior_x = np.full(3, 1 / 3)
    with np.errstate(divide="ignore"):
        post_w, ev_w = object_posterior_given_environment(np.log(search_likelihood(3, d, f, 2)), prior_x)
    assert ev_w[0] == 0.0 and np.all(post_w[0] == 0.0)
    env_post, _ = environment_posterior(np.log([0.7, 0.2]), np.array([0.5, 0.5]))
    mixed = mixture_object_posterior(post_w, ev_w, env_post, prior_x)
    np.testing.assert_allclose(mixed, post_w[1])
    # If every environment is impossible, the prior is used.
    none_left = mixture_object_posterior(post_w, np.zeros(2), env_post, prior_x)
    np.testing.assert_allclose(none_left, prior_x)


def test_entropy_nats():
    assert entropy(np.array([0.5, 0.5])) == pytest.approx(math.log(2))
    assert entropy(np.array([1.0, 0.0])) == 0.0
