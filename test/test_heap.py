"""planning/heap.py: inside ``freed_memory_kept`` memory freed by large arrays is reused instead of
being returned to the system and faulted in again (counted as minor page faults), and it is
returned on leaving; in a fresh process, so that no earlier malloc setting of this one applies."""

import subprocess
import sys

import pytest

from search_planner.planning import heap

CODE = """
import os, resource, numpy as np
from search_planner.planning.heap import freed_memory_kept

def resident():
    return int(open("/proc/self/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

def faults(kept):
    with freed_memory_kept(large=kept):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        for _ in range(10):  # 24 arrays of 2 MiB a round, written and freed, as a DP's rows
            arrays = [np.ones(1 << 18) for _ in range(24)]
            del arrays
        faulted, inside = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before, resident()
    return faulted, inside, resident()

np.ones(2 << 20)  # glibc adapts its thresholds to a first large free, as in a planner's process
print(*faults(False), *faults(True))
"""


@pytest.mark.skipif(heap._glibc() is None, reason="the C library is not glibc")
def test_freed_memory_is_reused_inside_and_returned_after():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, check=True, timeout=120)
    default, _, _, kept, inside, after = map(int, out.stdout.split())
    pages = 10 * 24 * (2 << 20) // 4096  # every page of every round faulted in again
    assert default > pages // 2  # most of them
    assert kept < pages // 10  # only the first round's pages
    assert inside - after > 32 << 20  # the 48 MiB kept inside are returned on leaving
