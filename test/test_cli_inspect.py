"""``search-planner inspect`` (docs/cli.md) and the command line's help."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from search_planner.cli.main import main
from search_planner.model.scenario import load_scenario
from search_planner.model.sensor_model import SensorModel


def test_inspect_json_shapes_and_values(capsys):
    assert main(["inspect", "paper", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    scn = load_scenario("paper")
    k, m, kmax = scn.n_cells, scn.n_env, scn.mission("search").max_visits
    lik = np.array(out["likelihood"])
    assert lik.shape[:2] == (m, 3) and lik.shape[2] >= 3
    assert np.all(1 - lik.sum(axis=-1) <= 1e-12)
    assert np.array(out["V"]).shape == (m, kmax + 1)
    assert np.array(out["cell_accuracy"]).shape == (k, kmax + 1)
    assert np.array(out["combined_accuracy"]).shape == (k, kmax + 1)
    assert np.array(out["reduction"]).shape == (k, m)
    assert np.array(out["entropy_gain"]).shape == (k,)
    assert len(out["bayes_estimate"]) == k
    model = SensorModel(scn, kmax)
    np.testing.assert_allclose(out["cell_accuracy"], scn.env_prior @ model.v_table)
    # A1 (known w1) cells: A_i(k) = V_k(w1), no reduction, no entropy gain, delta* = w1
    a1 = scn.region_names.index("A1")
    np.testing.assert_allclose(out["cell_accuracy"][a1], out["V"][0])
    assert out["reduction"][a1] == [0.0, 0.0, 0.0] and out["entropy_gain"][a1] == 0.0
    assert out["bayes_estimate"][a1] == 0


def test_inspect_text_table(capsys):
    assert main(["inspect", "small"]) == 0
    text = capsys.readouterr().out
    assert "scenario small" in text and "V_1" in text


@pytest.mark.parametrize("sub", [[], ["inspect"]])
def test_help(sub):
    run = subprocess.run([sys.executable, "-m", "search_planner", *sub, "--help"], capture_output=True, text=True)
    assert run.returncode == 0 and "usage: search-planner" in run.stdout


def test_console_script_and_module_agree():
    script = Path(sys.executable).with_name("search-planner")
    a = subprocess.run([str(script), "inspect", "small", "--json"], capture_output=True, text=True)
    b = subprocess.run([sys.executable, "-m", "search_planner", "inspect", "small", "--json"],
                       capture_output=True, text=True)
    assert a.returncode == 0 and a.stdout == b.stdout
    json.loads(a.stdout)
