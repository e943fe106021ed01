"""Issue 10 targets: survey-scale plans against commit 4bc3659, run side by side (same venv, same load).

Every case runs in a fresh subprocess per tree (benchmarks/baseline.py): the setup (untimed) loads
the scenario and makes one warm-up plan on ``paper`` (so numba's cached kernel is loaded, as in a
running node); the timed snippet is one plan. Peak RSS is the subprocess's. ``python -m benchmarks
planners`` prints these tables after the issue-3 ones; ``python -m benchmarks scaling`` prints the
time/memory table of docs/scaling.md.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from .baseline import COMMIT, run_python
from .timing import table

SCENARIOS = Path(__file__).resolve().parents[1] / "search_planner" / "scenarios"

_SETUP = {
    True: "from search_planner.scenario import load_scenario\nfrom search_planner.planning import Planner\n",
    False: ("from search_planner.model.scenario import load_scenario\n"
            "from search_planner.planning.planner import Planner\n"),
}
_WARM = "Planner(load_scenario('paper')).plan('search', 'proposed')\n"

# the state of a vehicle mid-mission: 2 passes flown, heading east in row 3 at column 4
_STATE = """
import numpy as np
from search_planner.planning.lanes import LaneState, EAST
from search_planner.planning.lane_optimizer import optimise_lanes
lanes = planner.lanes(VEHICLE)
values = planner.cell_values(VEHICLE, 'proposed', planner.scenario.env_prior).reshape(
    planner.scenario.rows, planner.scenario.cols, lanes.max_visits + 1)
visits = np.zeros((planner.scenario.rows, planner.scenario.cols), int)
visits[0] = visits[1] = 1
visits[3, :5] = 1
cols = planner.scenario.cols
moves = 2 * (cols + 1) + 2 + 5
lanes = lanes.continuation(LaneState(used=moves, row=3, col=4, side=EAST, visits=visits))
"""


def _planner(path: str, baseline: bool, jobs: int = 1) -> str:
    """Setup code: the scenario's planner (``jobs`` processes for P̄ sampling; 4bc3659 has no ``jobs``)."""
    options = f", jobs={jobs}" if jobs != 1 else ""
    return _SETUP[baseline] + _WARM + f"planner = Planner(load_scenario({path!r}){options})\n"


def _timed(code: str) -> str:
    """``code`` with its CPU seconds in ``result['cpu']`` (wall time is the runner's)."""
    return f"import time as _t\n_cpu = _t.process_time()\n{code}result['cpu'] = _t.process_time() - _cpu\n"


def _case(path: str, vehicle: str, baseline: bool, timeout: float | None = None) -> dict:
    snippet = _timed(f"r = planner.plan({vehicle!r}, 'proposed')\nresult['objective'] = r.objective\n")
    return run_python(snippet, baseline=baseline, setup=_planner(path, baseline), timeout=timeout)


def _replan(path: str, vehicle: str = "search") -> dict:
    snippet = _timed("s = optimise_lanes(lanes, values)\nresult['objective'] = s.value\n")
    return run_python(snippet, baseline=False, setup=_planner(path, False) + _STATE.replace("VEHICLE", repr(vehicle)))


def _row(label, ours, old, target_s, target_ratio, rss_limit=None, compare=True) -> list[str]:
    ratio = old["seconds"] / ours["seconds"] if old else None
    same = "-" if not compare else (
        "yes" if abs(ours["objective"] - old["objective"]) <= 1e-9 * max(1.0, abs(old["objective"])) else "NO")
    met = ours["seconds"] <= target_s and (target_ratio is None or ratio >= target_ratio)
    met = met and (rss_limit is None or ours["peak_rss_mib"] <= rss_limit)
    target = ", ".join(part for part in (f"<= {target_s:g} s" if target_s != float("inf") else "",
                                         f">= {target_ratio:g}x" if target_ratio else "") if part) + (
        f", <= {rss_limit} MiB" if rss_limit else "")
    cpu_ratio = old["cpu"] / ours["cpu"] if old else None
    return [label, f"{ours['seconds']:.3f} s ({ours['cpu']:.3f})", f"{old['seconds']:.3f} s ({old['cpu']:.3f})",
            f"{ratio:.1f}x ({cpu_ratio:.1f}x)", target, f"{ours['peak_rss_mib']:.0f} MiB",
            f"{old['peak_rss_mib']:.0f} MiB" if old else "-", same, "yes" if met else "NO"]


def main() -> None:
    rows = []
    p100, p200 = str(SCENARIOS / "paper100.yaml"), str(SCENARIOS / "paper200.yaml")
    for vehicle in ("search", "combined"):
        rows.append(_row(f"{vehicle} paper100 (budget 2000, max_visits 3)", _case(p100, vehicle, False),
                         _case(p100, vehicle, True), 0.5, 10))
        rows.append(_row(f"{vehicle} paper200 (budget 4000)", _case(p200, vehicle, False),
                         _case(p200, vehicle, True), 2.0, None, 300))
    for vehicle in ("search", "combined"):
        rows.append(_row(f"re-plan mid-mission, paper {vehicle} (vs 4bc3659 from start)", _replan("paper", vehicle),
                         _case("paper", vehicle, True), 0.010, None, compare=False))
        rows.append(_row(f"re-plan mid-mission, paper40 {vehicle} budget 400 (vs 4bc3659 from start)",
                         _replan("paper40", vehicle), _case("paper40", vehicle, True), 0.150, None, compare=False))
    rows.append(_row("characterization paper40, sampled Pbar (Nbar = 20)",
                     _case("paper40", "characterization", False), _case("paper40", "characterization", True),
                     float("inf"), 10))
    print(table(f"benchmark: survey scale (issue 10), ours vs {COMMIT} side by side",
                ["case", "ours wall (cpu)", f"{COMMIT} wall (cpu)", "ratio wall (cpu)", "target", "ours RSS",
                 f"{COMMIT} RSS", "same objective", "met"], rows))
    print(table(f"benchmark: characterization plan, paper100 (budget 300, sampled Pbar, Nbar = 20) vs {COMMIT}",
                ["case", "ours wall (cpu)", f"{COMMIT} wall", "ratio", "target", "ours RSS", "met"],
                characterization_100()))
    equality()


BASELINE_STOP_S = 120.0  # 4bc3659 needs well over 300 s for paper100's characterization plan


def characterization_100() -> list[list[str]]:
    """The characterization plan on paper100 with 1 and 2 processes for the Pbar sampling; 4bc3659
    stopped after ``BASELINE_STOP_S`` (its time is then only a lower bound)."""
    path = str(SCENARIOS / "paper100.yaml")
    snippet = _timed("r = planner.plan('characterization', 'proposed')\nresult['objective'] = r.objective\n")
    try:
        old = run_python(snippet, baseline=True, setup=_planner(path, True), timeout=BASELINE_STOP_S)
        old_s, old_text = old["seconds"], f"{old['seconds']:.1f} s"
    except subprocess.TimeoutExpired:
        old_s, old_text = None, f"> {BASELINE_STOP_S:g} s (stopped)"
    rows = []
    for jobs in (1, 2):
        ours = run_python(snippet, baseline=False, setup=_planner(path, False, jobs))
        ratio = f"{old_s / ours['seconds']:.1f}x" if old_s else f"> {BASELINE_STOP_S / ours['seconds']:.0f}x"
        rows.append([f"--jobs {jobs}", f"{ours['seconds']:.2f} s ({ours['cpu']:.2f})", old_text, ratio, "<= 30 s",
                     f"{ours['peak_rss_mib']:.0f} MiB", "yes" if ours["seconds"] <= 30 else "NO"])
    return rows


EQUALITY_CASES = [(name, vehicle, method) for name in ("small", "paper", "paper40")
                  for vehicle, method in (("search", "proposed"), ("search", "no-env"), ("combined", "proposed"),
                                          ("combined", "entropy"), ("combined", "lawnmower"))]
EQUALITY_CASES += [("small", "characterization", "proposed"), ("paper", "characterization", "proposed"),
                   ("paper", "characterization", "entropy")]


def equality() -> None:
    """Objectives of every packaged scenario's plans, ours vs 4bc3659 (1e-9 relative)."""
    code = "".join(f"result[{str(case)!r}] = planner_{i}.plan({case[1]!r}, {case[2]!r}).objective\n"
                   for i, case in enumerate(EQUALITY_CASES))
    results = {}
    for baseline in (True, False):
        setup = _SETUP[baseline] + "".join(f"planner_{i} = Planner(load_scenario({case[0]!r}))\n"
                                           for i, case in enumerate(EQUALITY_CASES))
        results[baseline] = run_python(code, baseline=baseline, setup=setup)
    rows = []
    for case in EQUALITY_CASES:
        old, new = results[True][str(case)], results[False][str(case)]
        same = abs(new - old) <= 1e-9 * max(1.0, abs(old))
        rows.append([*case, f"{new:.12g}", f"{old:.12g}", "yes" if same else "NO"])
    print(table(f"benchmark: objectives equal to {COMMIT}'s (1e-9 relative)",
                ["scenario", "vehicle", "method", "ours", COMMIT, "equal"], rows))


def scaling() -> None:
    """Time and peak RSS of search plans for growing grids and budgets (docs/scaling.md)."""
    cases = [("paper", 10, 60), ("paper40", 40, 400), (str(SCENARIOS / "paper100.yaml"), 100, 500),
             (str(SCENARIOS / "paper100.yaml"), 100, 1000), (str(SCENARIOS / "paper100.yaml"), 100, 2000),
             (str(SCENARIOS / "paper200.yaml"), 200, 2000), (str(SCENARIOS / "paper200.yaml"), 200, 4000)]
    rows = []
    for path, n, budget in cases:
        setup = _planner(path, False) + (
            "import dataclasses\n"
            "from search_planner.planning.lane_optimizer import optimise_lanes\n"
            f"lanes = dataclasses.replace(planner.lanes('search'), budget={budget})\n"
            "values = planner.cell_values('search', 'proposed', planner.scenario.env_prior).reshape(\n"
            "    planner.scenario.rows, planner.scenario.cols, lanes.max_visits + 1)\n")
        r = run_python(_timed("result['objective'] = optimise_lanes(lanes, values).value\n"), baseline=False,
                       setup=setup)
        work = n * budget * n  # rows x budget x cols: the partial-pass convolution
        rows.append([f"{n}x{n}", str(budget), f"{r['seconds']:.3f} s", f"{r['cpu']:.3f} s",
                     f"{r['peak_rss_mib']:.0f} MiB", f"{work / 1e6:.1f}", f"{r['cpu'] / work * 1e9:.2f}"])
    print(table("benchmark: optimiser scaling (search/proposed, max_visits 3)",
                ["grid", "budget", "wall", "cpu", "peak RSS", "R*B*C / 1e6", "cpu ns per R*B*C"], rows))
