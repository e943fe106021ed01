"""Compile every kernel a planner node loads into numba's on-disk cache, ahead of the first run
(``make`` runs it once after installing; docs/scaling.md "Start-up"). Without it the first node to
start compiles them while it configures, which takes a minute or two on this machine's two cores.

``python -m search_planner.planning.compile_kernels``
"""

from __future__ import annotations

import time

from search_planner.planning.planner import load_kernels


def main() -> int:
    started = time.monotonic()
    for area in (False, True):
        load_kernels(characterization=True, area=area, fleet=area)
    print(f"compiled kernels cached in {time.monotonic() - started:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
