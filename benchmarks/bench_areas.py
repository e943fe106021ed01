"""Issue 19 targets: plans on a rotated, irregular survey area against the rectangle, side by side.

The area is ``paper100`` (100 x 100, budget 2000, max_visits 3) rotated 30 degrees with an irregular
area polygon, a no-go zone on its east edge and a recovery cell, built here from masks
(:func:`area_scenario`; the packaged ``survey_box`` scenario is built the same way from its file).
Its runs differ from row to row, so its plans take the ladder DP, the rectangle's the row walk.
Every case runs in a fresh subprocess of this tree (benchmarks/baseline.py) after an untimed
warm-up plan on both scenarios; the timed snippet is one plan. ``python -m benchmarks areas``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .baseline import run_python
from .timing import table

# the area's outline and the no-go zone, in grid coordinates (columns, rows; cell (r, c) is centred
# at (c + 0.5, r + 0.5)): an irregular hexagon-ish box and a bite out of its east edge
OUTLINE = [(4.0, 0.0), (60.0, 2.0), (97.0, 8.0), (93.0, 55.0), (99.0, 99.5), (30.0, 97.0), (2.0, 70.0), (8.0, 35.0)]
NO_GO = [(88.0, 40.0), (100.5, 40.0), (100.5, 52.0), (88.0, 52.0)]
END = (99, -1)  # recovery at the south-west corner's outside cell


def _inside(polygon: list[tuple[float, float]], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Even-odd rule: which points ``(x, y)`` lie inside ``polygon``."""
    inside = np.zeros(x.shape, bool)
    for (x0, y0), (x1, y1) in zip(polygon, polygon[1:] + polygon[:1], strict=True):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            at = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < at)
    return inside


def area_scenario():
    """``paper100`` on the rotated irregular area with the no-go zone, search and combined recovered at ``END``."""
    from search_planner.model.lane_geometry import LaneGeometry
    from search_planner.model.scenario import load_scenario

    base = load_scenario("paper100")
    rows, cols = base.rows, base.cols
    y, x = np.mgrid[0:rows, -1: cols + 1] + 0.5
    blocked = _inside(NO_GO, x, y)
    survey = _inside(OUTLINE, x[:, 1:-1], y[:, 1:-1])
    geometry = LaneGeometry.from_masks(survey, blocked)
    missions = {name: dataclasses.replace(m, end=END if name != "characterization" else None)
                for name, m in base.missions.items()}
    return dataclasses.replace(base, name="paper100-area", rotation=30.0, lanes=geometry, missions=missions)


_SETUP = """
from search_planner.model.scenario import load_scenario
from search_planner.planning.planner import Planner
from benchmarks.bench_areas import area_scenario
rectangle, area = Planner(load_scenario('paper100')), Planner(area_scenario())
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


def _timed(code: str) -> str:
    return f"import time as _t\n_cpu = _t.process_time()\n{code}result['cpu'] = _t.process_time() - _cpu\n"


def _plan(which: str, vehicle: str) -> dict:
    snippet = _timed(f"r = planner.plan({vehicle!r})\nresult['objective'] = r.objective\nresult['cost'] = r.cost\n")
    return run_python(snippet, baseline=False, setup=_SETUP.replace("PLANNER", which))


def _replan(vehicle: str) -> dict:
    snippet = _timed("s = flying.optimise(values)\nresult['objective'] = s.value\n"
                     "result['cost'] = flying.cost(s.plan)\n")
    setup = _SETUP.replace("PLANNER", "area") + _STATE.replace("VEHICLE", repr(vehicle))
    return run_python(snippet, baseline=False, setup=setup)


def _row(label: str, ours: dict, against: dict, target: float) -> list[str]:
    ratio = ours["seconds"] / against["seconds"]
    return [label, f"{ours['seconds']:.3f} s ({ours['cpu']:.3f})", f"{against['seconds']:.3f} s ({against['cpu']:.3f})",
            f"{ratio:.2f}x", f"<= {target:g}x", f"{ours['peak_rss_mib']:.0f} MiB", f"{against['peak_rss_mib']:.0f} MiB",
            "yes" if ratio <= target else "NO"]


def main() -> None:
    rows = []
    for vehicle in ("search", "combined"):
        area, rectangle = _plan("area", vehicle), _plan("rectangle", vehicle)
        rows.append(_row(f"{vehicle}: area vs rectangle (budget 2000, max_visits 3)", area, rectangle, 1.5))
        rows.append(_row(f"{vehicle}: re-plan mid-mission on the area vs its plan from the start", _replan(vehicle),
                         area, 1.0))
    print(table("benchmark: survey areas (issue 19), 100x100 rotated 30 deg, irregular area, no-go zone, recovery "
                "cell, vs the full 100x100 rectangle, same run",
                ["case", "ours wall (cpu)", "against wall (cpu)", "ratio", "target", "ours RSS", "against RSS",
                 "met"], rows))


if __name__ == "__main__":
    main()
