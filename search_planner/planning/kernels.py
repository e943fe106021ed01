"""How the compiled kernels run: as numba machine code, compiled (or loaded from numba's on-disk
cache) only when a problem needs it, or, for small problems, as the same Python code run by the
interpreter, with numpy in the innermost loops (docs/scaling.md "Start-up").

A kernel is written once, as numba-compilable Python, and decorated with :func:`njit` from here
instead of numba's. Importing numba and loading even cached machine code costs a fresh process
several hundred milliseconds (numba's import pulls in scipy; its first dispatch loads every typing
registry), more than a whole ``paper`` plan takes in the interpreter. So a kernel call runs the
interpreted version while the problem is small (the call's arrays hold at most ``SMALL_ELEMENTS``
numbers) and the interpreted calls of this process have taken less than ``PYTHON_SECONDS`` (about
what loading the machine code costs: the interpreter never wastes more than that), and the compiled
version otherwise; once compiled code is loaded, every call uses it. Both run the same operations
on float64 in the same order (no NaN ever reaches the kernels, so ``fastmath={"nnan"}`` changes
nothing), so they give identical results (test/test_kernels.py).

When the kernels compiled ahead of time at install are present and were built from the current
sources (:mod:`.aot_kernels`), every call of an exported kernel whose arguments have the exported
types runs them instead, small or large, without numba being imported; they are built from the
same functions with the same options and give the same results as the JIT kernels.
"""

from __future__ import annotations

import threading
import time
import types
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from search_planner.planning import aot_kernels

SMALL_ELEMENTS = 20_000
PYTHON_SECONDS = 0.25


class _Runtime:
    """Process-wide: whether machine code is in use, and how long interpreted calls have taken."""

    def __init__(self) -> None:
        self.compiled = False
        self.python_seconds = 0.0
        self.forced: str | None = None  # "python", "compiled" or "jit": tests and benchmarks choose
        self.lock = threading.RLock()
        self._aot: Any = False  # the ahead-of-time module (None: none usable); False: not looked for

    @property
    def aot(self) -> Any | None:
        if self._aot is False:
            self._aot = aot_kernels.load()
        return self._aot


RUNTIME = _Runtime()


class Kernel:
    """A function numba compiles on first need (``njit(**options)``) and the interpreter runs before."""

    def __init__(self, func: Callable, options: dict[str, Any]) -> None:
        self.func = func
        self.options = options
        self.python_version: Callable | None = None  # set to replace the interpreted version (e.g. vectorised)
        self._compiled: Callable | None = None
        self._aot: tuple[Callable, Callable[[tuple], bool]] | None | bool = False
        self.__name__, self.__doc__, self.__wrapped__ = func.__name__, func.__doc__, func

    def _clone(self, version: Callable[[Kernel], Callable]) -> Callable:
        """``func`` with every kernel it calls replaced by ``version(kernel)``."""
        called = (self.func.__globals__.get(name) for name in self.func.__code__.co_names)
        names = {k.__name__: version(k) for k in called if isinstance(k, Kernel) and k is not self}
        clone = types.FunctionType(self.func.__code__, {**self.func.__globals__, **names}, self.func.__name__,
                                   self.func.__defaults__, self.func.__closure__)
        clone.__qualname__, clone.__module__ = self.func.__qualname__, self.func.__module__
        return clone

    @property
    def python(self) -> Callable:
        if self.python_version is None:
            self.python_version = self._clone(lambda k: k.python)
        return self.python_version

    @property
    def compiled(self) -> Callable:
        if self._compiled is None:
            with RUNTIME.lock:
                if self._compiled is None:
                    from numba import njit  # here, not at import: numba's import alone takes ~0.2 s

                    self._compiled = njit(**self.options)(self._clone(lambda k: k.compiled))
        return self._compiled

    @property
    def aot(self) -> tuple[Callable, Callable[[tuple], bool]] | None:
        """The ahead-of-time compiled function and the test of its argument types, if there is one."""
        if self._aot is False:
            module, name = self.func.__module__.rpartition(".")[2], self.__name__
            export = aot_kernels.EXPORTS.get((module, name))
            function = getattr(RUNTIME.aot, aot_kernels.exported_name(module, name), None) if export else None
            self._aot = (function, aot_kernels.fits(export[1])) if function is not None else None
        return self._aot

    def __call__(self, *args: Any) -> Any:
        aot = None if RUNTIME.forced in ("python", "jit") else self.aot
        if aot is not None and aot[1](args):
            return aot[0](*args)
        if self._use_compiled(args):
            RUNTIME.compiled = True
            return self.compiled(*args)
        start = time.perf_counter()
        try:
            return self.python(*args)
        finally:
            RUNTIME.python_seconds += time.perf_counter() - start

    @staticmethod
    def _use_compiled(args: tuple) -> bool:
        if RUNTIME.forced:
            return RUNTIME.forced != "python"
        if RUNTIME.compiled or RUNTIME.python_seconds > PYTHON_SECONDS:
            return True
        return sum(a.size for a in args if isinstance(a, np.ndarray)) > SMALL_ELEMENTS


def njit(**options: Any) -> Callable[[Callable], Kernel]:
    """Drop-in for ``numba.njit(**options)`` as a decorator: the function becomes a :class:`Kernel`."""
    return lambda func: Kernel(func, options)


@contextmanager
def forced(how: str) -> Iterator[None]:
    """Run every kernel call in the block ``"python"``, ``"compiled"`` (ahead of time where it can,
    else JIT) or ``"jit"`` (numba's JIT, never the ahead-of-time module) (tests, benchmarks,
    ``planner.load_kernels``)."""
    if how not in ("python", "compiled", "jit"):
        raise ValueError(f"how = {how!r}: must be python, compiled or jit")
    before, RUNTIME.forced = RUNTIME.forced, how
    try:
        yield
    finally:
        RUNTIME.forced = before
