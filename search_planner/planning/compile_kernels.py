"""Compile the kernels ahead of time into an extension module (:mod:`.aot_kernels`), and every kernel
a planner node loads into numba's on-disk cache, ahead of the first run (``make`` runs it once after
installing; docs/scaling.md "Start-up"). With the module, a process plans without importing numba;
without it (no C compiler, or kernel sources edited since) the kernels run JIT-compiled, and without
the cache the first node to start compiles them while it configures, which takes a minute or two
on this machine's two cores. It also validates the packaged scenarios into the package
(:func:`~search_planner.model.packaged_cache.build_packaged`), so that their first read does not
import yaml and pydantic.

``python -m search_planner.planning.compile_kernels [--no-aot] [--no-jit-cache] [--no-scenarios]``
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

from search_planner.planning import aot_kernels
from search_planner.planning.kernels import Kernel
from search_planner.planning.planner import load_kernels


def build_aot(out_dir: Path = aot_kernels.HERE) -> Path:
    """Compile every exported kernel (:data:`.aot_kernels.EXPORTS`) into
    ``out_dir``/``_aot_kernels_<digest>``, removing modules built from other sources; needs numba
    (``numba.pycc``) and a C compiler."""
    import warnings

    import numba
    import numba.pycc.compiler as pycc_compiler
    from numba.core.cpu import FastMathOptions

    warnings.filterwarnings("ignore", module="numba")  # pycc's deprecation notice
    from numba.pycc import CC

    options: dict[Callable, dict] = {}
    dispatchers: dict[Kernel, Callable] = {}

    def jitted(kernel: Kernel) -> Callable:  # a callee: numba's njit, not from numba's disk cache
        if kernel not in dispatchers:
            opts = {k: v for k, v in kernel.options.items() if k != "cache"}
            dispatchers[kernel] = numba.njit(**opts)(kernel._clone(jitted))
        return dispatchers[kernel]

    name = aot_kernels.module_name()
    cc = CC(name, source_module=aot_kernels.__name__)
    cc.output_dir = str(out_dir)
    cc.target_cpu = "host"
    for (module, kernel_name), (ret, args) in aot_kernels.EXPORTS.items():
        kernel = getattr(importlib.import_module(f"{aot_kernels.__package__}.{module}"), kernel_name)
        func = kernel._clone(jitted)
        options[func] = kernel.options
        cc.export(aot_kernels.exported_name(module, kernel_name), aot_kernels.signature(ret, args))(func)

    compile_extra = pycc_compiler.compile_extra

    def with_kernel_options(typingctx, targetctx, func, args, return_type, flags, locals, library):
        """pycc compiles its exports with default flags: give each the kernel's own (as the JIT)."""
        flags.release_gil = bool(options[func].get("nogil", False))
        flags.fastmath = FastMathOptions(options[func].get("fastmath", False))
        return compile_extra(typingctx, targetctx, func, args, return_type, flags, locals=locals, library=library)

    pycc_compiler.compile_extra = with_kernel_options
    try:
        cc.compile()
    finally:
        pycc_compiler.compile_extra = compile_extra
    built = next(out_dir.glob(name + ".*"))
    for old in out_dir.glob(aot_kernels.PREFIX + "*"):
        if not old.name.startswith(name + "."):
            old.unlink()
    sys.modules.pop(f"{aot_kernels.__package__}.{name}", None)
    return built


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-aot", action="store_true", help="do not build the ahead-of-time module")
    parser.add_argument("--no-jit-cache", action="store_true", help="do not fill numba's cache")
    parser.add_argument("--no-scenarios", action="store_true", help="do not validate the packaged scenarios")
    args = parser.parse_args(argv)
    if not args.no_scenarios:
        from search_planner.model.packaged_cache import build_packaged
        from search_planner.model.scenario_cache import PACKAGED

        started = time.monotonic()
        try:
            built = build_packaged()
        except Exception as error:  # noqa: BLE001 - without the entries, a first read validates, as before
            print(f"packaged scenarios not validated ({type(error).__name__}: {error}); their first read will "
                  "validate them", file=sys.stderr)
        else:
            print(f"{len(built)} packaged scenarios validated in {time.monotonic() - started:.1f} s into "
                  f"{PACKAGED}: {', '.join(built)}")
    if not args.no_jit_cache:
        started = time.monotonic()
        os.environ[aot_kernels.DISABLE] = "0"  # numba's JIT, even where a module is already built
        for area in (False, True):
            load_kernels(characterization=True, area=area, fleet=area)
        print(f"compiled kernels cached in {time.monotonic() - started:.1f} s")
    if not args.no_aot:
        started = time.monotonic()
        try:
            built = build_aot()
        except Exception as error:  # noqa: BLE001 - any failure leaves the JIT path, which still works
            print(f"ahead-of-time kernels not built ({type(error).__name__}: {error}); the kernels will run "
                  "JIT-compiled", file=sys.stderr)
        else:
            print(f"ahead-of-time kernels built in {time.monotonic() - started:.1f} s: {built}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
