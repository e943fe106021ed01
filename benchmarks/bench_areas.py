"""Issue 19 targets: plans on the packaged ``survey_box`` against the full rectangle, side by side.

``survey_box`` is 100 x 100 cells rotated 30 degrees, an irregular area, a no-go zone on its east
edge and recovery cells (budget 2000, max_visits 3 for search and combined); ``paper100`` is the
full 100 x 100 rectangle with the same budget and visit cap. The area's runs differ from row to row
and it has recovery cells, so its plans take the ladder DP, the rectangle's the row walk. Every
case runs in a fresh subprocess of this tree (benchmarks/baseline.py) after an untimed warm-up plan
on both scenarios; the timed snippet is one plan, run ``REPEATS`` times, the best wall and CPU
times reported. A re-plan from mid-mission (its DP alone, the cell values given) alternates with
its plan from the start (values included) in one process, so the two see the same machine; it is
also set against paper100's plan, the issue's "no slower than that". The whole-process rows run
``search-planner plan`` itself, each process a first run after install (the user's cache off: the
scenario comes from its entry validated at install time), the median of three fresh processes each.
``python -m benchmarks areas``.
"""

from __future__ import annotations

import textwrap

from .baseline import run_python
from .bench_startup import _measured, median
from .timing import table

_SETUP = """
from search_planner.model.scenario import load_scenario
from search_planner.planning.planner import Planner
rectangle, area = Planner(load_scenario('paper100')), Planner(load_scenario('survey_box'))
rectangle.plan('search'); area.plan('search')
planner = PLANNER
"""

_STATE = """
import numpy as np
from search_planner.planning.flight_state import state_on_path
first = planner.plan(VEHICLE)
lanes = first.lanes
measured = [False, *lanes.measuring(first.plan)]
ends = [t for t in range(1, len(measured)) if measured[t - 1] and not measured[t]]
state = state_on_path(lanes, first.plan, ends[2] - 5)  # mid-way along the fourth pass
values = planner.cell_values(VEHICLE, 'proposed', planner.scenario.env_prior).reshape(
    planner.scenario.rows, planner.scenario.cols, lanes.max_visits + 1)
flying = lanes.continuation(state)
"""


REPEATS = 5  # the timed snippet runs this often; the best wall and CPU times count (the machine is shared)


def _timed(*cases: tuple[str, str]) -> str:
    """A snippet running each ``(key, code)`` case in turn, ``REPEATS`` rounds; the best wall and CPU
    seconds of each go to ``result[key]`` (cases timed in one process alternate, so both see the
    same machine)."""
    lines = ["import time as _t", f"for _ in range({REPEATS}):"]
    for key, code in cases:
        lines += ["    _cpu, _wall = _t.process_time(), _t.perf_counter()", textwrap.indent(code, "    "),
                  f"    _best = result.setdefault({key!r}, {{'wall': float('inf'), 'cpu': float('inf')}})",
                  "    _best['cpu'] = min(_best['cpu'], _t.process_time() - _cpu)",
                  "    _best['wall'] = min(_best['wall'], _t.perf_counter() - _wall)"]
    return "\n".join(lines) + "\n"


def _case(result: dict, key: str) -> dict:
    return {**result[key], "peak_rss_mib": result["peak_rss_mib"]}


def _plan(which: str, vehicle: str) -> dict:
    snippet = _timed(("plan", f"r = planner.plan({vehicle!r})\nresult['objective'] = r.objective\n"))
    return _case(run_python(snippet, baseline=False, setup=_SETUP.replace("PLANNER", which)), "plan")


def _replan(vehicle: str) -> tuple[dict, dict]:
    """A re-plan mid-mission and the plan from the start, alternating in one process."""
    snippet = _timed(("plan", f"r = planner.plan({vehicle!r})\n"),
                     ("replan", "s = flying.optimise(values)\nresult['objective'] = s.value\n"))
    setup = _SETUP.replace("PLANNER", "area") + _STATE.replace("VEHICLE", repr(vehicle))
    result = run_python(snippet, baseline=False, setup=setup)
    return _case(result, "replan"), _case(result, "plan")


def _row(label: str, ours: dict, against: dict, target: float) -> list[str]:
    ratio = ours["wall"] / against["wall"]
    cpu_ratio = ours["cpu"] / against["cpu"]
    return [label, f"{ours['wall']:.3f} s ({ours['cpu']:.3f})", f"{against['wall']:.3f} s ({against['cpu']:.3f})",
            f"{ratio:.2f}x ({cpu_ratio:.2f}x)", f"<= {target:g}x", f"{ours['peak_rss_mib']:.0f} MiB",
            f"{against['peak_rss_mib']:.0f} MiB", "yes" if ratio <= target else "NO"]


def _whole(scenario: str, vehicle: str) -> dict:
    """``search-planner plan SCENARIO --vehicle VEHICLE --json`` as a whole process (as a user runs it),
    each a first run after install: the user's cache of validated scenarios off, so only the entries
    built at install time are read. The median wall and CPU times of ``PROCESSES`` runs after one
    untimed run (its bytecode, as an installed package has)."""
    argv = ["plan", scenario, "--vehicle", vehicle, "--json"]
    _measured(argv, baseline=False, cache=False)
    runs = [_measured(argv, baseline=False, cache=False) for _ in range(PROCESSES)]
    return {"wall": median(runs, "wall"), "cpu": median(runs, "cpu"), "peak_rss_mib": max(r["rss"] for r in runs)}


PROCESSES = 3  # whole-process runs per case


def main() -> None:
    rows = []
    for vehicle in ("search", "combined"):
        area, rectangle = _plan("area", vehicle), _plan("rectangle", vehicle)
        rows.append(_row(f"{vehicle}: survey_box vs paper100 (budget 2000, max_visits 3)", area, rectangle, 1.5))
        replan, plan = _replan(vehicle)
        rows.append(_row(f"{vehicle}: re-plan mid-mission on survey_box vs its plan from the start", replan, plan,
                         1.0))
        rows.append(_row(f"{vehicle}: re-plan mid-mission on survey_box vs paper100's plan", replan, rectangle, 1.5))
        rows.append(_row(f"{vehicle}: whole `plan` process (first run), survey_box vs paper100",
                         _whole("survey_box", vehicle), _whole("paper100", vehicle), 1.5))
    print(table("benchmark: survey areas (issue 19), survey_box (100x100 rotated 30 deg, irregular area, no-go "
                "zone, recovery cell) vs the full 100x100 rectangle paper100, same run",
                ["case", "ours wall (cpu)", "against wall (cpu)", "ratio wall (cpu)", "target", "ours RSS",
                 "against RSS", "met"], rows))


if __name__ == "__main__":
    main()
