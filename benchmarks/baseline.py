"""Run the code of a baseline commit side by side with the current tree, on the same venv.

Speed targets are ratios against commit ``4bc3659`` measured in the same benchmark run (so both
sides see the same machine load). :func:`worktree` makes, once, a detached git worktree of that
commit in the gitignored ``.bench/`` folder; :func:`run_python` and :func:`time_cli` run code in a
fresh interpreter with ``PYTHONPATH`` set to either tree, so ``import search_planner`` imports that
tree's package (a ``PYTHONPATH`` entry comes before the venv's editable install). Both sides run
in subprocesses, so neither gets a warm cache the other lacks.

    from benchmarks.baseline import run_python
    old = run_python("from search_planner.scenario import load_scenario\\n"
                     "result['cells'] = load_scenario('paper').n_cells")
    new = run_python("...", baseline=False)
    old["seconds"], old["peak_rss_mib"], old["cells"]

The baseline's module layout is its own (flat ``search_planner.planning``, ``search_planner.evaluation``
... at 4bc3659), so a snippet is written for the tree it runs in.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

COMMIT = "4bc3659"
ROOT = Path(__file__).resolve().parents[1]
BENCH_DIR = ROOT / ".bench"

_RUNNER = r"""
import json, sys, time
result = {}
exec(compile(sys.argv[1], "<setup>", "exec"))
_start = time.perf_counter()
exec(compile(sys.argv[2], "<snippet>", "exec"))
result["seconds"] = time.perf_counter() - _start
# VmHWM: this process image's own peak. ru_maxrss would also count the parent's resident set
# inherited through fork + exec (the benchmark process itself, hundreds of MiB).
result["peak_rss_mib"] = next(int(line.split()[1]) for line in open("/proc/self/status")
                              if line.startswith("VmHWM:")) / 1024
import search_planner
result["package"] = search_planner.__file__
sys.stdout.write("\n@@RESULT@@" + json.dumps(result))
"""


def _git(*args: str, cwd: Path = ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


def worktree(commit: str = COMMIT) -> Path:
    """The directory of a detached git worktree of ``commit`` (made on first use, then reused)."""
    target = BENCH_DIR / f"baseline-{commit}"
    wanted = _git("rev-parse", f"{commit}^{{commit}}")
    if (target / ".git").exists():
        try:
            if _git("rev-parse", "HEAD", cwd=target) == wanted:
                return target
        except subprocess.CalledProcessError:
            pass
    if target.exists():
        shutil.rmtree(target)
    _git("worktree", "prune")
    BENCH_DIR.mkdir(exist_ok=True)
    _git("worktree", "add", "--detach", "--force", str(target), wanted)
    return target


def tree(baseline: bool, commit: str = COMMIT) -> Path:
    """The source tree to run: the baseline worktree or this checkout."""
    return worktree(commit) if baseline else ROOT


def _env(source: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(source), *filter(None, [env.get("PYTHONPATH")])])
    env.pop("PYTHONSTARTUP", None)
    return env


def run_python(snippet: str, *, baseline: bool = True, setup: str = "", commit: str = COMMIT,
               timeout: float | None = None) -> dict:
    """Run ``setup`` (untimed) then ``snippet`` (timed) in a fresh interpreter on one tree.

    Both may fill the dict ``result`` with JSON-serialisable values; it comes back with
    ``seconds`` (wall time of ``snippet``), ``peak_rss_mib`` (the process's peak resident memory)
    and ``package`` (the imported ``search_planner/__init__.py``, checked to be the chosen tree's).
    """
    source = tree(baseline, commit)
    proc = subprocess.run([sys.executable, "-c", _RUNNER, setup, snippet], cwd=source, env=_env(source),
                          capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0 or "@@RESULT@@" not in proc.stdout:
        raise RuntimeError(f"{'baseline ' + commit if baseline else 'current tree'} snippet failed "
                           f"(exit {proc.returncode}):\n{proc.stderr[-4000:]}")
    result = json.loads(proc.stdout.rsplit("@@RESULT@@", 1)[1])
    if not Path(result["package"]).resolve().is_relative_to(source.resolve()):
        raise RuntimeError(f"imported {result['package']}, not the package of {source}")
    return result


def time_cli(argv: list[str], *, baseline: bool = True, commit: str = COMMIT,
             timeout: float | None = None) -> tuple[float, str]:
    """Wall seconds and stdout of ``python -m search_planner ARGV`` run from one tree."""
    source = tree(baseline, commit)
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "search_planner", *argv], cwd=source, env=_env(source),
                          capture_output=True, text=True, timeout=timeout)
    seconds = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"search-planner {' '.join(argv)} failed on "
                           f"{'baseline ' + commit if baseline else 'current tree'} "
                           f"(exit {proc.returncode}): {proc.stderr[-2000:]}")
    return seconds, proc.stdout


def main() -> None:
    """Self-check: both trees import their own package and load the same paper scenario."""
    old = run_python("from search_planner.scenario import load_scenario\n"
                     "result['cells'] = load_scenario('paper').n_cells")
    new = run_python("from search_planner.model.scenario import load_scenario\n"
                     "result['cells'] = load_scenario('paper').n_cells", baseline=False)
    for name, r in (("baseline " + COMMIT, old), ("current", new)):
        print(f"{name:16s} {r['package']}  cells={r['cells']}  {r['seconds'] * 1e3:.1f} ms  "
              f"{r['peak_rss_mib']:.0f} MiB")


if __name__ == "__main__":
    main()
