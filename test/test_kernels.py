"""The kernels run interpreted or compiled with identical results (search_planner/planning/kernels.py,
docs/scaling.md "Start-up"); a small plan in a fresh process never imports numba."""

import os
import subprocess
import sys

import numpy as np
import pytest

from search_planner.model.scenario import load_scenario
from search_planner.planning import kernels
from search_planner.planning.maxplus import _convolve, best_within, best_within_each
from search_planner.planning.planner import Planner

CASES = [("small", "search", "proposed"), ("small", "combined", "proposed"), ("small", "characterization", "proposed"),
         ("small", "characterization", "entropy"), ("paper", "search", "proposed"), ("paper", "combined", "proposed"),
         ("paper", "search", "no-env"), ("paper40", "search", "proposed")]


@pytest.mark.parametrize(("name", "vehicle", "method"), CASES)
def test_interpreted_and_compiled_plans_are_identical(name, vehicle, method):
    scenario = load_scenario(name)
    with kernels.forced("python"):
        interpreted = Planner(scenario).plan(vehicle, method)
    with kernels.forced("compiled"):
        compiled = Planner(scenario).plan(vehicle, method)
    assert interpreted.plan == compiled.plan
    assert interpreted.objective == compiled.objective and interpreted.cost == compiled.cost


@pytest.mark.parametrize("how", ["python", "compiled"])
def test_kernels_against_brute_force(how):
    rng = np.random.default_rng(7)
    row, gain = rng.normal(size=12), rng.normal(size=6)
    row[3] = -np.inf
    out = np.empty(12)
    with kernels.forced(how):
        _convolve(row, gain, 5, out)
    # out[c] = max over p = 1..5 with p <= c of row[c - p] + gain[p]; -inf where no p fits (c = 0)
    expected = [max((row[c - p] + gain[p] for p in range(1, 6) if p <= c), default=-np.inf) for c in range(12)]
    assert out.tolist() == expected
    top, bottom = rng.normal(size=8), rng.normal(size=5)
    prefix = np.maximum.accumulate(bottom)
    each = np.full(4, -np.inf)
    with kernels.forced(how):
        within = best_within(top, prefix, 6)
        best_within_each(top, prefix, 2, each)
    assert within == max(top[a] + bottom[b] for a in range(8) for b in range(5) if a + b <= 6)
    assert each.tolist() == [max(top[a] + bottom[b] for a in range(8) for b in range(5) if a + b <= 2 + j)
                             for j in range(4)]


@pytest.mark.parametrize("how", ["python", "compiled"])
def test_the_convolution_of_one_parity_rows_against_brute_force(how):
    """A state's costs have one parity and start at its first reachable cost: the convolution then
    sums over those costs only, and must give every maximum a direct loop over all lengths gives."""
    rng = np.random.default_rng(11)
    for size, p_max, first, parity in ((21, 6, 0, 0), (21, 6, 3, 1), (20, 25, 5, 1), (9, 8, 8, 0), (30, 7, 30, 0)):
        row = rng.normal(size=size)
        row[:first] = -np.inf
        row[first + 1 - parity::2] = -np.inf  # only costs first, first + 2, ... (first + 1, ... when parity 1)
        gain = np.concatenate([[0.0], rng.normal(size=p_max)])
        out = np.empty(size)
        with kernels.forced(how):
            _convolve(row, gain, p_max, out)
        expected = [max((row[c - p] + gain[p] for p in range(1, p_max + 1) if p <= c), default=-np.inf)
                    for c in range(size)]
        assert out.tolist() == expected


def test_a_small_plan_runs_without_numba_and_a_large_call_compiles():
    code = ("import sys\nfrom search_planner.planning.planner import Planner\n"
            "from search_planner.planning import kernels\n"
            "from search_planner.model.scenario import load_scenario\n"
            "Planner(load_scenario('paper')).plan('search', 'proposed')\n"
            "print('numba' in sys.modules, kernels.RUNTIME.compiled)\n"
            "import numpy as np\nfrom search_planner.planning.maxplus import _convolve\n"
            "n = kernels.SMALL_ELEMENTS\n_convolve(np.zeros(n), np.zeros(4), 3, np.empty(n))\n"
            "print('numba' in sys.modules, kernels.RUNTIME.compiled)\n")
    env = {**os.environ, "SEARCH_PLANNER_AOT_KERNELS": "0"}  # the JIT path (test_aot_kernels.py: the other)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env)
    assert done.stdout.split() == ["False", "False", "True", "True"], done.stderr


def test_forced_refuses_an_unknown_mode():
    with pytest.raises(ValueError, match="how = 'fast'"):
        kernels.forced("fast").__enter__()
