"""``search-planner inspect``: the model tables of a scenario (docs/cli.md)."""

from __future__ import annotations

from typing import Any

import numpy as np

from search_planner.model.scenario import Scenario
from search_planner.model.sensor_model import SensorModel


def inspect_scenario(scenario: Scenario) -> dict[str, Any]:
    """The JSON object of ``inspect``; ``kmax`` is the search mission's ``max_visits``."""
    k_max = scenario.mission("search").max_visits
    model = SensorModel(scenario, k_max)
    prior = scenario.env_prior
    return {
        "likelihood": model.truncated_likelihood.tolist(),
        "V": model.v_table.tolist(),
        "cell_accuracy": model.anticipated_accuracy(prior).tolist(),
        "combined_accuracy": model.combined_accuracy(prior).tolist(),
        "reduction": model.uncertainty_reduction(prior).tolist(),
        "entropy_gain": model.environment_entropy_gain(prior).tolist(),
        "bayes_estimate": [int(v) for v in model.bayes_estimate(prior)],
        **survey_masks(scenario),
    }


def survey_masks(scenario: Scenario) -> dict[str, list[list[bool]]]:
    """``survey`` (the cells passes measure) and ``blocked`` (no-go) ``[rows][cols]`` (docs/survey-areas.md)."""
    geometry = scenario.geometry
    return {"survey": geometry.survey.tolist(), "blocked": geometry.blocked_grid().tolist()}


def format_inspection(scenario: Scenario, report: dict[str, Any]) -> str:
    """A readable summary: per environment V_k, per region A/C/R/J and delta*."""
    lines = [f"scenario {scenario.name}: {scenario.rows}x{scenario.cols} cells, "
             f"{scenario.n_env} environments, objects 0..{scenario.max_count}"]
    if scenario.lanes is not None:
        lines += survey_summary(scenario)
    v = np.array(report["V"])
    lines.append("")
    lines.append("environment  D     F     " + "  ".join(f"V_{k:<5d}" for k in range(v.shape[1])))
    for j, name in enumerate(scenario.env_names):
        lines.append(f"{name:<12s} {scenario.detection[j]:.3f} {scenario.false_alarm[j]:.3f} "
                     + "  ".join(f"{x:.5f}" for x in v[j]))
    lines.append("")
    lines.append("region  cells  A_i(k) k=0..              C_i(k) k=0..              "
                 "R_i(y) y=1..           J(E)    delta*")
    seen: dict[str, int] = {}
    for i, region in enumerate(scenario.region_names):
        seen.setdefault(region, i)
    for region, i in seen.items():
        count = scenario.region_names.count(region)
        a = " ".join(f"{x:.4f}" for x in report["cell_accuracy"][i])
        c = " ".join(f"{x:.4f}" for x in report["combined_accuracy"][i])
        r = " ".join(f"{x:+.4f}" for x in report["reduction"][i])
        lines.append(f"{region:<7s} {count:>5d}  {a:<25s} {c:<25s} {r:<22s} {report['entropy_gain'][i]:.4f}  "
                     f"{scenario.env_names[report['bayes_estimate'][i]]}")
    z_max = len(report["likelihood"][0][0]) - 1
    lines.append("")
    lines.append(f"likelihood table: z = 0..{z_max} (dropped mass <= 1e-12 for every (x, w))")
    return "\n".join(lines)


def survey_summary(scenario: Scenario) -> list[str]:
    """The survey area's lanes: per row with a run its columns and edge cells (docs/survey-areas.md)."""
    from search_planner.model.lane_geometry import EAST, WEST

    g = scenario.lanes
    first, last = g.run_rows
    lines = [f"survey area: {int(g.survey.sum())} survey cells, {int(g.blocked_grid().sum())} blocked cells, "
             f"runs on rows {first}..{last}, grid rotated {scenario.rotation:g} degrees"]
    for r in range(first, last + 1):
        lines.append(f"  row {r:>3d}: columns {g.run_start[r]}..{g.run_end[r]}, "
                     f"edge cells ({r}, {g.edge_col(r, WEST)}) west, ({r}, {g.edge_col(r, EAST)}) east")
    return lines
