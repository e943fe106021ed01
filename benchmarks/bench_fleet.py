"""Issue 20 targets: fleet plans (docs/fleets.md) against one vehicle's plan on the same area with
the fleet's total budget, measured in the same run.

- the packaged ``fleet`` (60 x 60, three vehicles, budgets 300 / 200 / 130, one with a recovery
  cell) against one vehicle with 630 moves from the first vehicle's start: target <= 3x;
- four vehicles on ``paper100`` (100 x 100, budgets 4 x 800, starts on rows 0, 33, 66, 99) against
  one vehicle with 3200 moves from row 0: target <= 5 s for the fleet.

Every case runs in a fresh subprocess of this tree after an untimed warm-up plan (the compiled
kernels loaded, the fleet bounds' kernel included); the timed snippet is one plan.
``python -m benchmarks fleet``.
"""

from __future__ import annotations

from .baseline import run_python
from .timing import table

_SETUP = """
import dataclasses
from search_planner.model.scenario import Mission, load_scenario
from search_planner.planning.fleet import load_fleet_kernels
from search_planner.planning.fleet_planner import plan_fleet
from search_planner.planning.planner import Planner, load_kernels
scenario = load_scenario(NAME)
if FLEET is not None:
    scenario = dataclasses.replace(scenario, fleet=tuple((n, Mission(b, r, s, 3)) for n, b, r, s in FLEET))
total = sum(m.budget for _, m in scenario.fleet)
first = scenario.fleet[0][1]
alone = dataclasses.replace(scenario, fleet=(), missions={**scenario.missions, "search": dataclasses.replace(
    first, budget=total, end=None)})
fleet, single = Planner(scenario), Planner(alone)
Planner(load_scenario('paper')).plan('search')  # warm-up: the kernels loaded (those of areas and
load_kernels(area=True)  # recovery cells too: a vehicle with a recovery cell takes the ladder DP)
load_fleet_kernels()  # the split's bounds
"""

_FOUR = [("a", 800, 0, "west"), ("b", 800, 33, "east"), ("c", 800, 66, "west"), ("d", 800, 99, "east")]


def _timed(code: str) -> str:
    return f"import time as _t\n_cpu = _t.process_time()\n{code}result['cpu'] = _t.process_time() - _cpu\n"


def _run(name: str, fleet: list | None, which: str) -> dict:
    code = ("r = plan_fleet(fleet)\nresult['optimisations'] = r.fleet.optimisations\n" if which == "fleet"
            else "r = single.plan('search')\n")
    snippet = _timed(code + "result['objective'] = r.objective\n")
    return run_python(snippet, baseline=False, setup=_SETUP.replace("NAME", repr(name)).replace("FLEET", repr(fleet)))


def main() -> None:
    rows = []
    for label, name, fleet, target, absolute in (
            ("fleet: 3 vehicles (300/200/130) vs one vehicle with 630", "fleet", None, 3.0, None),
            ("paper100: 4 vehicles (4 x 800) vs one vehicle with 3200", "paper100", _FOUR, None, 5.0)):
        ours, against = _run(name, fleet, "fleet"), _run(name, fleet, "single")
        ratio = ours["seconds"] / against["seconds"]
        met = ratio <= target if target is not None else ours["seconds"] <= absolute
        rows.append([label, f"{ours['seconds']:.2f} s ({ours['cpu']:.2f})", str(ours["optimisations"]),
                     f"{against['seconds']:.2f} s ({against['cpu']:.2f})", f"{ratio:.2f}x",
                     f"<= {target:g}x" if target is not None else f"<= {absolute:g} s",
                     f"{ours['objective']:.2f} / {against['objective']:.2f}", "yes" if met else "NO"])
    print(table("benchmark: fleets (issue 20), fleet plan vs one vehicle with the total budget, same run",
                ["case", "fleet wall (cpu)", "band optimisations", "one vehicle wall (cpu)", "ratio", "target",
                 "objective fleet / one", "met"], rows))


if __name__ == "__main__":
    main()
