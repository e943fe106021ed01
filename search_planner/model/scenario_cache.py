"""A cache of validated scenarios (docs/scaling.md "Start-up"): a scenario file read once before
is not parsed and validated again, so a short command does not import yaml and pydantic.

An entry is the pickled :class:`~search_planner.model.scenario.Scenario` built from a file's text,
under ``$XDG_CACHE_HOME/search_planner/scenarios`` (default ``~/.cache``), named by a SHA-256 of
that text, the name the scenario gets without a ``name`` key, the package version, the Python and
numpy versions, and the size and modification time of every module of ``search_planner.model``
(so an edited package never reads an older build's entries). Only files that refer to no other
file are cached (no ``environment_prior``, no GeoJSON polygon): the text alone then decides the
scenario, and a refused file is never stored, so its refusal message is the same every time.
Entries are written atomically (a temporary file renamed into place, mode 0600); an entry that is
unreadable, not ours or not a scenario is ignored; a cache that cannot be written is skipped.
``SEARCH_PLANNER_SCENARIO_CACHE=0`` turns the cache off.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import pickle
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from search_planner import __version__

SWITCH = "SEARCH_PLANNER_SCENARIO_CACHE"
_MODEL_DIR = Path(__file__).resolve().parent


def cache_dir() -> Path | None:
    """The folder of the entries, None when the cache is off."""
    if os.environ.get(SWITCH) == "0":
        return None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "search_planner" / "scenarios"


def _code_stamp() -> str:
    stamps = []
    for path in sorted(_MODEL_DIR.glob("*.py")):
        stat = path.stat()
        stamps.append(f"{path.name}:{stat.st_size}:{stat.st_mtime_ns}")
    return ";".join(stamps)


def _entry(folder: Path, text: str, default_name: str) -> Path:
    digest = hashlib.sha256()
    for part in (__version__, sys.version, np.__version__, _code_stamp(), default_name, text):
        digest.update(part.encode("utf-8", "surrogatepass") + b"\0")
    return folder / f"{digest.hexdigest()}.pickle"


def _arrays(value: Any) -> Iterator[np.ndarray]:
    """Every numpy array in a scenario, in a fixed order (pickle does not keep the read-only flag)."""
    if isinstance(value, np.ndarray):
        yield value
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            yield from _arrays(getattr(value, f.name))
    elif isinstance(value, (list, tuple)):
        for item in value:
            if not isinstance(item, (str, int, float)):  # (a grid's region names: one per cell)
                yield from _arrays(item)
    elif isinstance(value, dict):
        for item in value.values():
            yield from _arrays(item)


def self_contained(data: Any) -> bool:
    """Whether a parsed scenario document refers to no other file (so its text decides the scenario)."""
    if not isinstance(data, dict) or data.get("environment_prior") is not None:
        return False
    no_go = data.get("no_go")
    polygons = [data.get("area"), *(no_go if isinstance(no_go, list) else [no_go])]
    return not any(isinstance(p, dict) and "geojson" in p for p in polygons)


def cached_scenario(text: str, default_name: str, kind: type) -> Any | None:
    """The scenario (an instance of ``kind``, the ``Scenario`` class) stored for this text and
    default name, None when there is no usable entry."""
    folder = cache_dir()
    if folder is None:
        return None
    try:
        with open(_entry(folder, text, default_name), "rb") as file:
            if os.fstat(file.fileno()).st_uid != os.getuid():
                return None
            scenario, writeable = pickle.load(file)
    except Exception:  # noqa: BLE001 - no entry, or an unreadable one: validate the file instead
        return None
    arrays = list(_arrays(scenario)) if isinstance(scenario, kind) else []
    if not arrays or len(arrays) != len(writeable):
        return None
    for array, flag in zip(arrays, writeable, strict=True):
        if not flag:
            array.setflags(write=False)
    return scenario


def store_scenario(text: str, default_name: str, scenario: Any) -> None:
    """Store a scenario validated from ``text`` (atomically; nothing when the cache cannot be written)."""
    folder = cache_dir()
    if folder is None:
        return
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        target = _entry(folder, text, default_name)
        handle, temporary = tempfile.mkstemp(dir=folder, suffix=".tmp")
        try:
            with os.fdopen(handle, "wb") as file:
                pickle.dump((scenario, [a.flags.writeable for a in _arrays(scenario)]), file,
                            protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(temporary, target)
        except BaseException:
            os.unlink(temporary)
            raise
    except (OSError, pickle.PicklingError):
        return
