"""Monte Carlo evaluation of the planning methods (docs/evaluation.md, paper §VII).

Every trial draws the truth and the measurement of every possible visit once, from its own
generator ``default_rng([seed, trial])``; all methods read the same draws (common random
numbers, a paired comparison), and results do not depend on how trials are split between worker
processes. In separate mode the characterization vehicle's ``y`` at a cell's ``v``-th visit and the
search vehicle's ``z`` come from the same tables.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from search_planner.evaluation.intervals import mean_ci, paired_difference_ci, reduction_ci
from search_planner.evaluation.pass_ends import first_pass_end
from search_planner.evaluation.simulation import MeasurementTables, Truth, draw_truth
from search_planner.evaluation.visit_beliefs import VisitBeliefs, visit_evidence
from search_planner.model.accuracy import estimated_accuracy_combined
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.forecast_error import ACCURACY_FLOOR
from search_planner.model.posterior import mixture_object_posterior
from search_planner.model.scenario import Scenario, ScenarioError
from search_planner.parallel import map_chunks
from search_planner.planning.base import LanePlan
from search_planner.planning.flight_state import past_visits, state_on_path
from search_planner.planning.planner import Planner, PlanResult

# The methods of the paper's study per mode, and those this study flies (plus ours: docs/calibration.md).
PAPER_METHODS = {"separate": ("proposed", "entropy", "none"),
                 "combined": ("proposed", "entropy", "lawnmower", "no-env")}
MODES = {mode: (*methods, "calibrated") for mode, methods in PAPER_METHODS.items()}
# Separate mode: each method's (characterization method, search method); `none` flies no
# characterization leg and searches with `proposed` on the prior.
SEPARATE_LEGS = {"proposed": ("proposed", "proposed"), "entropy": ("entropy", "proposed"),
                 "calibrated": ("proposed", "calibrated")}
REPLAN = ("never", "pass")
BASELINE = {"separate": "none", "combined": "no-env"}
CHUNK = 200

# The missions each mode flies: separate, the characterization vehicle then the search vehicle;
# combined, the one vehicle with both sensors.
FLOWN = {"separate": ("characterization", "search"), "combined": ("combined",)}


def check_flown_missions(scenario: Scenario, mode: str) -> None:
    """A :class:`ScenarioError` naming the budget of a mission ``mode`` flies that measures no cell
    (a scenario file may hold such a mission for another mode). A characterization budget of 0 is
    allowed: the no-characterization point of a trade study (docs/trade-studies.md)."""
    for vehicle in FLOWN[mode]:
        budget = scenario.mission(vehicle).budget
        if budget < 1 and vehicle != "characterization":
            raise ScenarioError(f"missions.{vehicle}.budget = {budget}: the {mode} mode flies this mission, "
                                "and a budget of 0 measures no cell")


@dataclass
class TrialRecord:
    """What one trial of one method produced (kept only for the trials asked for: figures)."""

    search_counts: np.ndarray  # [K]
    environment_belief: np.ndarray  # [K, m]
    object_belief: np.ndarray  # [K, X]


@dataclass
class EvaluationResult:
    """Per-trial error and performance of every method, in trial order."""

    mode: str
    trials: int
    seed: int
    error: dict[str, np.ndarray]
    performance: dict[str, np.ndarray]
    seconds: float
    records: dict[str, TrialRecord] = field(default_factory=dict)
    replan: str = "never"

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per method: means, medians, error reduction and their 95 % intervals (docs/trade-studies.md)."""
        base_err = self.error.get(BASELINE[self.mode])  # absent from a run of some methods only
        baseline = float(np.mean(base_err)) if base_err is not None else np.nan
        out = {}
        for method in self.error:
            err, perf = self.error[method], self.performance[method]
            if base_err is None:
                reduction, reduction_interval = np.nan, (np.nan, np.nan)
            else:
                reduction = float(1.0 - np.mean(err) / baseline) if baseline > 0 else 0.0
                reduction_interval = reduction_ci(err, base_err)
            out[method] = {
                "error_mean": float(np.mean(err)),
                "error_median": float(np.median(err)),
                "perf_mean": float(np.mean(perf)),
                "perf_median": float(np.median(perf)),
                "error_reduction": reduction,
                "error_mean_ci": list(mean_ci(err)),
                "perf_mean_ci": list(mean_ci(perf)),
                "error_reduction_ci": list(reduction_interval),
            }
        return out

    def error_difference(self, a: str, b: str) -> tuple[float, tuple[float, float]]:
        """Mean paired error difference ``err(a) − err(b)`` and its 95 % interval (< 0: ``a`` errs less)."""
        diff = self.error[a] - self.error[b]
        return float(np.mean(diff)), paired_difference_ci(self.error[a], self.error[b])

    def perf_difference(self, a: str, b: str) -> tuple[float, tuple[float, float]]:
        """Mean paired performance difference ``perf(a) − perf(b)`` and its 95 % interval."""
        diff = self.performance[a] - self.performance[b]
        return float(np.mean(diff)), paired_difference_ci(self.performance[a], self.performance[b])

    def quantiles(self, q: tuple[float, ...] = (0.1, 0.25, 0.75, 0.9)) -> dict[str, dict[str, list[float]]]:
        return {m: {"error": np.quantile(self.error[m], q).tolist(),
                    "perf": np.quantile(self.performance[m], q).tolist()} for m in self.error}

    def comparisons(self) -> list[dict[str, Any]]:
        """Every pair of methods (in method order): mean paired differences ``a − b`` of error and of
        performance with 95 % intervals; "a beats b" only where the error interval lies below 0."""
        methods = list(self.error)
        out = []
        for i, a in enumerate(methods):
            for b in methods[i + 1:]:
                err, err_ci = self.error_difference(a, b)
                perf, perf_ci = self.perf_difference(a, b)
                out.append({"a": a, "b": b, "error_difference": err, "error_difference_ci": list(err_ci),
                            "perf_difference": perf, "perf_difference_ci": list(perf_ci)})
        return out

    def to_json(self) -> dict[str, Any]:
        return {"methods": self.summary(), "comparisons": self.comparisons(), "trials": self.trials,
                "seconds": self.seconds, "replan": self.replan}


class Evaluation:
    """The paths of every method of one mode, planned once, and the trials that fly them.

    ``replan="pass"``: every optimising vehicle re-plans from its state after each completed pass,
    on all evidence so far (docs/replanning.md §Monte Carlo); the planned paths are the first plans.
    ``methods``: fly only these of the mode's methods (default: all; a calibration front flies
    ``calibrated`` alone at each weight, docs/calibration.md).
    """

    def __init__(self, scenario: Scenario, mode: str, planner: Planner | None = None, replan: str = "never",
                 methods: tuple[str, ...] | None = None) -> None:
        if mode not in MODES:
            raise ValueError(f"mode {mode!r}: choose from {', '.join(MODES)}")
        if replan not in REPLAN:
            raise ValueError(f"replan {replan!r}: choose from {', '.join(REPLAN)}")
        self.methods = MODES[mode] if methods is None else tuple(methods)
        if not self.methods or not set(self.methods) <= set(MODES[mode]):
            raise ValueError(f"methods {self.methods!r}: choose from {', '.join(MODES[mode])}")
        self.scenario = scenario
        self.mode = mode
        self.replan = replan
        self.planner = planner or Planner(scenario)
        self.paths: dict[str, PlanResult] = {}
        if mode == "combined":
            for method in self.methods:
                self.paths[method] = self.planner.plan("combined", method)
        else:
            for method in self.methods:
                if method == "none":
                    self.paths["none"] = self._search_plan("proposed")
                    continue
                characterization = SEPARATE_LEGS[method][0]
                self.paths[method] = self.paths.get(characterization) or self._characterization_path(characterization)
        self.counts = {m: p.visit_counts().ravel() for m, p in self.paths.items()}
        self._log_prior_certainty = float(np.log(np.max(scenario.object_prior)))
        self.visits_per_cell = max(m.max_visits for m in scenario.missions.values())

    def _characterization_path(self, method: str) -> PlanResult:
        """The characterization path; with a budget of 0 the empty path (no leg: every method is
        ``none``, the trade study's no-characterization point)."""
        if self.scenario.mission("characterization").budget == 0:
            return PlanResult("characterization", method, self.planner.lanes("characterization"), LanePlan(), 0.0,
                              True, 0.0)
        return self.planner.plan("characterization", method)

    # ------------------------------------------------------------------ one trial

    def draws(self, index: int, seed: int) -> tuple[Truth, MeasurementTables]:
        """Trial ``index``'s truth and the measurement of every possible visit (from ``[seed, index]``)."""
        rng = np.random.default_rng([seed, index])
        truth = draw_truth(rng, self.scenario)
        return truth, MeasurementTables.draw(rng, self.scenario, truth, self.visits_per_cell)

    def fly(self, tables: MeasurementTables, truth: Truth, method: str, index: int = 0, seed: int = 0,
            beliefs: VisitBeliefs | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, CellEvidence]:
        """Fly ``method``: (search visit counts, anticipated accuracy, actual accuracy, evidence).

        ``index`` and ``seed`` (the trial's) seed the sampled characterization gain of re-plans;
        ``beliefs`` (the trial's :class:`VisitBeliefs`, computed here if not given) serve open loop."""
        s = self.scenario
        if self.replan == "pass":
            counts, evidence = self._closed_loop(tables, method, [seed, index])
            post, p_z = evidence.object_posteriors(s)
            env = evidence.environment_belief(s)
        else:
            beliefs = beliefs or VisitBeliefs.of(s, tables)
            counts, env_counts = self._open_loop(method, beliefs)
            evidence = beliefs.evidence(counts, env_counts)
            post, p_z = beliefs.search(counts)
            env = beliefs.environment_belief(env_counts)
        return (counts, *accuracies(s, self.mode, method, post, p_z, env, truth), evidence)

    def _open_loop(self, method: str, beliefs: VisitBeliefs) -> tuple[np.ndarray, np.ndarray]:
        """(search, environment) visit counts of the paths planned before the mission (the
        separate search path once the y's are in)."""
        none = np.zeros(self.scenario.n_cells, dtype=np.int64)
        if self.mode == "combined":
            counts = self.counts[method]
            return counts, none if method == "no-env" else counts
        if method == "none":
            return self.counts["none"], none
        env_counts = self.counts[method]
        replanned = self._search_plan(SEPARATE_LEGS[method][1], beliefs.environment_belief(env_counts))
        return replanned.visit_counts().ravel(), env_counts

    def _search_plan(self, method: str, env_belief: np.ndarray | None = None,
                     evidence: CellEvidence | None = None) -> PlanResult:
        """The search vehicle's plan, or a fleet scenario's fleet plan (docs/fleets.md), on
        ``env_belief`` (default: the prior) and ``evidence``."""
        if not self.scenario.fleet:
            return self.planner.plan("search", method, env_belief=env_belief, evidence=evidence)
        from search_planner.planning.fleet_planner import plan_fleet

        return plan_fleet(self.planner, method, env_belief, evidence)

    def _closed_loop(self, tables: MeasurementTables, method: str, key: list[int]
                     ) -> tuple[np.ndarray, CellEvidence]:
        """Every optimising vehicle re-plans after each completed pass; the lawnmower flies open loop."""
        s = self.scenario
        evidence = CellEvidence.empty(s)
        if self.mode == "combined":
            if method == "lawnmower":
                counts = self.counts[method]
                return counts, visit_evidence(s, tables, counts, counts)
            fly_replanning(self.planner, self.paths[method], method, evidence, tables,
                           measure_y=method != "no-env", key=key)
        else:
            characterization, searcher = SEPARATE_LEGS.get(method, (None, "proposed"))
            if characterization is None:
                search = self.paths["none"]
            else:
                fly_replanning(self.planner, self.paths[method], characterization, evidence, tables,
                               measure_z=False, key=key)
                search = self._search_plan(searcher, evidence=evidence)
            if self.scenario.fleet:  # every vehicle re-plans within its band (docs/fleets.md)
                from search_planner.evaluation.fleet_flight import fly_fleet_replanning

                fly_fleet_replanning(self.planner, search, searcher, evidence, tables)
            else:
                fly_replanning(self.planner, search, searcher, evidence, tables, measure_y=False, key=key)
        return evidence.search_visits.copy(), evidence

    def trial(self, index: int, seed: int, keep: bool = False) -> tuple[dict[str, tuple[float, float]],
                                                                         dict[str, TrialRecord]]:
        """``{method: (err, perf)}`` of trial ``index`` (and its beliefs when ``keep``)."""
        truth, tables = self.draws(index, seed)
        beliefs = VisitBeliefs.of(self.scenario, tables) if self.replan == "never" else None
        out, records = {}, {}
        for method in self.methods:
            counts, anticipated, actual, evidence = self.fly(tables, truth, method, index, seed, beliefs)
            out[method] = scores(counts, anticipated, actual, self._log_prior_certainty)
            if keep:
                records[method] = TrialRecord(counts, evidence.environment_belief(self.scenario),
                                              evidence.object_belief(self.scenario))
        return out, records

    def run_range(self, start: int, stop: int, seed: int) -> tuple[int, np.ndarray]:
        """Trials ``start..stop-1``: ``(start, [method, trial, (err, perf)])``."""
        methods = self.methods
        block = np.empty((len(methods), stop - start, 2))
        for t in range(start, stop):
            result, _ = self.trial(t, seed)
            for i, method in enumerate(methods):
                block[i, t - start] = result[method]
        return start, block

    # ------------------------------------------------------------------ many trials

    def run(self, trials: int, seed: int, jobs: int = 1,
            progress: Callable[[int, int], None] | None = None, scheduler: str | None = None) -> EvaluationResult:
        """``trials`` trials on ``jobs`` local processes or the Dask cluster at ``scheduler``
        (docs/cluster.md); identical results for any backend and worker count."""
        start_time = time.perf_counter()
        methods = self.methods
        table = np.empty((len(methods), trials, 2))
        chunks = [(self, a, min(a + CHUNK, trials), seed) for a in range(0, trials, CHUNK)]
        report = None if progress is None else lambda done, total: progress(min(done * CHUNK, trials), trials)
        for a, block in map_chunks(_run_chunk, chunks, jobs=jobs, scheduler=scheduler, progress=report):
            table[:, a : a + block.shape[1]] = block
        _, records = self.trial(0, seed, keep=True) if trials else ({}, {})
        return EvaluationResult(
            mode=self.mode, trials=trials, seed=seed,
            error={m: table[i, :, 0] for i, m in enumerate(methods)},
            performance={m: table[i, :, 1] for i, m in enumerate(methods)},
            seconds=time.perf_counter() - start_time, records=records, replan=self.replan,
        )


def accuracies(scenario: Scenario, mode: str, method: str, post: np.ndarray, p_z: np.ndarray, env: np.ndarray,
               truth: Truth) -> tuple[np.ndarray, np.ndarray]:
    """Per cell, the anticipated accuracy of ``method``'s estimate (combined: ``C``, else the mixture
    over ``env``, the prior for ``no-env``) and the actual one under the true environment, from the
    object posteriors ``post`` ``[K, m, M+1]`` and ``P(z|w)`` ``p_z`` of the flown evidence."""
    s = scenario
    if mode == "combined" and method != "no-env":
        anticipated = estimated_accuracy_combined(post, env, s.over, s.under)
    else:
        env = s.env_prior if method == "no-env" else env
        anticipated = mixture_object_posterior(post, p_z, env, s.object_prior).max(axis=-1)
    return anticipated, post[np.arange(post.shape[0]), truth.environment].max(axis=-1)


def scores(counts: np.ndarray, anticipated: np.ndarray, actual: np.ndarray,
           log_prior_certainty: float) -> tuple[float, float]:
    """``(err, perf)`` over the searched cells: ``|sum log anticipated - sum log actual|`` and
    ``sum (log actual - log max_x p(x))`` (docs/evaluation.md)."""
    searched = counts > 0
    log_a = np.log(np.maximum(actual[searched], ACCURACY_FLOOR))
    log_hat = np.log(np.maximum(anticipated[searched], ACCURACY_FLOOR))
    return abs(float(log_hat.sum() - log_a.sum())), float(np.sum(log_a - log_prior_certainty))


@dataclass
class Flight:
    """A vehicle's flown path (every position after the start) and its re-plans."""

    positions: list[tuple[int, int]] = field(default_factory=list)
    replans: list[PlanResult] = field(default_factory=list)


def fly_replanning(planner: Planner, result: PlanResult, method: str, evidence: CellEvidence,
                   tables: MeasurementTables, key: list[int], measure_z: bool = True,
                   measure_y: bool = True) -> Flight:
    """Fly ``result`` pass by pass, re-planning the rest with ``method`` after each completed pass
    on all of ``evidence`` (updated in place). The ``v``-th visit of a cell reads ``tables[i, v]``
    of this vehicle's visits; ``key`` (trial seed and index) seeds sampled characterization gains."""
    s = planner.scenario
    visits = np.zeros(s.n_cells, dtype=np.int64)
    flight = Flight()
    while True:
        positions = result.positions
        stop = first_pass_end(result, positions)
        flight.positions += positions[:stop]
        measuring = result.lanes.measuring(result.plan)[:stop]  # only moves along a pass measure
        cells = np.array([r * s.cols + c for (r, c), m in zip(positions[:stop], measuring, strict=True) if m],
                         dtype=np.int64)
        if cells.size:
            order = visits[cells] + _occurrence(cells)
            np.add.at(visits, cells, 1)
            if measure_z:
                evidence.add_search(s, cells, tables.z[cells, order])
            if measure_y:
                evidence.add_environment(s, cells, tables.y[cells, order])
        if stop == len(positions):
            return flight
        state = state_on_path(result.lanes, result.plan, stop, past_visits(evidence, result.vehicle, result.lanes),
                              positions)
        result = planner.plan(result.vehicle, method, state=state, evidence=evidence,
                              seed=_replan_seed(key, len(flight.replans), result.vehicle))
        flight.replans.append(result)


def _replan_seed(key: list[int], replan: int, vehicle: str) -> int | None:
    """The seed of re-plan ``replan``'s sampled characterization gain (only the characterization
    vehicle's values are sampled; the other vehicles' plans do not depend on it)."""
    if vehicle != "characterization":
        return None
    return int(np.random.SeedSequence([*key, replan]).generate_state(1)[0])


def _occurrence(cells: np.ndarray) -> np.ndarray:
    """How many times each entry's value occurred before it in ``cells``."""
    out = np.zeros(cells.size, dtype=np.int64)
    seen: dict[int, int] = {}
    for t, c in enumerate(cells.tolist()):
        out[t] = seen.get(c, 0)
        seen[c] = out[t] + 1
    return out


def _run_chunk(chunk: tuple[Evaluation, int, int, int]) -> tuple[int, np.ndarray]:
    """One chunk of trials (a module-level function, so any backend can ship it)."""
    evaluation, start, stop, seed = chunk
    return evaluation.run_range(start, stop, seed)
