"""Search-sensor likelihood (eq. likelihood_search), its truncation and the evidence classes."""

import numpy as np
import pytest

from search_planner.model.likelihood import (
    class_likelihood,
    environment_sensor_from_accuracy,
    search_likelihood,
    tail_mass,
    truncation_point,
)
from test.reference import lik

# Paper environment w1: D = 0.65, F = 0.40, L = 2. Worked by hand from
# P(z|x) = sum_k C(x,k) D^k (1-D)^(x-k) (1-F) F^(z-k):
# x = 0: (1-F) F^z                      -> 0.6, 0.24, 0.096, 0.0384
# x = 1: 0.35*0.6*0.4^z + 0.65*0.6*0.4^(z-1)
#        z=0: 0.21; z=1: 0.084+0.39 = 0.474; z=2: 0.0336+0.156 = 0.1896; z=3: 0.01344+0.0624 = 0.07584
# x = 2: 0.1225*0.6*0.4^z + 0.455*0.6*0.4^(z-1) + 0.4225*0.6*0.4^(z-2)
#        z=0: 0.0735; z=1: 0.0294+0.273 = 0.3024; z=2: 0.01176+0.1092+0.2535 = 0.37446;
#        z=3: 0.004704+0.04368+0.1014 = 0.149784
HAND_W1 = [
    [0.6, 0.24, 0.096, 0.0384],
    [0.21, 0.474, 0.1896, 0.07584],
    [0.0735, 0.3024, 0.37446, 0.149784],
]


def test_paper_w1_by_hand():
    table = search_likelihood(np.arange(4), np.array([0.65]), np.array([0.40]), 2)[0]
    np.testing.assert_allclose(table, HAND_W1, rtol=0, atol=1e-15)


def test_matches_reference_for_paper_environments():
    d = np.array([0.65, 0.8, 0.95])
    f = np.array([0.4, 0.3, 0.05])
    table = search_likelihood(np.arange(12), d, f, 2)
    for j in range(3):
        for x in range(3):
            for z in range(12):
                assert table[j, x, z] == pytest.approx(lik(z, x, d[j], f[j]), abs=1e-15)


def test_truncation_drops_at_most_1e12():
    d = np.array([0.65, 0.8, 0.95])
    f = np.array([0.4, 0.3, 0.05])
    z_max = truncation_point(d, f, 2)
    table = search_likelihood(np.arange(z_max + 1), d, f, 2)
    dropped = 1.0 - table.sum(axis=-1)
    assert dropped.max() <= 1e-12
    # and Z is the smallest such: one fewer drops more than 1e-12 for some (x, w)
    assert (1.0 - table[:, :, :-1].sum(axis=-1)).max() > 1e-12


def test_tail_mass_against_long_sum():
    d = np.array([0.65, 0.3])
    f = np.array([0.4, 0.7])
    for z_max in (2, 3, 7):
        long = search_likelihood(np.arange(z_max + 1, 400), d, f, 2).sum(axis=-1)
        np.testing.assert_allclose(tail_mass(z_max, d, f, 2), long, rtol=1e-10, atol=1e-300)


def test_no_false_alarms_and_perfect_detection():
    # D = 1, F = 0: the sensor counts exactly: P(z|x) = [z == x].
    table = search_likelihood(np.arange(5), np.array([1.0]), np.array([0.0]), 2)[0]
    np.testing.assert_array_equal(table, np.eye(3, 5))
    classes = class_likelihood(np.array([1.0]), np.array([0.0]), 2)[0]
    np.testing.assert_array_equal(classes[:, 3], [0.0, 0.0, 0.0])  # z > L impossible
    # F = 0, D = 0.5: binomial thinning, no mass beyond x.
    table = search_likelihood(np.arange(4), np.array([0.5]), np.array([0.0]), 2)[0]
    np.testing.assert_allclose(table[2], [0.25, 0.5, 0.25, 0.0])
    assert truncation_point(np.array([0.5]), np.array([0.0]), 2) == 2


def test_classes_sum_to_one():
    cl = class_likelihood(np.array([0.65, 0.8, 1.0]), np.array([0.4, 0.0, 0.3]), 3)
    np.testing.assert_allclose(cl.sum(axis=-1), 1.0, atol=1e-15)


def test_environment_sensor_from_diagonal():
    # Paper: a11 = 0.9 -> a21 = a31 = 0.05.
    a = environment_sensor_from_accuracy(np.array([0.9, 0.92, 0.94]))
    np.testing.assert_allclose(a[:, 0], [0.9, 0.05, 0.05])
    np.testing.assert_allclose(a[:, 2], [0.03, 0.03, 0.94])
    np.testing.assert_allclose(a.sum(axis=0), 1.0)


def _exact_log_likelihood(z: int, x: int, d: float, f: float) -> float:
    """log P(z | x, w) in exact rational arithmetic on the doubles' own values (no underflow)."""
    from fractions import Fraction
    from math import comb, log

    d, f = Fraction(d), Fraction(f)
    p = sum(comb(x, k) * d**k * (1 - d) ** (x - k) * (1 - f) * f ** (z - k) for k in range(min(x, z) + 1))
    return log(p.numerator) - log(p.denominator)


def test_large_counts_keep_a_finite_log_likelihood():
    """A count so large that F^z underflows (z = 1000 on paper) is still evidence, not impossible:
    its log-likelihood matches exact arithmetic; small counts are bit for bit the log of the table."""
    from search_planner.model.likelihood import search_log_likelihood
    from search_planner.model.scenario import load_scenario

    s = load_scenario("paper")
    z = np.array([0, 2, 1000])
    got = search_log_likelihood(z, s.detection, s.false_alarm, s.max_count)
    assert np.array_equal(got[..., :2], np.log(search_likelihood(z[:2], s.detection, s.false_alarm, s.max_count)))
    for j in range(s.n_env):
        for x in range(s.max_count + 1):
            assert got[j, x, 2] == pytest.approx(_exact_log_likelihood(1000, x, s.detection[j], s.false_alarm[j]),
                                                 rel=1e-12)
    f0 = search_log_likelihood(np.array([3]), np.array([0.9]), np.array([0.0]), 2)  # F = 0: z > x impossible
    assert np.all(np.isneginf(f0[0, :, 0]))


def test_a_large_count_moves_the_belief_instead_of_resetting_it():
    """On paper, five z = 2 then one z = 1000 at a cell: the object belief is the exact posterior
    (mixture over the prior environments, docs/model.md), not the prior; later counts still count."""
    from fractions import Fraction
    from math import exp

    from search_planner.model.belief import SEARCH, BeliefState
    from search_planner.model.scenario import load_scenario

    s = load_scenario("paper")
    cell = 0
    state = BeliefState(s)
    counts = [2] * 5 + [1000, 0]
    for z in counts:
        state.apply(SEARCH, cell, z)
    want = np.zeros(s.max_count + 1)
    for j in range(s.n_env):
        logs = [sum(_exact_log_likelihood(z, x, s.detection[j], s.false_alarm[j]) for z in counts)
                + np.log(s.object_prior[x]) for x in range(s.max_count + 1)]
        top = max(logs)
        weights = [Fraction(exp(v - top)) for v in logs]
        want += s.env_prior[cell, j] * np.array([float(w / sum(weights)) for w in weights])
    assert state.objects()[cell] == pytest.approx(want, rel=1e-9)
    assert not np.allclose(state.objects()[cell], s.object_prior)


@pytest.mark.parametrize("name", ["small", "paper"])
def test_the_object_belief_does_not_depend_on_a_large_count(name):
    """For z >= L the likelihood factorises and P(x | z, w) does not depend on z: one detection of
    z = L, 1,000 or 10^6 (the largest accepted) gives the same object belief, within the rounding
    of a log-likelihood of size |z log F| <= 3e6 (one ulp, 4.7e-10, in the log odds)."""
    from search_planner.model.belief import MAX_SEARCH_COUNT, SEARCH, BeliefState
    from search_planner.model.scenario import load_scenario

    s = load_scenario(name)
    beliefs = []
    for z in (s.max_count, 1000, MAX_SEARCH_COUNT):
        state = BeliefState(s)
        state.apply(SEARCH, 4, z)
        beliefs.append(state.objects()[4])
    assert MAX_SEARCH_COUNT == 10**6
    for other in beliefs[1:]:
        assert other == pytest.approx(beliefs[0], abs=1e-9)
