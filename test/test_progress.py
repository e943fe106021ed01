"""The progress bar: drawn on a terminal, silent otherwise (and never with --json)."""

import io
import subprocess
import sys

from search_planner.evaluation.progress import ProgressBar


class FakeTty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_bar_on_a_terminal():
    stream = FakeTty()
    assert ProgressBar.wanted(stream)
    bar = ProgressBar("evaluate", stream)
    bar(250, 1000)
    bar(1000, 1000)
    text = stream.getvalue()
    assert "25%" in text and "250/1000" in text and "100%" in text and text.endswith("\n")
    quarter = next(line for line in text.split("\r") if "250/1000" in line)
    filled = quarter[quarter.index("[") + 1:quarter.index("]")]
    assert filled.count("#") == len(filled) // 4  # tqdm's bar drawn to the fraction done


def test_no_bar_when_not_a_terminal():
    assert not ProgressBar.wanted(io.StringIO())
    run = subprocess.run([sys.executable, "-m", "search_planner", "evaluate", "small", "--mode", "combined",
                          "--trials", "400"], capture_output=True, text=True)  # stderr is a pipe, not a TTY
    assert run.returncode == 0 and run.stderr == ""


def test_bar_on_a_real_terminal_but_never_with_json():
    import shutil

    import pytest

    if shutil.which("script") is None:
        pytest.skip("util-linux 'script' (a pseudo-terminal) is not installed")
    command = f"{sys.executable} -m search_planner evaluate small --mode combined --trials 400"
    shown = subprocess.run(["script", "-qfec", command, "/dev/null"], capture_output=True, text=True)
    assert "evaluate combined [" in shown.stdout and "100% 400/400" in shown.stdout
    silent = subprocess.run(["script", "-qfec", command + " --json", "/dev/null"], capture_output=True, text=True)
    assert "evaluate combined [" not in silent.stdout and silent.stdout.lstrip().startswith("{")
