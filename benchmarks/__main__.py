"""Run every benchmark and print its table."""

from __future__ import annotations

import sys

from . import bench_areas, bench_evaluate, bench_inspect, bench_planners, bench_replan, bench_startup, bench_survey

LONG = {"soak"}  # run only when named: `python -m benchmarks soak [--minutes 10]`

SUITES = {"inspect": bench_inspect.main, "planners": bench_planners.main,
          "evaluate": bench_evaluate.main, "replan": bench_replan.main,
          "scaling": bench_survey.scaling, "startup": bench_startup.main, "areas": bench_areas.main,
          "fleet": lambda: __import__("benchmarks.bench_fleet").bench_fleet.main(),
          "nodes": lambda: __import__("benchmarks.bench_nodes").bench_nodes.main(),
          "soak": lambda args=(): __import__("benchmarks.bench_soak").bench_soak.main(list(args))}


def main(argv: list[str]) -> int:
    if argv[:1] == ["soak"]:
        SUITES["soak"](argv[1:])
        return 0
    names = argv or [n for n in SUITES if n not in LONG]
    for name in names:
        if name not in SUITES:
            print(f"unknown benchmark {name!r}; choose from {', '.join(SUITES)}", file=sys.stderr)
            return 2
        SUITES[name]()
    return 0


sys.exit(main(sys.argv[1:]))
