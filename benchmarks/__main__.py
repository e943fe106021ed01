"""Run every benchmark and print its table."""

from __future__ import annotations

import sys

from . import bench_evaluate, bench_inspect, bench_planners, bench_survey

SUITES = {"inspect": bench_inspect.main, "planners": bench_planners.main,
          "evaluate": bench_evaluate.main,
          "survey": bench_survey.main, "scaling": bench_survey.scaling,
          "nodes": lambda: __import__("benchmarks.bench_nodes").bench_nodes.main()}


def main(argv: list[str]) -> int:
    names = argv or list(SUITES)
    for name in names:
        if name not in SUITES:
            print(f"unknown benchmark {name!r}; choose from {', '.join(SUITES)}", file=sys.stderr)
            return 2
        SUITES[name]()
    return 0


sys.exit(main(sys.argv[1:]))
