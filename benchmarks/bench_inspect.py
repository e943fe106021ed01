"""Target (issue 2): `inspect` of the paper scenario, max_visits 3, under 2 s including C_i(k).

Baseline, measured in the same run: C_i(k) by enumerating truncated z-sequences (the naive method
the evidence classes replace) for the paper's five region priors.
"""

from __future__ import annotations

import itertools

import numpy as np

from search_planner.cli.inspect_report import inspect_scenario
from search_planner.model.environment_loss import bayes_environment_estimate
from search_planner.model.evidence import environment_evidence
from search_planner.model.likelihood import search_likelihood, truncation_point
from search_planner.model.scenario import load_scenario
from search_planner.model.sensor_model import SensorModel

from .timing import best_of, table


def naive_combined_accuracy(scenario, priors: np.ndarray, k: int) -> np.ndarray:
    """C(k) by explicit truncated z-sequences (tail <= 1e-12), vectorised over y-multisets only."""
    z_max = truncation_point(scenario.detection, scenario.false_alarm, scenario.max_count)
    lik = search_likelihood(np.arange(z_max + 1), scenario.detection, scenario.false_alarm, scenario.max_count)
    p_t = environment_evidence(scenario.env_sensor, k)
    out = np.zeros(len(priors))
    for seq in itertools.product(range(z_max + 1), repeat=k):
        joint = np.prod(lik[:, :, list(seq)], axis=-1) * scenario.object_prior  # [m, X]
        p_z = joint.sum(axis=1)
        w = np.divide(joint.max(axis=1), p_z, out=np.zeros_like(p_z), where=p_z > 0)
        for u, prior in enumerate(priors):
            jt = prior[:, None] * p_t
            post = (jt / jt.sum(axis=0)).T
            est = bayes_environment_estimate(post, w, scenario.over, scenario.under)
            out[u] += np.sum((p_z[:, None] * jt).sum(axis=0) * w[est])
    return out


def main() -> None:
    scenario = load_scenario("paper")
    t_inspect = best_of(lambda: inspect_scenario(scenario), repeat=5)
    priors = np.unique(scenario.env_prior, axis=0)
    model = SensorModel(scenario, 2)
    t_ours_c2 = best_of(lambda: model.combined_accuracy(priors), repeat=5)
    t_naive_c2 = best_of(lambda: naive_combined_accuracy(scenario, priors, 2), repeat=1)
    err = np.max(np.abs(model.combined_accuracy(priors)[:, 2] - naive_combined_accuracy(scenario, priors, 2)))
    rows = [
        ["inspect paper (kmax 3, all tables)", f"{t_inspect * 1e3:.1f} ms", "< 2000 ms",
         "yes" if t_inspect < 2 else "NO", ""],
        ["C_i(k<=2), 5 priors: evidence classes", f"{t_ours_c2 * 1e3:.2f} ms", "", "",
         f"{t_naive_c2 / t_ours_c2:.0f}x faster"],
        ["C_i(k<=2), 5 priors: naive z-sequences", f"{t_naive_c2 * 1e3:.0f} ms", "", "",
         f"max |diff| {err:.1e}"],
    ]
    print(table("benchmark: inspect (issue 2)", ["case", "time", "target", "met", "ratio"], rows))
