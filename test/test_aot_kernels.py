"""The kernels compiled ahead of time (search_planner/planning/aot_kernels.py, docs/scaling.md
"Start-up") give the JIT kernels' results bit for bit, are used without numba, and a module built
from other sources is never used."""

import os
import subprocess
import sys

import numpy as np
import pytest

from search_planner.model.scenario import load_scenario
from search_planner.planning import aot_kernels, kernels
from search_planner.planning.fleet_planner import plan_fleet
from search_planner.planning.maxplus import best_within, best_within_each, lane_step
from search_planner.planning.measured_cells import choose_batch, pooled_counts
from search_planner.planning.planner import Planner

MODULE = aot_kernels.load()
# ``make test`` (and so CI) builds the module at install and sets SEARCH_PLANNER_REQUIRE_ROS=1: there
# a missing module fails (test_the_module_is_built_by_the_install), elsewhere these tests skip
REQUIRED = os.environ.get("SEARCH_PLANNER_REQUIRE_ROS") == "1"
built = pytest.mark.skipif(MODULE is None and not REQUIRED,
                           reason="the ahead-of-time kernels are not built (compile_kernels)")


@built
def test_the_module_is_built_by_the_install():
    assert MODULE is not None, "no ahead-of-time kernel module of these sources: did compile_kernels fail?"


def _random_row(rng, size):
    row = rng.normal(size=size)
    row[rng.random(size) < 0.3] = -np.inf
    return row


def _aot_and_jit(kernel, *args):
    """``kernel`` on copies of ``args``: ahead of time and JIT (both return value and mutated arrays)."""
    function, fits = kernel.aot
    assert fits(args)
    results = []
    for run in (function, kernel.compiled):
        copies = tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)
        results.append((run(*copies), copies))
    return results


def _same(a, b) -> bool:
    """Bit for bit (NaN-free), through tuples."""
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    return a == b


@built
def test_the_maxplus_kernels_give_the_jit_results_on_random_inputs():
    rng = np.random.default_rng(3)
    for _ in range(20):
        top, bottom = _random_row(rng, 40), np.maximum.accumulate(_random_row(rng, 25))
        (aot, _), (jit, _) = _aot_and_jit(best_within, top, bottom, int(rng.integers(0, 70)))
        assert aot == jit
        (_, aot_args), (_, jit_args) = _aot_and_jit(best_within_each, top, bottom, int(rng.integers(0, 20)),
                                                    _random_row(rng, 30))
        assert _same(aot_args, jit_args)


@built
def test_lane_step_gives_the_jit_results_on_random_states():
    rng = np.random.default_rng(5)
    for trial in range(12):
        n_m, n_c, visits, cols = 3, 60, 2, 7
        state = _random_row(rng, n_m * 3 * 2 * 2 * n_c).reshape(n_m, 3, 2, 2, n_c)
        new = np.full_like(state, -np.inf)
        full_r, gain_r = rng.normal(size=visits + 1), rng.normal(size=(2, visits + 1, cols + 1))
        flags = [bool(b) for b in rng.integers(0, 2, 6)]
        args = (new, state, full_r, gain_r[:, :, :] if trial % 2 else gain_r[::-1], np.array([0, 1]),
                int(trial % 2), flags[0], flags[1], flags[2], flags[3], float(rng.normal()), flags[4], flags[5],
                int(rng.integers(1, 8)))
        (_, aot_args), (_, jit_args) = _aot_and_jit(lane_step, *args)
        assert np.isfinite(aot_args[0]).any() or trial % 3 == 0  # the step reached some state
        assert _same(aot_args, jit_args)


@built
def test_the_measured_cells_kernels_give_the_jit_results_on_random_inputs():
    rng = np.random.default_rng(11)
    cols, k = 6, 3
    rest_full, rest_partial = rng.normal(size=k), rng.normal(size=(k - 1, 2, cols + 1))
    rows = rng.normal(size=(15, cols, k))
    (aot, _), (jit, _) = _aot_and_jit(choose_batch, rows, rest_full, rest_partial)
    assert _same(aot, jit) and aot[1].any()
    draws = rng.integers(0, 2, size=(cols, 2, 4, cols))
    (aot, _), (jit, _) = _aot_and_jit(pooled_counts, draws, rng.normal(size=(cols, 2, k)), rest_full, rest_partial)
    assert _same(aot, jit) and aot[2].sum() == cols * 2 * 4 * (cols - 1)  # every other cell of every draw


@built
@pytest.mark.parametrize(("name", "vehicle"), [("paper", "search"), ("paper", "combined"),
                                               ("paper", "characterization"), ("paper40", "search"),
                                               ("survey_box", "search"), ("survey_box", "characterization")])
def test_plans_are_identical_ahead_of_time_and_jit(name, vehicle):
    scenario = load_scenario(name)
    with kernels.forced("jit"):
        jit = Planner(scenario).plan(vehicle, "proposed")
    with kernels.forced("compiled"):
        aot = Planner(scenario).plan(vehicle, "proposed")
    assert aot.plan == jit.plan and aot.objective == jit.objective and aot.cost == jit.cost


@built
def test_fleet_plans_are_identical_ahead_of_time_and_jit():
    """The fleet split's kernels (fleet_kernels.py) on top of the lane optimiser's."""
    scenario = load_scenario("fleet")
    assert len(scenario.fleet) >= 2
    with kernels.forced("jit"):
        jit = plan_fleet(Planner(scenario)).fleet
    with kernels.forced("compiled"):
        aot = plan_fleet(Planner(scenario)).fleet
    assert aot.value == jit.value and aot.optimal == jit.optimal
    assert [(v.name, v.band, v.plan) for v in aot.vehicles] == [(v.name, v.band, v.plan) for v in jit.vehicles]


def test_arguments_of_other_types_are_not_given_to_the_module():
    fits = aot_kernels.fits(aot_kernels.EXPORTS[("ladder_kernel", "ladder_step")][1])
    args = [np.zeros((1,) * 6), np.zeros((1,) * 6), np.zeros(1), np.zeros((1, 1, 1)), np.zeros((1, 1), np.int64),
            1, 1, 1, 1, 1, 1, True, True, True, 1, np.zeros(1, np.int8), np.zeros((3, 1), bool), np.zeros(4),
            np.zeros(8, np.int64)]
    assert fits(tuple(args))
    for i, wrong in [(0, np.zeros((1,) * 5)), (4, np.zeros((1, 1), np.int32)), (2, np.zeros(1, np.float32)),
                     (17, np.zeros(8)[::2]), (15, [0]), (16, np.zeros((3, 1), np.int8)), (18, np.zeros(8, np.int32))]:
        assert not fits(tuple(args[:i] + [wrong] + args[i + 1:])), i
    assert not fits(tuple(args[:-1]))
    assert fits(tuple(args[:17] + [np.zeros(8)[2:6]] + args[18:]))  # contiguous, though a view


def test_a_module_built_from_other_sources_is_not_used(tmp_path):
    edited = tmp_path / "maxplus.py"
    edited.write_text(aot_kernels.SOURCES[0].read_text() + "\n")
    other = (edited, *aot_kernels.SOURCES[1:])
    assert aot_kernels.module_name(other) != aot_kernels.module_name()
    assert aot_kernels.load(other) is None
    if MODULE is not None:
        assert MODULE.__name__.endswith(aot_kernels.module_name())


@built
def test_a_large_plan_and_a_fleet_plan_run_ahead_of_time_without_numba():
    code = ("import sys\nfrom search_planner.planning.planner import Planner\n"
            "from search_planner.planning import kernels\n"
            "from search_planner.model.scenario import load_scenario\n"
            "with kernels.forced('compiled'):\n"
            "    Planner(load_scenario('paper40')).plan('search', 'proposed')\n"
            "    from search_planner.planning.fleet_planner import plan_fleet\n"
            "    plan_fleet(Planner(load_scenario('fleet')))\n"
            "print('numba' in sys.modules, kernels.RUNTIME.aot is not None)\n")
    env = {k: v for k, v in os.environ.items() if k != aot_kernels.DISABLE}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env)
    assert done.stdout.split() == ["False", "True"], done.stderr
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                          env={**env, aot_kernels.DISABLE: "0"})
    assert done.stdout.split() == ["True", "False"], done.stderr
