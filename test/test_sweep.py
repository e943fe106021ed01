"""``search-planner sweep`` (docs/trade-studies.md): key edits, grid order, validation before any
trial, each point equal to ``evaluate`` on a hand-edited scenario file, files, a failing point."""

import copy
import csv
import json

import numpy as np
import pytest
import yaml

from search_planner.cli.main import main
from search_planner.evaluation import sweep
from search_planner.evaluation.sweep import Axis, SweepError, grid, parse_axis, run_point, run_sweep, set_key
from search_planner.model.scenario import scenario_text

SMALL = yaml.safe_load(scenario_text("small"))


def run_json(capsys, *argv):
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_parse_axis_reads_values_as_yaml():
    assert parse_axis("environment_sensor.accuracy=0.8, 0.95") == Axis("environment_sensor.accuracy", (0.8, 0.95))
    assert parse_axis("missions.search.start.side=west,east").values == ("west", "east")
    assert parse_axis("missions.search.budget=10").values == (10,)
    for bad in ("novalue", "=1,2", "key=", "key=1,,2"):
        with pytest.raises(SweepError):
            parse_axis(bad)


def test_set_key_edits_a_copy():
    doc = set_key(SMALL, "environment_sensor.accuracy", 0.7)
    assert doc["environment_sensor"]["accuracy"] == [0.7, 0.7]  # a scalar sets every entry of a list
    assert SMALL["environment_sensor"]["accuracy"] == [0.85, 0.9]  # the original is untouched
    assert set_key(SMALL, "environments.1.detection", 0.5)["environments"][1] == {
        "name": "sand", "detection": 0.5, "false_alarm": 0.1}
    assert set_key(SMALL, "loss.over", 5.0)["loss"] == {"over": 5.0}  # absent keys are created
    assert set_key(SMALL, "environment_sensor.accuracy", [0.6, 0.9])["environment_sensor"]["accuracy"] == [0.6, 0.9]
    for key in ("environments.7.detection", "grid.rows.x", "a..b"):
        with pytest.raises(SweepError):
            set_key(SMALL, key, 1)


def test_grid_order_last_axis_fastest():
    points = grid([Axis("a", (1, 2)), Axis("b", ("x", "y", "z"))])
    assert points == [{"a": 1, "b": "x"}, {"a": 1, "b": "y"}, {"a": 1, "b": "z"},
                      {"a": 2, "b": "x"}, {"a": 2, "b": "y"}, {"a": 2, "b": "z"}]
    with pytest.raises(SweepError):
        grid([Axis("a", (1,)), Axis("a", (2,))])


@pytest.mark.parametrize("mode", ["combined", "separate"])
def test_each_point_equals_evaluate_on_the_edited_file(capsys, tmp_path, mode):
    swept = run_json(capsys, "sweep", "small", "--mode", mode, "--set", "environment_sensor.accuracy=0.7,0.97",
                     "--set", "missions.combined.budget=9,14", "--trials", "120", "--seed", "4")
    assert [p["set"] for p in swept["points"]] == [
        {"environment_sensor.accuracy": a, "missions.combined.budget": b} for a in (0.7, 0.97) for b in (9, 14)]
    text = scenario_text("small")
    for point in swept["points"]:
        accuracy, budget = point["set"].values()
        # the edited scenario written by hand, as a user would
        edited = text.replace("accuracy: [0.85, 0.9]", f"accuracy: [{accuracy}, {accuracy}]").replace(
            "combined:         {budget: 14", f"combined:         {{budget: {budget}")
        assert edited.count(str(accuracy)) >= 2 and edited != text
        path = tmp_path / "edited.yaml"
        path.write_text(edited)
        alone = run_json(capsys, "evaluate", str(path), "--mode", mode, "--trials", "120", "--seed", "4")
        alone.pop("seconds")
        point["result"].pop("seconds")
        assert point["result"] == alone
    methods = swept["points"][0]["result"]["methods"]
    assert methods != swept["points"][3]["result"]["methods"]  # the edits matter


def test_relative_raster_paths_are_read_from_the_scenario_folder(capsys, tmp_path, monkeypatch):
    """A raster prior next to the scenario file is found from any working directory, and each point
    still equals ``evaluate`` on the hand-edited file."""
    import numpy as np

    survey = tmp_path / "survey"
    survey.mkdir()
    np.save(survey / "p.npy", np.array([[[0.9, 0.1], [0.5, 0.5]], [[0.2, 0.8], [0.2, 0.8]]]))  # 2 x 2 cells
    doc = {key: SMALL[key] for key in ("objects", "environments", "environment_sensor", "characterization_trials")}
    doc["grid"] = {"resolution": 5.0, "origin": [0.0, 0.0]}
    doc["environment_prior"] = {"npy": "p.npy"}
    doc["missions"] = {name: {**mission, "budget": 5} for name, mission in SMALL["missions"].items()}
    (survey / "s.yaml").write_text(yaml.safe_dump(doc))
    doc["environment_sensor"] = {"accuracy": [0.8, 0.8]}
    (survey / "edited.yaml").write_text(yaml.safe_dump(doc))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "p.npy").write_bytes(b"not the prior")  # a file of the same name where the command runs
    monkeypatch.chdir(elsewhere)
    swept = run_json(capsys, "sweep", str(survey / "s.yaml"), "--mode", "combined",
                     "--set", "environment_sensor.accuracy=0.8", "--trials", "40", "--seed", "2")
    alone = run_json(capsys, "evaluate", str(survey / "edited.yaml"), "--mode", "combined", "--trials", "40",
                     "--seed", "2")
    result = swept["points"][0]["result"]
    result.pop("seconds"), alone.pop("seconds")
    assert result == alone


def test_a_mission_the_mode_does_not_fly_is_warned_about(capsys):
    """Combined mode flies only missions.combined: a characterization budget changes no number, and
    the sweep says so; separate mode flies it, so no warning there."""
    assert main(["sweep", "small", "--mode", "combined", "--set", "missions.characterization.budget=5,9",
                 "--trials", "20", "--json"]) == 0
    out = capsys.readouterr()
    assert "warning: --set missions.characterization.budget: the combined mode does not fly" in out.err
    swept = json.loads(out.out)
    first, second = (p["result"] for p in swept["points"])
    first.pop("seconds"), second.pop("seconds")
    assert first == second
    assert main(["sweep", "small", "--mode", "separate", "--set", "missions.characterization.budget=5,9",
                 "--trials", "20", "--json"]) == 0
    assert "warning" not in capsys.readouterr().err
    assert sweep.unflown_keys([Axis("missions.search.max_visits", (1,)), Axis("missions.search.budget", (1,))],
                              "combined") == ["missions.search.budget"]


def test_jobs_do_not_change_results(capsys):
    argv = ["sweep", "small", "--mode", "combined", "--set", "loss.over=1,3,6", "--trials", "60", "--seed", "2"]
    one, two = run_json(capsys, *argv, "--jobs", "1"), run_json(capsys, *argv, "--jobs", "2")
    for a, b in zip(one["points"], two["points"], strict=True):
        a["result"].pop("seconds"), b["result"].pop("seconds")
    assert one == two


@pytest.mark.parametrize(("flag", "named"), [
    ("environment_sensor.acuracy=0.9", "environment_sensor.acuracy"),
    ("environment_sensor.accuracy=0.9,1.5", "1.5"),
    ("missions.characterization.budget=5,-1", "missions.characterization.budget"),
    ("loss.over=0", "loss.over"),
    ("environments.5.detection=0.5", "environments.5.detection"),
    ("grid=3", "grid"),
    ("environment_sensor.accuracy.-1=0.9", "'-1' is not an index"),  # no Python negative indices
])
def test_bad_keys_and_values_exit_2_naming_them(capsys, flag, named):
    assert main(["sweep", "small", "--mode", "combined", "--set", flag, "--trials", "5"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("search-planner: error:") and named in err
    assert "Traceback" not in err


def test_every_point_is_validated_before_any_trial():
    calls = []

    def mapper(func, chunks, progress=None):
        calls.append(chunks)
        return [func(c) for c in chunks]

    with pytest.raises(SweepError, match="1.2"):
        run_sweep(SMALL, "small", [Axis("environment_sensor.accuracy", (0.8, 0.9, 1.2))], "combined", 5, 0, mapper)
    assert calls == []


def test_a_failing_point_is_reported_and_the_others_kept(monkeypatch):
    from search_planner.evaluation.monte_carlo import Evaluation

    original = Evaluation.run

    def run(self, trials, seed, **kwargs):
        if self.scenario.over == 2.0:
            raise RuntimeError("planted failure")
        return original(self, trials, seed, **kwargs)

    monkeypatch.setattr(Evaluation, "run", run)
    payload = run_sweep(SMALL, "small", [Axis("loss.over", (1.0, 2.0, 3.0))], "combined", 30, 1,
                        lambda f, chunks, progress=None: [f(c) for c in chunks])
    failed, kept = payload["points"][1], [payload["points"][0], payload["points"][2]]
    assert failed["result"] is None and "planted failure" in failed["error"]
    for point in kept:
        assert "error" not in point
        assert set(point["result"]["methods"]) == {"proposed", "entropy", "lawnmower", "no-env", "calibrated"}
    assert run_point(sweep.PointTask(0, set_key(SMALL, "loss.over", 2.0), "small", "combined", 5, 0))[2]


def test_out_writes_json_csv_and_plot(capsys, tmp_path):
    argv = ["sweep", "small", "--mode", "separate", "--set", "missions.characterization.budget=4,9", "--trials", "40",
            "--out", str(tmp_path)]
    printed = run_json(capsys, *argv)
    assert json.loads((tmp_path / "sweep.json").read_text()) == printed
    rows = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    assert [(r["missions.characterization.budget"], r["method"]) for r in rows] == [
        (b, m) for b in ("4", "9") for m in ("proposed", "entropy", "none", "calibrated")]
    first = printed["points"][0]["result"]["methods"]["proposed"]
    assert float(rows[0]["error_reduction_low"]) == pytest.approx(first["error_reduction_ci"][0])
    assert (tmp_path / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(argv[:-2]) == 0  # the readable table
    table = capsys.readouterr().out
    assert "missions.characterization.budget=4" in table and "%" in table


def test_on_a_dask_cluster_the_results_are_the_same(capsys):
    import distributed  # the "test" extra installs it (make test must not skip)
    argv = ["sweep", "small", "--mode", "combined", "--set", "loss.over=1,3", "--trials", "40", "--seed", "6"]
    local = run_json(capsys, *argv)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = run_json(capsys, *argv, "--scheduler", cluster.scheduler_address)
    for a, b in zip(local["points"], remote["points"], strict=True):
        a["result"].pop("seconds"), b["result"].pop("seconds")
    assert local == remote


def test_an_unreachable_scheduler_exits_2(capsys):
    argv = ["sweep", "small", "--mode", "combined", "--set", "loss.over=1", "--trials", "5",
            "--scheduler", "tcp://127.0.0.1:9"]
    assert main(argv) == 2
    assert "--scheduler" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    ["sweep", "small", "--mode", "separate", "--set", "loss.over=1,2", "--trials", "3", "--out"],
    ["robustness", "small", "--layouts", "2", "--trials", "3", "--out"],
    ["evaluate", "small", "--mode", "combined", "--trials", "3", "--figures"],
    ["replay", "no-such-bag", "--figures"],
])
def test_an_output_folder_that_cannot_be_written_is_refused_before_any_work(capsys, tmp_path, monkeypatch, argv):
    """A file where the folder should be: exit 2 and one line naming the flag and the path, before any
    trial runs (a typo must not cost a long run)."""
    from search_planner.evaluation.monte_carlo import Evaluation

    ran = []
    monkeypatch.setattr(Evaluation, "run", lambda *args, **kwargs: ran.append(args))  # sweep/robustness catch errors
    blocker = tmp_path / "afile"
    blocker.write_text("")
    target = str(blocker / "out")
    assert main([*argv, target]) == 2
    assert ran == [], "a trial ran before the output folder was checked"
    err = capsys.readouterr().err.strip()
    assert err.startswith("search-planner: error:") and "\n" not in err and "Traceback" not in err
    assert f"{argv[-1]} {target}: cannot write there" in err


def test_a_mission_the_mode_flies_with_no_budget_is_refused_before_any_trial(capsys, tmp_path):
    """A budget of 0 is a valid scenario file (another mode may not fly that mission), but a mode that
    flies it cannot plan it: evaluate, sweep and robustness refuse it with exit 2 naming the key."""
    doc = copy.deepcopy(SMALL)
    doc["missions"]["search"]["budget"] = 0
    path = tmp_path / "b0.yaml"
    path.write_text(yaml.safe_dump(doc))
    runs = [["evaluate", str(path), "--mode", "separate", "--trials", "5"],
            ["robustness", str(path), "--layouts", "2", "--trials", "5"],
            ["sweep", "small", "--mode", "combined", "--set", "missions.combined.budget=9,0", "--trials", "5"]]
    for argv, key in zip(runs, ("missions.search.budget = 0", "missions.search.budget = 0",
                                "missions.combined.budget = 0"), strict=True):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert key in err and "measures no cell" in err and "Traceback" not in err
    assert main(["evaluate", str(path), "--mode", "combined", "--trials", "5", "--json"]) == 0  # not flown there


@pytest.mark.parametrize("argv", [["plan", "small", "--state", ""], ["plan", "small", "--geojson", ""],
                                  ["evaluate", "small", "--mode", "combined", "--trials", "3", "--figures", ""],
                                  ["schema", "state", "--output", ""], ["inspect", ""]])
def test_an_empty_path_is_refused_not_read_as_no_option(capsys, argv):
    """A script's empty "$STATE" must not silently plan from scratch or write nothing: exit 2."""
    assert main(argv) == 2
    assert "= '': an empty path" in capsys.readouterr().err


def test_a_characterization_budget_of_0_is_the_no_characterization_point(capsys):
    """No leg: the environment stays at its prior, so proposed and entropy fly exactly the search path
    of ``none``: the same errors and performance trial by trial, an error reduction of exactly 0."""
    swept = run_json(capsys, "sweep", "small", "--mode", "separate", "--set", "missions.characterization.budget=0,9",
                     "--trials", "30")
    none_point = swept["points"][0]["result"]["methods"]
    for method in ("proposed", "entropy"):
        assert none_point[method]["error_mean"] == none_point["none"]["error_mean"]
        assert none_point[method]["perf_mean"] == none_point["none"]["perf_mean"]
        assert none_point[method]["error_reduction"] == 0.0
    assert swept["points"][1]["result"]["methods"]["proposed"]["error_mean"] != none_point["none"]["error_mean"]


def test_the_table_shows_performance_with_intervals_beside_the_error_reduction(capsys):
    swept = run_json(capsys, "sweep", "small", "--mode", "separate", "--set", "missions.characterization.budget=9",
                     "--trials", "20")
    assert main(["sweep", "small", "--mode", "separate", "--set", "missions.characterization.budget=9",
                 "--trials", "20"]) == 0
    table = capsys.readouterr().out
    assert "proposed: error reduction" in table and "proposed: performance" in table
    row = swept["points"][0]["result"]["methods"]["entropy"]
    shown = f"{row['perf_mean']:7.3f} [{row['perf_mean_ci'][0]:7.3f}, {row['perf_mean_ci'][1]:7.3f}]"
    assert shown in table.splitlines()[-1]


def test_classifier_accuracy_rebuilds_the_confusion_matrix(tmp_path):
    from test.test_survey_rasters import paper_without_regions, write_tif

    write_tif(tmp_path / "c.tif", np.array([[[0, 1, 2], [2, 1, 0]]]), dtype="uint8")
    doc = paper_without_regions()
    doc["environment_prior"] = {"classes": "c.tif", "confusion": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}
    edited = sweep.point_document(doc, {"environment_prior.accuracy": 0.7})
    # diagonal 0.7, the other two classes of each column (1 - 0.7) / 2 = 0.15 each
    np.testing.assert_allclose(edited["environment_prior"]["confusion"], [[0.7, 0.15, 0.15], [0.15, 0.7, 0.15],
                                                                          [0.15, 0.15, 0.7]])
    per_env = sweep.point_document(doc, {"environment_prior.accuracy": [0.9, 0.6, 0.8]})
    assert [row[1] for row in per_env["environment_prior"]["confusion"]] == pytest.approx([0.2, 0.6, 0.2])
    scenarios = sweep.validate_points(doc, [{"environment_prior.accuracy": 0.7}], "c", tmp_path)
    # class 0 under a uniform base rate: P(E | class 0) = column-normalised row 0 = (0.7, 0.15, 0.15)
    np.testing.assert_allclose(scenarios[0].env_prior[3], [0.7, 0.15, 0.15])  # grid row 1 = raster row 0
    with pytest.raises(SweepError, match="no environment_prior with classes"):
        sweep.point_document(SMALL, {"environment_prior.accuracy": 0.7})
    with pytest.raises(SweepError, match="must be a probability"):
        sweep.point_document(doc, {"environment_prior.accuracy": 1.5})
