"""``evaluate --replan pass`` (docs/replanning.md §Monte Carlo): flown paths are feasible, every
visit reads the same pre-drawn measurement as open loop, re-plans use the evidence, any --jobs."""

import json

import numpy as np
import pytest
import yaml

from search_planner.cli.main import main
from search_planner.evaluation import monte_carlo
from search_planner.evaluation.monte_carlo import Evaluation, first_pass_end, fly_replanning
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import load_scenario, parse_scenario, scenario_text


def paper_long():
    """paper with budget 120: enough for re-visits, so what was measured changes the rest."""
    data = yaml.safe_load(scenario_text("paper"))
    data["missions"]["combined"]["budget"] = 120
    data["name"] = "paper-long"
    return parse_scenario(data)


def _steps_are_moves(positions, start, rows):
    """Every move goes to a 4-neighbour (or stays put: the U-turn of a one-row grid)."""
    for (r0, c0), (r1, c1) in zip([start, *positions], positions, strict=False):
        step = abs(r1 - r0) + abs(c1 - c0)
        assert step == 1 or (rows == 1 and step == 0), ((r0, c0), (r1, c1))


def _rebuilt(s, tables, z_counts, y_counts):
    """Evidence from the first counts[i] pre-drawn measurements of each cell (what open loop reads)."""
    ev = CellEvidence.empty(s)
    if z_counts is not None:
        ev.add_search(s, *tables.visits(z_counts, tables.z))
    if y_counts is not None:
        ev.add_environment(s, *tables.visits(y_counts, tables.y))
    return ev


@pytest.mark.parametrize("method", ["proposed", "entropy", "no-env"])
def test_combined_flights_are_feasible_and_read_the_predrawn_measurements(method):
    s = paper_long()
    evaluation = Evaluation(s, "combined", replan="pass")
    mission = s.mission("combined")
    for trial in range(3):
        truth, tables = evaluation.draws(trial, 5)
        ev = CellEvidence.empty(s)
        flight = fly_replanning(evaluation.planner, evaluation.paths[method], method, ev, tables, key=[5, trial],
                                measure_y=method != "no-env")
        assert len(flight.positions) <= mission.budget
        _steps_are_moves(flight.positions, (mission.start_row, -1), s.rows)
        visits = np.zeros(s.n_cells, int)
        for r, c in flight.positions:
            if 0 <= c < s.cols:
                visits[r * s.cols + c] += 1
        assert visits.max() <= mission.max_visits
        assert np.array_equal(visits, ev.search_visits)
        expected = _rebuilt(s, tables, visits, None if method == "no-env" else visits)
        assert np.allclose(ev.log_lik_z, expected.log_lik_z, rtol=0, atol=1e-12)
        assert np.allclose(ev.log_lik_y, expected.log_lik_y, rtol=0, atol=1e-12)
        # each re-plan starts right after a completed pass: on a far outside cell
        for replan in flight.replans:
            assert replan.lanes.state.col is None and replan.lanes.state.last_pass_row is not None


def test_separate_flights_read_the_same_tables():
    s = load_scenario("small")
    evaluation = Evaluation(s, "separate", replan="pass")
    truth, tables = evaluation.draws(1, 2)
    counts, _, _, ev = evaluation.fly(tables, truth, "entropy", 1, 2)
    expected = _rebuilt(s, tables, ev.search_visits, ev.environment_visits)
    assert np.array_equal(counts, ev.search_visits)
    assert ev.environment_visits.max() <= s.mission("characterization").max_visits
    assert ev.environment_visits.sum() <= s.mission("characterization").budget
    assert np.allclose(ev.log_lik_z, expected.log_lik_z, rtol=0, atol=1e-12)
    assert np.allclose(ev.log_lik_y, expected.log_lik_y, rtol=0, atol=1e-12)


def test_replanning_changes_paths_on_evidence():
    # with room for re-visits, the entropy vehicle's re-plans depend on what it measured: over a few
    # trials the flown paths differ from the open-loop path and from each other
    s = paper_long()
    closed = Evaluation(s, "combined", replan="pass")
    flown = set()
    for trial in range(8):
        truth, tables = closed.draws(trial, 0)
        counts = closed.fly(tables, truth, "entropy", trial, 0)[0]
        flown.add(counts.tobytes())
    assert len(flown - {closed.counts["entropy"].tobytes()}) >= 1
    assert len(flown) >= 2


def test_first_pass_end():
    s = load_scenario("paper")
    from search_planner.planning.planner import Planner

    plan = Planner(s).plan("combined")
    # the first pass over row r from the west start: |r - 0| moves, 10 cells, then the exit move
    first = plan.plan.passes[0]
    assert first_pass_end(plan) == first.row + s.cols + 1


def test_replan_pass_identical_for_any_jobs(monkeypatch, capsys):
    monkeypatch.setattr(monte_carlo, "CHUNK", 3)  # several chunks, so 2 jobs really split the work
    runs = []
    for jobs in ("1", "2"):
        assert main(["evaluate", "small", "--mode", "combined", "--trials", "8", "--seed", "4", "--replan", "pass",
                     "--jobs", jobs, "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["replan"] == "pass"
        out.pop("seconds")
        runs.append(out)
    assert runs[0] == runs[1]


def test_replan_never_is_the_open_loop_study(capsys):
    assert main(["evaluate", "small", "--mode", "separate", "--trials", "30", "--seed", "1", "--json"]) == 0
    default = json.loads(capsys.readouterr().out)
    assert main(["evaluate", "small", "--mode", "separate", "--trials", "30", "--seed", "1", "--replan", "never",
                 "--json"]) == 0
    never = json.loads(capsys.readouterr().out)
    assert default["methods"] == never["methods"] and never["replan"] == "never"
    reference = Evaluation(load_scenario("small"), "separate").run(30, 1)
    assert never["methods"] == reference.summary()
