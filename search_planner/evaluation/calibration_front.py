"""The error–performance plane (docs/calibration.md): every rival a point, ``calibrated`` a front
over its weight ``μ``, and whether some point of the front dominates each rival.

All runs share the seed, so trial ``t`` draws the same truth and measurements for every method
and every ``μ``: the differences between a point of the front and a rival are paired.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from search_planner.evaluation.intervals import mean_ci, paired_difference_ci, wilson_ci
from search_planner.evaluation.monte_carlo import MODES, PAPER_METHODS, Evaluation, EvaluationResult
from search_planner.evaluation.robustness import LayoutTask, draw_layout, layout_document
from search_planner.model.scenario import Scenario, parse_scenario
from search_planner.planning.planner import Planner, PlanResult

RIVALS = PAPER_METHODS


@dataclass(frozen=True)
class Front:
    """The rivals' run and one run of ``calibrated`` per weight, on the same trials."""

    mode: str
    weights: tuple[float, ...]
    rivals: EvaluationResult
    calibrated: tuple[EvaluationResult, ...]  # one per weight

    def point(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """(error, performance) per trial of the front's ``index``-th weight."""
        run = self.calibrated[index]
        return run.error["calibrated"], run.performance["calibrated"]


def run_front(scenario: Scenario, mode: str, weights: Sequence[float], trials: int, seed: int, jobs: int = 1,
              scheduler: str | None = None, progress: Callable[[str], Callable[[int, int], None] | None] | None = None
              ) -> Front:
    """The rivals of ``mode`` and ``calibrated`` at every weight of ``weights``, ``trials`` trials each;
    ``progress(label)`` gives each run's progress callback."""
    def report(label: str) -> Callable[[int, int], None] | None:
        return None if progress is None else progress(label)

    rivals = Evaluation(scenario, mode, methods=RIVALS[mode]).run(trials, seed, jobs, report(f"{mode} rivals"),
                                                                   scheduler)
    runs = tuple(Evaluation(replace(scenario, calibration_weight=float(mu)), mode, methods=("calibrated",))
                 .run(trials, seed, jobs, report(f"{mode} mu={mu:g}"), scheduler) for mu in weights)
    return Front(mode, tuple(float(mu) for mu in weights), rivals, runs)


def comparison(error: np.ndarray, perf: np.ndarray, rival_error: np.ndarray, rival_perf: np.ndarray
               ) -> dict[str, Any]:
    """Paired differences (front point − rival) of error and performance with 95 % intervals, and
    ``dominates``: mean error no higher, mean performance no lower, and the error interval below 0
    or the performance interval above 0 (the better one excludes 0)."""
    d_err, d_perf = float(np.mean(error - rival_error)), float(np.mean(perf - rival_perf))
    ci_err, ci_perf = paired_difference_ci(error, rival_error), paired_difference_ci(perf, rival_perf)
    better = ci_err[1] < 0 or ci_perf[0] > 0
    return {"error_difference": d_err, "error_difference_ci": list(ci_err), "perf_difference": d_perf,
            "perf_difference_ci": list(ci_perf), "dominates": bool(d_err <= 0 and d_perf >= 0 and better)}


def _point(error: np.ndarray, perf: np.ndarray) -> dict[str, Any]:
    return {"error_mean": float(np.mean(error)), "error_mean_ci": list(mean_ci(error)),
            "perf_mean": float(np.mean(perf)), "perf_mean_ci": list(mean_ci(perf))}


def front_summary(front: Front) -> dict[str, Any]:
    """Points of the rivals and of the front, and per rival every weight's comparison and the
    weights that dominate it."""
    rivals = {r: _point(front.rivals.error[r], front.rivals.performance[r]) for r in RIVALS[front.mode]}
    points = [{"weight": mu, **_point(*front.point(i))} for i, mu in enumerate(front.weights)]
    verdicts = {}
    for rival in RIVALS[front.mode]:
        rows = [{"weight": mu, **comparison(*front.point(i), front.rivals.error[rival],
                                            front.rivals.performance[rival])} for i, mu in enumerate(front.weights)]
        verdicts[rival] = {"comparisons": rows, "dominating_weights": [r["weight"] for r in rows if r["dominates"]]}
    return {"mode": front.mode, "trials": front.rivals.trials, "seed": front.rivals.seed, "rivals": rivals,
            "front": points, "verdicts": verdicts}


def proxy_plane(scenario: Scenario, weights: Sequence[float]) -> dict[str, Any]:
    """Combined mode, the planner's own coordinates of every path scored with ``C`` (the rivals but
    ``no-env``, and the front's path at each weight): expected value ``Σ_i log C_i(k_i)``, proxy
    error ``Σ_i E|d_i|``, expected signed error ``Σ_i E[d_i]`` and the root-mean-square mission
    error ``√E[(Σ_i d_i)²] = √(Σ_i Var d_i + (Σ_i E[d_i])²)`` (exact: cells are independent). Each
    front path maximises ``value − μ·proxy``."""
    planner = Planner(scenario)
    max_visits = planner.lanes("combined").max_visits
    value = planner.cell_values("combined", "proposed", scenario.env_prior)
    error = planner.model.forecast_error(scenario.env_prior, max_visits, True)
    signed = planner.model.forecast_error(scenario.env_prior, max_visits, True, "signed")
    square = planner.model.forecast_error(scenario.env_prior, max_visits, True, "square")
    cells = np.arange(scenario.n_cells)

    def coordinates(result: PlanResult) -> dict[str, float]:
        k = result.visit_counts().ravel()
        mean, second = signed[cells, k], square[cells, k]
        return {"value": float(value[cells, k].sum()), "error": float(error[cells, k].sum()),
                "signed": float(mean.sum()), "rms": float(np.sqrt(np.sum(second - mean**2) + mean.sum() ** 2))}

    rivals = {r: coordinates(planner.plan("combined", r)) for r in RIVALS["combined"] if r != "no-env"}
    front = [{"weight": float(mu), **coordinates(Planner(replace(scenario, calibration_weight=float(mu)))
                                                 .plan("combined", "calibrated"))} for mu in weights]
    return {"rivals": rivals, "front": front}


# ------------------------------------------------------------------ random layouts


@dataclass(frozen=True)
class FrontLayoutTask:
    """One random layout (as ``robustness`` draws it) whose fronts to measure in ``modes`` (picklable)."""

    index: int
    document: dict[str, Any]
    name: str
    trials: dict[str, int]  # per mode
    seed: int
    weights: dict[str, tuple[float, ...]]  # per mode


def run_front_layout(task: FrontLayoutTask) -> dict[str, Any]:
    """Per mode: the rivals that some weight of the front dominates on this layout's trials."""
    out: dict[str, Any] = {"index": task.index}
    try:
        layout, trial_seed = draw_layout(LayoutTask(task.index, task.document, task.name, 0, task.seed))
        scenario = parse_scenario(layout_document(task.document, layout), f"{task.name} layout {task.index}")
        for mode, weights in task.weights.items():
            summary = front_summary(run_front(scenario, mode, weights, task.trials[mode], trial_seed))
            out[mode] = {rival: v["dominating_weights"] for rival, v in summary["verdicts"].items()}
    except Exception as exc:  # noqa: BLE001 -- one failing layout must not lose the others
        out["error"] = f"{type(exc).__name__}: {exc}"
    return out


def layout_shares(per_layout: list[dict[str, Any]]) -> dict[str, Any]:
    """Per mode and rival: the share of layouts where some weight dominates it, with its Wilson interval."""
    good = [e for e in per_layout if "error" not in e]
    out: dict[str, Any] = {"layouts": len(good), "failed": [e for e in per_layout if "error" in e]}
    for mode in (m for m in MODES if good and m in good[0]):
        out[mode] = {}
        for rival in RIVALS[mode]:
            k, n = sum(bool(e[mode][rival]) for e in good), len(good)
            out[mode][rival] = {"share": k / n, "count": k, "ci": list(wilson_ci(k, n))}
    return out


def run_front_layouts(document: dict[str, Any], name: str, layouts: int, trials: dict[str, int], seed: int,
                      weights: dict[str, tuple[float, ...]], mapper: Callable[..., list],
                      progress: Callable[[int, int], None] | None = None) -> tuple[dict[str, Any], list[dict]]:
    """(shares, per-layout results) over the ``layouts`` random layouts ``robustness`` draws with ``seed``."""
    tasks = [FrontLayoutTask(i, document, name, trials, seed, weights) for i in range(layouts)]
    per_layout = mapper(run_front_layout, tasks, progress=progress)
    return layout_shares(per_layout), per_layout
