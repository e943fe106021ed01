"""Issue 19 targets: plans on the packaged ``survey_box`` against the full rectangle, side by side.

``survey_box`` is 100 x 100 cells rotated 30 degrees, an irregular area, a no-go zone on its east
edge and recovery cells (budget 2000, max_visits 3 for search and combined); ``paper100`` is the
full 100 x 100 rectangle with the same budget and visit cap. The area's runs differ from row to row
and it has recovery cells, so its plans take the ladder DP, the rectangle's the row walk. Every
case runs in a fresh subprocess of this tree (benchmarks/baseline.py) after an untimed warm-up plan
on both scenarios; the timed snippet is one plan, run ``REPEATS`` times, the best wall and CPU
times reported; the whole-process rows run ``search-planner plan`` itself, the median of three
fresh processes each. ``python -m benchmarks areas``.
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


REPEATS = 3  # the timed snippet runs this often; the best wall and CPU times count (the machine is shared)


def _timed(code: str) -> str:
    body = textwrap.indent(code, "    ")
    return ("import time as _t\nresult['cpu'] = result['wall'] = float('inf')\n"
            f"for _ in range({REPEATS}):\n    _cpu, _wall = _t.process_time(), _t.perf_counter()\n{body}"
            "    result['cpu'] = min(result['cpu'], _t.process_time() - _cpu)\n"
            "    result['wall'] = min(result['wall'], _t.perf_counter() - _wall)\n")


def _plan(which: str, vehicle: str) -> dict:
    snippet = _timed(f"r = planner.plan({vehicle!r})\nresult['objective'] = r.objective\nresult['cost'] = r.cost\n")
    return run_python(snippet, baseline=False, setup=_SETUP.replace("PLANNER", which))


def _replan(vehicle: str) -> dict:
    snippet = _timed("s = flying.optimise(values)\nresult['objective'] = s.value\n"
                     "result['cost'] = flying.cost(s.plan)\n")
    setup = _SETUP.replace("PLANNER", "area") + _STATE.replace("VEHICLE", repr(vehicle))
    return run_python(snippet, baseline=False, setup=setup)


def _row(label: str, ours: dict, against: dict, target: float) -> list[str]:
    ratio = ours["wall"] / against["wall"]
    cpu_ratio = ours["cpu"] / against["cpu"]
    return [label, f"{ours['wall']:.3f} s ({ours['cpu']:.3f})", f"{against['wall']:.3f} s ({against['cpu']:.3f})",
            f"{ratio:.2f}x ({cpu_ratio:.2f}x)", f"<= {target:g}x", f"{ours['peak_rss_mib']:.0f} MiB",
            f"{against['peak_rss_mib']:.0f} MiB", "yes" if ratio <= target else "NO"]


def _whole(scenario: str, vehicle: str) -> dict:
    """``search-planner plan SCENARIO --vehicle VEHICLE --json`` as a whole process (as a user runs it),
    the median wall and CPU times of ``PROCESSES`` runs after one untimed run (its bytecode and cache)."""
    argv = ["plan", scenario, "--vehicle", vehicle, "--json"]
    _measured(argv, baseline=False)
    runs = [_measured(argv, baseline=False) for _ in range(PROCESSES)]
    return {"wall": median(runs, "wall"), "cpu": median(runs, "cpu"), "peak_rss_mib": max(r["rss"] for r in runs)}


PROCESSES = 3  # whole-process runs per case


def main() -> None:
    rows = []
    for vehicle in ("search", "combined"):
        area, rectangle = _plan("area", vehicle), _plan("rectangle", vehicle)
        rows.append(_row(f"{vehicle}: survey_box vs paper100 (budget 2000, max_visits 3)", area, rectangle, 1.5))
        rows.append(_row(f"{vehicle}: re-plan mid-mission on survey_box vs its plan from the start",
                         _replan(vehicle), area, 1.0))
        rows.append(_row(f"{vehicle}: whole `plan` process, survey_box vs paper100", _whole("survey_box", vehicle),
                         _whole("paper100", vehicle), 1.5))
    print(table("benchmark: survey areas (issue 19), survey_box (100x100 rotated 30 deg, irregular area, no-go "
                "zone, recovery cell) vs the full 100x100 rectangle paper100, same run",
                ["case", "ours wall (cpu)", "against wall (cpu)", "ratio wall (cpu)", "target", "ours RSS",
                 "against RSS", "met"], rows))


if __name__ == "__main__":
    main()
