"""The kernels compiled ahead of time into an ordinary extension module (built at install by
``compile_kernels``; docs/scaling.md "Start-up"), which loads in milliseconds without numba.

The module is built (``compile_kernels.build_aot``) with ``numba.pycc`` from the same
numba-compilable functions and options as the JIT kernels (kernels.py), one exported function per
kernel called from Python, with fixed argument types (:data:`EXPORTS`). Its file name holds a
digest of everything it was built from (the kernels' source files, this file, kernels.py,
compile_kernels.py, numpy's version, the CPU it was built for), so a module left from other
sources is never found: an edited kernel runs JIT-compiled (or interpreted)
until the module is rebuilt. A call whose arguments do not have the exported types (an array's
dtype, its number of dimensions, contiguity where required) is not given to the module, whose
argument conversion does not check them; it takes the JIT path instead.
"""

from __future__ import annotations

import hashlib
import importlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
KERNEL_MODULES = ("maxplus", "ladder_kernel", "measured_cells", "fleet_kernels")
SOURCES = tuple(HERE / f"{name}.py" for name in (*KERNEL_MODULES, "kernels", "aot_kernels", "compile_kernels"))
DISABLE = "SEARCH_PLANNER_AOT_KERNELS"  # "0": never use the module (benchmarks, the JIT path's tests)
PREFIX = "_aot_kernels_"

# An argument: a scalar type (numba's name) or an array (dtype, dimensions, whether C-contiguous).
# The DP steps' arrays are C-contiguous: typed so, their inner loops vectorise as the JIT's do (typed
# as any layout, the ladder step took 1.5x as long); the measured cells' and the fleet split's
# kernels, which mostly read single numbers, take any layout.
Arg = str | tuple[str, int, bool]
C5, C3, C1, A3, A1 = ("f8", 5, True), ("f8", 3, True), ("f8", 1, True), ("f8", 3, False), ("f8", 1, False)
C6, A2, I1, I2 = ("f8", 6, True), ("f8", 2, False), ("i8", 1, False), ("i8", 2, False)
EXPORTS: dict[tuple[str, str], tuple[str, tuple[Arg, ...]]] = {
    ("maxplus", "lane_step"): ("void", (C5, C5, C1, A3, ("i8", 1, True), "i8", "b1", "b1", "b1", "b1", "f8", "b1",
                                        "b1", "i8")),
    ("maxplus", "best_within"): ("f8", (C1, C1, "i8")),
    ("maxplus", "best_within_each"): ("void", (C1, C1, "i8", C1)),
    ("ladder_kernel", "ladder_step"): ("void", (C6, C6, C1, C3, ("i8", 2, True), "i8", "i8", "i8", "i8", "i8", "i8",
                                                "b1", "b1", "b1", "i8", ("i1", 1, True), ("b1", 2, True), C1,
                                                ("i8", 1, True))),
    ("measured_cells", "choose_batch"): ("Tuple((f8[::1], b1[:, ::1]))", (A3, A1, A3)),
    ("measured_cells", "pooled_counts"): ("UniTuple(f8[:, ::1], 3)", (("i8", 4, False), A3, A1, A3)),
    ("fleet_kernels", "band_bounds"): ("void", (A2, I1, I2, A3, I2, I1, I2, "b1", "i8", "i8", A2)),
    ("fleet_kernels", "split_rows"): ("void", (A3, A2, I2, I2, I2)),
}


def exported_name(module: str, name: str) -> str:
    return f"{module}__{name}"


def signature(ret: str, args: tuple[Arg, ...]) -> str:
    """numba's signature string, e.g. ``void(f8[:, :], i8)`` (arrays of any layout unless C-contiguous)."""
    def one(arg: Arg) -> str:
        if isinstance(arg, str):
            return arg
        dtype, ndim, contiguous = arg
        return f"{dtype}[{', '.join([':'] * (ndim - 1) + ['::1' if contiguous else ':'])}]"
    return f"{ret}({', '.join(one(a) for a in args)})"


def _cpu() -> str:
    """The CPU's identity (its feature flags on Linux): the module is compiled for this CPU."""
    try:
        with open("/proc/cpuinfo") as info:
            return next((line for line in info if line.startswith("flags")), "")
    except OSError:
        return ""


def digest(sources: tuple[Path, ...] = SOURCES) -> str:
    """What the module is built from: the sources' bytes, numpy's version and the CPU."""
    h = hashlib.sha256()
    for path in sources:
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    h.update(np.__version__.encode() + b"\0" + _cpu().encode())
    return h.hexdigest()[:20]


def module_name(sources: tuple[Path, ...] = SOURCES) -> str:
    return PREFIX + digest(sources)


def load(sources: tuple[Path, ...] = SOURCES) -> Any | None:
    """The module built from ``sources`` as they are now, or ``None`` (not built, built from other
    sources, or disabled by ``SEARCH_PLANNER_AOT_KERNELS=0``)."""
    if os.environ.get(DISABLE) == "0":
        return None
    try:
        return importlib.import_module(f"{__package__}.{module_name(sources)}")
    except ImportError:
        return None


def fits(args: tuple[Arg, ...]) -> Callable[[tuple], bool]:
    """A test that a call's arguments have the exported array types (scalars convert)."""
    checks = [(i, np.dtype(a[0]), a[1], a[2]) for i, a in enumerate(args) if not isinstance(a, str)]

    def test(values: tuple) -> bool:
        if len(values) != len(args):
            return False
        for i, dtype, ndim, contiguous in checks:
            v = values[i]
            if not (isinstance(v, np.ndarray) and v.dtype == dtype and v.ndim == ndim and v.flags.aligned
                    and (v.flags.c_contiguous or not contiguous)):
                return False
        return True
    return test
