"""Compile the kernels ahead of time into an extension module (:mod:`.aot_kernels`), and every kernel
a planner node loads into numba's on-disk cache, ahead of the first run (``make`` runs it once after
installing; docs/scaling.md "Start-up"). With the module, a process plans without importing numba;
without it (no C compiler, or kernel sources edited since) the kernels run JIT-compiled, and without
the cache the first node to start compiles them while it configures, which takes a minute or two
on this machine's two cores.

``python -m search_planner.planning.compile_kernels [--no-aot] [--no-jit-cache]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from search_planner.planning import aot_kernels
from search_planner.planning.planner import load_kernels


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-aot", action="store_true", help="do not build the ahead-of-time module")
    parser.add_argument("--no-jit-cache", action="store_true", help="do not fill numba's cache")
    args = parser.parse_args(argv)
    if not args.no_jit_cache:
        started = time.monotonic()
        os.environ[aot_kernels.DISABLE] = "0"  # numba's JIT, even where a module is already built
        for area in (False, True):
            load_kernels(characterization=True, area=area)
        print(f"compiled kernels cached in {time.monotonic() - started:.1f} s")
    if not args.no_aot:
        started = time.monotonic()
        try:
            built = aot_kernels.build()
        except Exception as error:  # noqa: BLE001 - any failure leaves the JIT path, which still works
            print(f"ahead-of-time kernels not built ({type(error).__name__}: {error}); the kernels will run "
                  "JIT-compiled", file=sys.stderr)
        else:
            print(f"ahead-of-time kernels built in {time.monotonic() - started:.1f} s: {built}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
