"""Large DPs keep the memory they free (docs/scaling.md "Start-up", whole processes).

A large lane DP allocates a few state arrays of megabytes for every row and frees most of them
soon after. With glibc's default malloc settings the freed memory goes back to the system at
once (the top of the heap is trimmed), and the next row's arrays fault it in again page by page:
at 200x200 / 4,000 about 350,000 page faults, over 0.8 s of system time. Inside
:func:`freed_memory_kept` arrays of up to ``MMAP_THRESHOLD`` bytes come from the heap and freed
memory stays in the process until ``TRIM_THRESHOLD`` bytes are free; on leaving it, the free
memory is returned to the system (``malloc_trim``), so the peak resident memory is unchanged and
no memory is held after the DP. Nothing changes where the C library is not glibc.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)
MMAP_THRESHOLD = 32 << 20  # the largest glibc accepts (and the most its own adaptive threshold reaches)
TRIM_THRESHOLD = 1 << 30
TRIM_AFTER = 2 * MMAP_THRESHOLD  # what glibc's adaptive setting reaches with such arrays


@functools.cache
def _glibc() -> Any | None:
    """The process's C library when it is glibc (with ``mallopt`` and ``malloc_trim``), else None."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    try:
        libc = ctypes.CDLL(None)
        gnu = libc.gnu_get_libc_version  # glibc only (musl has no such function)
        gnu.restype = ctypes.c_char_p
        gnu()
        return libc if libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1 else None
    except (OSError, AttributeError):
        return None


@contextmanager
def freed_memory_kept(large: bool = True) -> Iterator[None]:
    """Inside, freed memory is kept for the next allocation (``large=False``: a no-op, for small
    problems, which do not load ``ctypes``)."""
    libc = _glibc() if large else None
    if libc is None:
        yield
        return
    libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)
    libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD)
    try:
        yield
    finally:
        libc.mallopt(M_TRIM_THRESHOLD, TRIM_AFTER)
        libc.malloc_trim(0)
