"""What every subcommand shares: the usage error, the JSON-or-text output, the common arguments."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from search_planner.io.writable import check_writable

SCENARIO_HELP = "a scenario YAML file or a packaged scenario's name (e.g. 'paper')"


class UsageError(ValueError):
    """A command-line value that is out of range; reported like a scenario error (exit 2)."""


def output_folder(path: str | None, flag: str) -> Path | None:
    """``path`` as a folder results can be written to (created if missing), checked *before* the
    work that fills it, so a typo costs no run; a :class:`UsageError` naming ``flag`` otherwise."""
    if path is None:
        return None
    folder = Path(path)
    try:
        check_writable(folder)
    except OSError as exc:
        raise UsageError(f"{flag} {path}: cannot write there ({exc.strerror or exc})") from None
    return folder


def check_study_counts(args: argparse.Namespace) -> None:
    """``--trials``, ``--jobs`` and ``--seed`` of a Monte Carlo study (evaluate, sweep, robustness)."""
    at_least(args.trials, 2, "--trials", TWO_TRIALS)
    at_most(args.trials, MAX_TRIALS, "--trials")
    at_least(args.jobs, 1, "--jobs")
    at_least(args.seed, 0, "--seed")


def emit(args: argparse.Namespace, payload: dict[str, Any], text: Callable[[], str]) -> None:
    """Exactly one JSON object on stdout with ``--json``, else the readable text."""
    if args.json:
        sys.stdout.write(json.dumps(payload, allow_nan=False) + "\n")  # dumps: C encoder (dump's is Python)
    else:
        print(text())


def add_command(sub: argparse._SubParsersAction, name: str, help_: str,
                func: Callable[[argparse.Namespace], None], scenario: bool = True) -> argparse.ArgumentParser:
    """A subcommand with ``--json`` (and the positional SCENARIO unless ``scenario`` is false)."""
    p = sub.add_parser(name, help=help_, description=help_)
    if scenario:
        p.add_argument("scenario", metavar="SCENARIO", help=SCENARIO_HELP)
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    p.set_defaults(func=func)
    return p


TWO_TRIALS = "a 95 % interval needs at least two trials"


MAX_TRIALS = 10_000_000  # 64 bytes a trial and method are kept: 10^7 trials are a few GB
MAX_LAYOUTS = 100_000


def at_most(value: int, maximum: int, flag: str) -> int:
    """``value`` if ``value <= maximum``, else a :class:`UsageError` naming the flag."""
    if value > maximum:
        raise UsageError(f"{flag} = {value}: must be <= {maximum:,}")
    return value


def at_least(value: int, minimum: int, flag: str, why: str = "") -> int:
    """``value`` if ``value >= minimum``, else a :class:`UsageError` naming the flag (and ``why``)."""
    if value < minimum:
        raise UsageError(f"{flag} = {value}: must be >= {minimum}" + (f" ({why})" if why else ""))
    return value
