"""Targets (issue 21): start-up and whole-process speed, side by side with 4bc3659 in the same run.

Whole processes (``python -m search_planner ...``, a fresh interpreter each, median of ``RUNS``,
the two trees alternating so both see the same load): ``plan paper`` and ``inspect paper`` within
1.5x of 4bc3659; ``plan`` at 100x100 / budget 2,000 at least 5x faster than 4bc3659; at 200x200 /
4,000 at most 3 s and 300 MiB peak, with CPU and wall time (its two DP threads pay off when wall <=
0.7 x CPU), and the same plan confined to one CPU, where the DPs run without their helper thread
(``planning/threads.py``): the thread pays off when it shortens the wall time. And a planner node's
first plan after start (trigger to path) at most 0.3 s on ``paper``. The current tree's runs share
one fresh cache of validated scenarios (``model/scenario_cache.py``; the warm-up run fills it, as
any earlier run of the same file would); the small commands are also timed with the cache off
(a file's first run: a packaged file's entry built at install time is still used) and with the
cache off on a copy of ``paper.yaml`` under another name (a user's own file's first run, which
validates it). The large plans are also run with the kernels compiled ahead of time turned off
(``SEARCH_PLANNER_AOT_KERNELS=0``: numba's JIT loaded from its cache, as before them).
``python -m benchmarks startup``.
"""

from __future__ import annotations

import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .baseline import COMMIT, ROOT, _env, run_python, tree
from .timing import table

RUNS = 7
SCENARIOS = ROOT / "search_planner" / "scenarios"
CACHE = tempfile.mkdtemp(prefix="bench-startup-cache-")  # this run's cache of validated scenarios
OWN_FILE = Path(CACHE) / "my_survey.yaml"  # a copy of paper.yaml: no packaged entry has its name


def _measured(argv: list[str], baseline: bool, cache: bool = True, one_cpu: bool = False, aot: bool = True) -> dict:
    """Wall and CPU seconds, peak RSS (MiB, the child's own rusage from ``os.wait4``) and the JSON
    output of one ``python -m search_planner ARGV`` run from one tree (``cache``: the current tree's
    scenario cache on; ``one_cpu``: the process confined to one CPU, so no DP runs threaded; ``aot``:
    the kernels compiled ahead of time used where built)."""
    source = tree(baseline)
    env = _env(source)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # bytecode cached, as in an installed package
    env.update(XDG_CACHE_HOME=CACHE, SEARCH_PLANNER_SCENARIO_CACHE="1" if cache else "0",
               SEARCH_PLANNER_AOT_KERNELS="1" if aot else "0")
    cpu = min(os.sched_getaffinity(0))
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "search_planner", *argv], cwd=source, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            preexec_fn=(lambda: os.sched_setaffinity(0, {cpu})) if one_cpu else None)
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed on {'baseline' if baseline else 'current'}")
    return {"wall": wall, "cpu": usage.ru_utime + usage.ru_stime, "rss": usage.ru_maxrss / 1024,
            "out": json.loads(out)}


def side_by_side(argv: list[str], runs: int = RUNS, cache: bool = True) -> tuple[list[dict], list[dict]]:
    """``runs`` whole processes of each tree, alternating (one warm-up each first: numba's cache)."""
    _measured(argv, True), _measured(argv, False, cache)
    old, new = [], []
    for _ in range(runs):
        old.append(_measured(argv, True))
        new.append(_measured(argv, False, cache))
    return old, new


def median(rows: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in rows)


def first_plan_after_start(runs: int = 5) -> tuple[list[float], list[float]]:
    """The first plan of a freshly started ``search_planner`` process (paper): seconds from the
    ``search/plan`` call to the response with the path published, and the planning time the node
    reports in it; one process per run, called 1 s after the service is discovered (so that DDS
    discovery of the reply is not what is timed)."""
    import rclpy
    from nav_msgs.msg import Path as PathMsg
    from std_srvs.srv import Trigger

    from search_planner.nodes.common import LATCHED_QOS

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(ROOT / "config" / "fastdds_fast_discovery.xml"))
    rclpy.init()
    node = rclpy.create_node("bench_startup")
    paths: list = []
    node.create_subscription(PathMsg, "search/path", paths.append, LATCHED_QOS)
    client = node.create_client(Trigger, "search/plan")
    round_trips, planning = [], []
    try:
        for _ in range(runs):
            paths.clear()
            proc = subprocess.Popen([str(Path(sys.executable).parent / "search_planner"), "--ros-args", "-p",
                                     "scenario:=paper"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            try:
                if not client.wait_for_service(timeout_sec=60):
                    raise RuntimeError("search/plan did not come up")
                settle = time.monotonic() + 1.0
                while time.monotonic() < settle:
                    rclpy.spin_once(node, timeout_sec=0.05)
                start = time.perf_counter()
                future = client.call_async(Trigger.Request())
                while not (future.done() and paths):
                    rclpy.spin_once(node, timeout_sec=0.001)
                round_trips.append(time.perf_counter() - start)
                answer = future.result()
                assert answer.success, answer.message
                planning.append(float(re.search(r", ([0-9.]+) ms,", answer.message).group(1)) / 1e3)
            finally:
                proc.send_signal(2)
                proc.wait(timeout=20)
            while client.service_is_ready():  # the next process must be the one that answers
                rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return round_trips, planning


def main() -> None:
    package = run_python("pass")["package"]
    assert Path(package).is_relative_to(tree(True)), package  # the baseline really is 4bc3659's package
    rows = []
    small = [(["plan", "paper", "--vehicle", "search", "--method", "proposed", "--json"], "plan paper (search)", 1.5),
             (["inspect", "paper", "--json"], "inspect paper", 1.5)]
    OWN_FILE.write_text((SCENARIOS / "paper.yaml").read_text())
    own = [([argv[0], str(OWN_FILE), *argv[2:]], f"{name.replace('paper', 'own copy of paper')}, first read "
            "(validated)", limit) for argv, name, limit in small]
    cases = [(case, True) for case in small] + [(case, False) for case in small + own]
    for (argv, name, limit), cache in cases:
        name = name if cache or "first read" in name else f"{name}, scenario cache off"
        old, new = side_by_side(argv, cache=cache)
        ratio = median(new, "wall") / median(old, "wall")
        cpu = median(new, "cpu") / median(old, "cpu")
        rows.append([name, f"{median(new, 'wall'):.3f} s", f"{median(old, 'wall'):.3f} s", f"{ratio:.2f}x",
                     f"<= {limit}x", "yes" if ratio <= limit else "NO",
                     f"cpu {median(new, 'cpu'):.3f} / {median(old, 'cpu'):.3f} s = {cpu:.2f}x; "
                     f"wall {min(r['wall'] for r in new):.3f}-{max(r['wall'] for r in new):.3f} s"])
    p100 = ["plan", str(SCENARIOS / "paper100.yaml"), "--json"]
    old, new = side_by_side(p100, runs=3)
    jit = [_measured(p100, False, aot=False) for _ in range(3)]
    same = all(abs(n["out"]["objective"] - old[0]["out"]["objective"]) < 1e-9 for n in new)
    same_jit = all(r["out"]["objective"] == new[0]["out"]["objective"] for r in jit + new)
    speedup = median(old, "wall") / median(new, "wall")
    rows.append(["plan paper100 (budget 2000)", f"{median(new, 'wall'):.3f} s", f"{median(old, 'wall'):.3f} s",
                 f"{speedup:.2f}x faster", ">= 5x faster", "yes" if speedup >= 5 else "NO",
                 f"cpu {median(new, 'cpu'):.3f} / {median(old, 'cpu'):.3f} s = "
                 f"{median(old, 'cpu') / median(new, 'cpu'):.2f}x faster; same objective: {same}"])
    rows.append(["  the same, JIT kernels (no AOT module)", f"{median(jit, 'wall'):.3f} s", "",
                 f"{median(old, 'wall') / median(jit, 'wall'):.2f}x faster", "", "",
                 f"cpu {median(jit, 'cpu'):.3f} s; same plan as with the module: {same_jit}"])
    p200 = ["plan", str(SCENARIOS / "paper200.yaml"), "--json"]
    big, single, big_jit = [], [], []
    for _ in range(3):  # alternating: two CPUs (threaded DPs), one CPU (no helper thread), JIT kernels
        big.append(_measured(p200, False))
        single.append(_measured(p200, False, one_cpu=True))
        big_jit.append(_measured(p200, False, aot=False))
    same = all(r["out"]["objective"] == big[0]["out"]["objective"] for r in big + single + big_jit)
    wall, cpu, rss = median(big, "wall"), median(big, "cpu"), max(r["rss"] for r in big)
    rows.append(["plan paper200 (budget 4000)", f"{wall:.3f} s", "", "", "<= 3 s", "yes" if wall <= 3 else "NO",
                 f"cpu {cpu:.3f} s, wall/cpu {wall / cpu:.2f} (<= 0.7: {'yes' if wall <= 0.7 * cpu else 'NO'})"])
    rows.append(["  peak RSS", f"{rss:.0f} MiB", "", "", "<= 300 MiB", "yes" if rss <= 300 else "NO", ""])
    rows.append(["  on one CPU (no helper thread)", f"{median(single, 'wall'):.3f} s", "",
                 f"{median(single, 'wall') / wall:.2f}x the 2-CPU wall", "", "",
                 f"cpu {median(single, 'cpu'):.3f} s; same objective on 1 and 2 CPUs, AOT and JIT: {same}"])
    rows.append(["  JIT kernels (no AOT module)", f"{median(big_jit, 'wall'):.3f} s", "", "", "", "",
                 f"cpu {median(big_jit, 'cpu'):.3f} s, peak {max(r['rss'] for r in big_jit):.0f} MiB"])
    try:
        firsts, planning = first_plan_after_start()
        rows.append(["search_planner node: first plan after start (paper)", f"{statistics.median(firsts):.3f} s",
                     "", "", "<= 0.3 s", "yes" if max(firsts) <= 0.3 else "NO",
                     f"max {max(firsts):.3f} s of {len(firsts)}; planning {statistics.median(planning) * 1e3:.1f} ms"])
    except ImportError:
        rows.append(["search_planner node: first plan after start", "rclpy missing", "", "", "", "", ""])
    print(table(f"benchmark: start-up and whole processes vs {COMMIT} (median of {RUNS}; 3 for the large plans)",
                ["case", "current", COMMIT, "ratio", "target", "met", "notes"], rows))


if __name__ == "__main__":
    main()
