"""VisitBeliefs (the faster open-loop trial) against the pre-change trial kept here as the
reference: folding every visit into a CellEvidence one by one. Equal bit for bit."""

import numpy as np
import pytest

from search_planner.evaluation.monte_carlo import ACCURACY_FLOOR, MODES, Evaluation
from search_planner.evaluation.visit_beliefs import VisitBeliefs
from search_planner.model.accuracy import estimated_accuracy_combined
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.posterior import mixture_object_posterior
from search_planner.model.scenario import load_scenario


def reference_trial(evaluation: Evaluation, index: int, seed: int) -> dict[str, tuple[float, float, tuple]]:
    """The open-loop trial as it was before VisitBeliefs (commit 4bc3659's algorithm)."""
    s = evaluation.scenario
    truth, tables = evaluation.draws(index, seed)
    out = {}
    for method in MODES[evaluation.mode]:
        evidence = CellEvidence.empty(s)
        if evaluation.mode == "combined":
            counts = evaluation.counts[method]
            evidence.add_search(s, *tables.visits(counts, tables.z))
            post, p_z = evidence.object_posteriors(s)
            if method == "no-env":
                anticipated = mixture_object_posterior(post, p_z, s.env_prior, s.object_prior).max(axis=-1)
            else:
                evidence.add_environment(s, *tables.visits(counts, tables.y))
                anticipated = estimated_accuracy_combined(post, evidence.environment_belief(s), s.over, s.under)
        else:
            if method == "none":
                counts = evaluation.counts["none"]
            else:
                evidence.add_environment(s, *tables.visits(evaluation.counts[method], tables.y))
                replanned = evaluation.planner.plan("search", "proposed", env_belief=evidence.environment_belief(s))
                counts = replanned.visit_counts().ravel()
            evidence.add_search(s, *tables.visits(counts, tables.z))
            post, p_z = evidence.object_posteriors(s)
            anticipated = mixture_object_posterior(post, p_z, evidence.environment_belief(s), s.object_prior).max(-1)
        actual = post[np.arange(s.n_cells), truth.environment].max(axis=-1)
        searched = counts > 0
        log_a = np.log(np.maximum(actual[searched], ACCURACY_FLOOR))
        log_hat = np.log(np.maximum(anticipated[searched], ACCURACY_FLOOR))
        out[method] = (abs(float(log_hat.sum() - log_a.sum())), float(np.sum(log_a - np.log(np.max(s.object_prior)))),
                       (counts.tolist(), evidence.log_lik_z.tobytes(), evidence.log_lik_y.tobytes(),
                        evidence.environment_belief(s).tobytes(), evidence.object_belief(s).tobytes()))
    return out


@pytest.mark.parametrize("name", ["small", "paper"])
@pytest.mark.parametrize("mode", ["separate", "combined"])
def test_trials_equal_the_visit_by_visit_reference(name, mode):
    evaluation = Evaluation(load_scenario(name), mode)
    s = evaluation.scenario
    for seed, index in [(0, 0), (0, 1), (3, 17), (11, 250), (2026, 9999)]:
        expected = reference_trial(evaluation, index, seed)
        got, records = evaluation.trial(index, seed, keep=True)
        truth, tables = evaluation.draws(index, seed)
        beliefs = VisitBeliefs.of(s, tables)
        for method in MODES[mode]:
            err, perf, (counts, log_z, log_y, env, objects) = expected[method]
            assert got[method] == (err, perf)  # bit for bit
            assert records[method].search_counts.tolist() == counts
            assert records[method].environment_belief.tobytes() == env
            assert records[method].object_belief.tobytes() == objects
            evidence = evaluation.fly(tables, truth, method, index, seed, beliefs)[3]
            assert evidence.log_lik_z.tobytes() == log_z and evidence.log_lik_y.tobytes() == log_y


def test_beliefs_after_k_visits_by_hand():
    # one cell of 'small', its first visits read z = (2, 0, 1) and y = (1, 1, 0): the posterior after
    # k visits is prior x product of the first k likelihoods, normalised (written out here)
    from search_planner.evaluation.simulation import MeasurementTables
    from test.reference import lik

    s = load_scenario("small")
    k_cells = s.n_cells
    z = np.zeros((k_cells, 3), dtype=np.int64)
    y = np.zeros((k_cells, 3), dtype=np.int64)
    z[5], y[5] = (2, 0, 1), (1, 1, 0)
    beliefs = VisitBeliefs.of(s, MeasurementTables(z, y))
    for k in range(4):
        counts = np.zeros(k_cells, dtype=np.int64)
        counts[5] = k
        post, p_z = beliefs.search(counts)
        env = beliefs.environment_belief(counts)
        for j in range(s.n_env):
            joint = [s.object_prior[x] * np.prod([lik(int(v), x, s.detection[j], s.false_alarm[j]) for v in z[5, :k]])
                     for x in range(s.max_count + 1)]
            assert p_z[5, j] == pytest.approx(sum(joint), rel=1e-12)
            np.testing.assert_allclose(post[5, j], np.array(joint) / sum(joint), rtol=1e-12)
        w = [s.env_prior[5, j] * np.prod([s.env_sensor[v][j] for v in y[5, :k]]) for j in range(s.n_env)]
        np.testing.assert_allclose(env[5], np.array(w) / sum(w), rtol=1e-12)
        np.testing.assert_array_equal(env[0], beliefs.environment_belief(np.zeros(k_cells, dtype=np.int64))[0])
