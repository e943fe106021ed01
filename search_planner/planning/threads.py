"""The one helper thread the DPs share for a large row (the compiled kernels release the GIL)."""

from __future__ import annotations

import functools
import os
from concurrent.futures import ThreadPoolExecutor

THREADED_ROW_WORK = 100_000  # cols x budget from which a row's work runs on two threads


def cpus() -> int:
    """CPUs this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


@functools.cache
def helper_thread() -> ThreadPoolExecutor:
    """The one extra thread large DPs share (the kernels release the GIL)."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="lane-dp")
