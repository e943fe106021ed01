"""``evaluate --replan pass`` against a plain reference (docs/replanning.md §Monte Carlo).

The reference flies every trial pass by pass itself: it finds where each pass ends, folds that
pass's pre-drawn measurements into the evidence, builds the vehicle's state by hand and re-plans
on value tables computed from scratch on every cell (the conditioned formulas on all evidence
states at once, today's tables for cells without evidence; no cache, nothing reused between
re-plans or trials). The evaluation's flown paths, evidence, error and performance must equal it
bit for bit, with cold caches and with caches warmed by other trials.
"""

import numpy as np
import pytest

from search_planner.evaluation.monte_carlo import MODES, Evaluation, accuracies, fly_replanning, scores
from search_planner.evaluation.visit_beliefs import VisitBeliefs
from search_planner.model import evidence_values as ev
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.forecast_error import expected_forecast_error
from search_planner.model.likelihood import search_likelihood
from search_planner.model.scenario import load_scenario, parse_scenario, scenario_text
from search_planner.planning.lanes import EAST, WEST, LaneState

LOG_FLOOR = 1e-300


def _paper_long():
    """paper with budget 120 for the search and combined vehicles: re-visits, so re-plans differ."""
    import yaml

    data = yaml.safe_load(scenario_text("paper"))
    data["missions"]["combined"]["budget"] = 120
    data["missions"]["search"]["budget"] = 120
    data["name"] = "paper-long"
    return parse_scenario(data)


def reference_values(planner, vehicle, method, evidence, seed):
    """``g[i, k]`` from scratch: the conditioned formulas on all evidence states, today's tables
    (recomputed) where a cell has no evidence."""
    s, model = planner.scenario, planner.model
    max_visits = s.mission(vehicle).max_visits
    prior = s.env_prior
    if vehicle == "characterization":
        belief = evidence.environment_belief_on(prior)
        gain = (model.environment_entropy_gain(belief) if method == "entropy"
                else planner.characterization_gain(belief, seed=seed))
        table = np.zeros((s.n_cells, max_visits + 1))
        table[:, 1:] = gain[:, None]
        return table
    if method == "no-env":
        evidence = CellEvidence(evidence.log_lik_z, np.zeros_like(evidence.log_lik_y))
    groups = ev.EvidenceGroups.build(evidence, prior, s.object_prior)

    def merged(general, today):
        out = general[groups.inverse]
        out[groups.empty] = today[groups.empty]
        return out

    if method == "entropy":
        columns = [merged(ev.conditioned_object_entropy_gain(groups, model.class_lik, s.object_prior, s.env_sensor, k),
                          model.object_entropy_gain(prior, k))
                   + s.entropy_beta * merged(ev.conditioned_environment_entropy_gain(groups, s.env_sensor, k),
                                             model.environment_entropy_gain(prior, k))
                   for k in range(max_visits + 1)]
        return np.stack(columns, axis=1)
    if method == "calibrated":
        combined = vehicle == "combined"
        error = merged(expected_forecast_error(groups, model.class_lik, s.env_sensor, max_visits, s.over, s.under,
                                               combined), model.forecast_error(prior, max_visits, combined))
        return reference_values(planner, vehicle, "proposed", evidence, seed) - s.calibration_weight * error
    if vehicle == "combined" and method == "proposed":
        table = merged(ev.conditioned_combined_accuracy(groups, model.class_lik, s.env_sensor, max_visits, s.over,
                                                        s.under), model.combined_accuracy(prior, max_visits))
        return np.log(np.maximum(table, LOG_FLOOR))
    table = merged(ev.conditioned_anticipated_accuracy(groups, model.class_lik, model.k_max),
                   model.anticipated_accuracy(prior))
    return np.log(np.maximum(table[:, : max_visits + 1], LOG_FLOOR))


def reference_plan(planner, vehicle, method, evidence, state, seed):
    lanes = planner.lanes(vehicle)
    lanes = lanes if state is None else lanes.continuation(state)
    s = planner.scenario
    values = reference_values(planner, vehicle, method, evidence, seed).reshape(s.rows, s.cols, -1)
    return lanes, lanes.optimise(values).plan


def reference_flight(planner, vehicle, lanes, plan, method, evidence, tables, key, measure_z=True,
                     measure_y=True):
    """Fly ``vehicle`` pass by pass, re-planning after each completed pass; every position flown."""
    s = planner.scenario
    vehicle_visits = np.zeros(s.n_cells, dtype=np.int64)  # this vehicle's visits: the table column
    flown, used, replans = [], 0, 0
    position = (lanes.state.row, -1 if lanes.state.side == WEST else s.cols) if lanes.state else None
    if position is None:
        position = (lanes.start_row, -1 if lanes.start_side == WEST else s.cols)
    while True:
        positions = lanes.positions(plan)
        stop, previous = len(positions), position
        for t, here in enumerate(positions):
            if 0 <= previous[1] < s.cols and not 0 <= here[1] < s.cols:
                stop = t + 1
                break
            previous = here
        part = positions[:stop]
        flown += part
        cells, order = [], []
        for r, c in part:
            if 0 <= c < s.cols:
                cells.append(r * s.cols + c)
                order.append(vehicle_visits[r * s.cols + c])
                vehicle_visits[r * s.cols + c] += 1
        cells, order = np.array(cells, dtype=np.int64), np.array(order, dtype=np.int64)
        if cells.size and measure_z:
            lik = search_likelihood(tables.z[cells, order], s.detection, s.false_alarm, s.max_count)
            with np.errstate(divide="ignore"):
                np.add.at(evidence.log_lik_z, cells, np.log(lik).transpose(2, 0, 1))
            np.add.at(evidence.search_visits, cells, 1)
        if cells.size and measure_y:
            with np.errstate(divide="ignore"):
                np.add.at(evidence.log_lik_y, cells, np.log(s.env_sensor[tables.y[cells, order]]))
            np.add.at(evidence.environment_visits, cells, 1)
        used += stop
        if stop == len(positions):
            return flown
        row, col = part[-1]
        last_pass_row = [r for r, c in part if 0 <= c < s.cols][-1]
        past = evidence.environment_visits if vehicle == "characterization" else evidence.search_visits
        state = LaneState(used, row, None, WEST if col < 0 else EAST, last_pass_row,
                          past.reshape(s.rows, s.cols).copy())
        seed = int(np.random.SeedSequence([*key, replans]).generate_state(1)[0])
        lanes, plan = reference_plan(planner, vehicle, method, evidence, state, seed)
        position = (row, col)
        replans += 1


def reference_trial(evaluation, index, seed):
    """``{method: (err, perf, search counts, evidence, flown positions)}`` of trial ``index``."""
    s, planner = evaluation.scenario, evaluation.planner
    truth, tables = evaluation.draws(index, seed)
    out = {}
    for method in MODES[evaluation.mode]:
        evidence, flown = CellEvidence.empty(s), []
        if evaluation.mode == "combined":
            first = evaluation.paths[method]
            if method == "lawnmower":
                counts = first.visit_counts().ravel()
                evidence = VisitBeliefs.of(s, tables).evidence(counts, counts)
            else:
                flown = reference_flight(planner, "combined", first.lanes, first.plan, method, evidence, tables,
                                         [seed, index], measure_y=method != "no-env")
        else:
            # calibrated: proposed's characterization leg, then a calibrated search
            leg, searcher = ("proposed", "calibrated") if method == "calibrated" else (method, "proposed")
            if method == "none":
                search = evaluation.paths["none"]
                lanes, plan = search.lanes, search.plan
            else:
                first = evaluation.paths[method]
                flown = reference_flight(planner, "characterization", first.lanes, first.plan, leg, evidence,
                                         tables, [seed, index], measure_z=False)
                lanes, plan = reference_plan(planner, "search", searcher, evidence, None, None)
            flown = flown + reference_flight(planner, "search", lanes, plan, searcher, evidence, tables,
                                             [seed, index], measure_y=False)
        counts = evidence.search_visits.copy()
        post, p_z = evidence.object_posteriors(s)
        # scoring the flown evidence is not what this reference checks: the package's own rule
        anticipated, actual = accuracies(s, evaluation.mode, method, post, p_z, evidence.environment_belief(s), truth)
        err, perf = scores(counts, anticipated, actual, float(np.log(np.max(s.object_prior))))
        out[method] = (err, perf, counts, evidence, flown)
    return out


def _flown(evaluation, index, seed, method):
    """The evaluation's own flight of a combined ``method`` (positions and evidence)."""
    _, tables = evaluation.draws(index, seed)
    evidence = CellEvidence.empty(evaluation.scenario)
    flight = fly_replanning(evaluation.planner, evaluation.paths[method], method, evidence, tables,
                            key=[seed, index], measure_y=method != "no-env")
    return flight.positions, evidence


def _same_evidence(a, b):
    return (np.array_equal(a.log_lik_z, b.log_lik_z) and np.array_equal(a.log_lik_y, b.log_lik_y)
            and np.array_equal(a.search_visits, b.search_visits)
            and np.array_equal(a.environment_visits, b.environment_visits))


CASES = [("small", "combined", 3), ("small", "separate", 3), ("paper", "combined", 1), ("paper", "separate", 2),
         ("paper-long", "combined", 4)]


@pytest.mark.parametrize(("name", "mode", "seed"), CASES)
def test_closed_loop_equals_the_plain_reference(name, mode, seed):
    scenario = _paper_long() if name == "paper-long" else load_scenario(name)
    evaluation = Evaluation(scenario, mode, replan="pass")
    trials = [0, 1] if mode == "separate" else [0, 1, 2]
    evaluation.planner.model._state_tables.clear()  # the process's rows for these sensors
    cold = {t: evaluation.trial(t, seed)[0] for t in trials[:1]}  # no row cached before trial 0
    evaluation.run_range(5, 25 if mode == "combined" else 10, seed)  # warm the caches on other trials
    for t in trials:
        result = cold[t] if t in cold else evaluation.trial(t, seed)[0]
        again = evaluation.trial(t, seed)[0]  # warm caches, this trial's own states included
        reference = reference_trial(evaluation, t, seed)
        for method in MODES[mode]:
            err, perf, counts, evidence, flown = reference[method]
            assert result[method] == (err, perf), (t, method)
            assert again[method] == (err, perf), (t, method)
            truth, tables = evaluation.draws(t, seed)
            got_counts, _, _, got_evidence = evaluation.fly(tables, truth, method, t, seed)
            assert np.array_equal(got_counts, counts), (t, method)
            assert _same_evidence(got_evidence, evidence), (t, method)
            if mode == "combined" and method != "lawnmower":
                positions, flight_evidence = _flown(evaluation, t, seed, method)
                assert positions == flown, (t, method)
                assert _same_evidence(flight_evidence, evidence), (t, method)


def test_reference_replans_change_the_paths():
    # the comparison means something: on paper-long the re-planned flights differ from the
    # open-loop paths and between trials
    scenario = _paper_long()
    evaluation = Evaluation(scenario, "combined", replan="pass")
    flights = {tuple(reference_trial(evaluation, t, 4)["entropy"][4]) for t in range(4)}
    open_loop = tuple(evaluation.paths["entropy"].positions)
    assert len(flights) >= 2 and len(flights - {open_loop}) >= 1


def _random_evidence(s, seed, search_only=False):
    rng = np.random.default_rng(seed)
    evidence = CellEvidence.empty(s)
    n = int(rng.integers(1, 3 * s.n_cells))
    cells = rng.integers(0, s.n_cells, n)
    evidence.add_search(s, cells, rng.geometric(0.5, n) - 1)
    if not search_only:
        cells = rng.integers(0, s.n_cells, n)
        evidence.add_environment(s, cells, rng.integers(0, s.n_env, n))
    return evidence


@pytest.mark.parametrize("name", ["small", "paper"])
@pytest.mark.parametrize("capacity", [100_000, 30])
def test_cached_tables_equal_the_plain_tables(name, capacity):
    # cold, then warm with rows of other evidence; capacity 30 forces the cache to drop and refill
    from search_planner.model.state_tables import StateTables
    from search_planner.planning.planner import Planner

    s = load_scenario(name)
    planner = Planner(s)
    planner.model.__dict__["_state_tables"] = StateTables(capacity)  # its own cache, not the process's
    cases = [(vehicle, method) for vehicle, method in (("combined", "proposed"), ("combined", "entropy"),
                                                       ("combined", "no-env"), ("search", "proposed"))]
    for seed in range(6):
        for evidence in (_random_evidence(s, seed), _random_evidence(s, seed, search_only=True)):
            for _ in range(2):
                for vehicle, method in cases:
                    got = planner.cell_values(vehicle, method, s.env_prior, evidence=evidence)
                    want = reference_values(planner, vehicle, method, evidence, None)
                    assert np.array_equal(got, want), (seed, vehicle, method)
    assert len(planner.model._state_tables) <= max(capacity, s.n_cells)  # one call holds at most K states


def test_models_of_the_same_sensors_share_rows_also_when_unpickled():
    import pickle

    from search_planner.model.sensor_model import SensorModel

    s = load_scenario("paper")
    model = SensorModel.for_scenario(s)
    tables = model._state_tables
    copy = pickle.loads(pickle.dumps(model))
    assert copy._state_tables is tables
    other = SensorModel.for_scenario(load_scenario("small"))
    assert other._state_tables is not tables


def test_state_tables_compute_only_what_is_missing():
    from search_planner.model.state_tables import StateTables

    tables = StateTables(capacity=200)
    asked = []

    def compute(keys):
        def rows(positions):
            asked.append([keys[p] for p in positions])
            return np.array([[len(keys[p]), keys[p][0]] for p in positions], dtype=float)
        return rows

    first = [bytes([i]) * (i % 3 + 1) for i in range(100)]  # more than the initial 64 rows
    out = tables.rows(("t",), first, compute(first))
    assert asked == [first]
    assert np.array_equal(out, [[len(k), k[0]] for k in first])
    again = first[50:] + [b"new"]
    out = tables.rows(("t",), again, compute(again))
    assert asked[-1] == [b"new"]
    assert np.array_equal(out, [[len(k), k[0]] for k in again])
    tables.rows(("other",), first[:3], compute(first[:3]))
    assert asked[-1] == first[:3]  # another table computes its own rows
    beyond = [bytes([i, 7]) for i in range(150)]  # 101 known + 150 > 200: dropped and refilled
    out = tables.rows(("t",), beyond, compute(beyond))
    assert asked[-1] == beyond and len(tables) == 150
    assert np.array_equal(out, [[2, k[0]] for k in beyond])


def test_state_tables_shared_between_threads():
    # two planner threads of one process share the rows; growing and dropping must never hand out
    # a row that was not computed for its state
    import threading

    from search_planner.model.state_tables import StateTables

    tables = StateTables(capacity=300)
    errors = []

    def worker(offset):
        rng = np.random.default_rng(offset)
        for _ in range(300):
            keys = [int(v).to_bytes(4, "little") for v in np.unique(rng.integers(0, 2000, 40))]
            out = tables.rows(("t",), keys, lambda pos, keys=keys: np.array(
                [[int.from_bytes(keys[p], "little")] * 2 for p in pos], dtype=float))
            want = np.array([[int.from_bytes(k, "little")] * 2 for k in keys], dtype=float)
            if not np.array_equal(out, want):
                errors.append(offset)

    import sys

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as possible
    try:
        threads = [threading.Thread(target=worker, args=(i,)) for i in range(2)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    finally:
        sys.setswitchinterval(interval)
    assert not errors
