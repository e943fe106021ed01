"""A cache of validated scenarios (docs/scaling.md "Start-up"): a scenario file read once before
is not parsed and validated again, so a short command does not import yaml and pydantic.

An entry is the pickled :class:`~search_planner.model.scenario.Scenario` built from a file's text,
under ``$XDG_CACHE_HOME/search_planner/scenarios`` (default ``~/.cache``), named by a SHA-256 of
that text, the name the scenario gets without a ``name`` key, the package version, the Python and
numpy versions, and the size and modification time of every module of ``search_planner.model``
(so an edited package never reads an older build's entries). A scenario that refers to other files
(an ``environment_prior``, a GeoJSON polygon) is cached with what it found there
(:mod:`.scenario_references`: each file's SHA-256, where it was found, a raster's sidecars, a
stamp of the installed rasterio and pyproj), and its entry is used only while all of that still holds. A
refused file is never stored, so its refusal message is the same every time.
Entries are written atomically (a temporary file renamed into place, mode 0600); an entry that is
unreadable, not ours or not a scenario is ignored; a cache that cannot be written is skipped.
``SEARCH_PLANNER_SCENARIO_CACHE=0`` turns the cache off.

The packaged scenarios are also validated at install time
(:mod:`.packaged_cache`, run by ``compile_kernels``) into entries of the same names inside the
package (``scenarios/_validated``), so that their first read validates nothing either; a load
looks there after the user's cache, cache on or off. They are never stale for the same reason as
the user's entries (an edited file, or a package edited since, has another name), and are read
only when owned by the user or by the package's owner. ``SEARCH_PLANNER_PACKAGED_SCENARIOS=0``
turns them off.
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
from search_planner.model.scenario_references import References

SWITCH = "SEARCH_PLANNER_SCENARIO_CACHE"
PACKAGED_SWITCH = "SEARCH_PLANNER_PACKAGED_SCENARIOS"
_MODEL_DIR = Path(__file__).resolve().parent
PACKAGED = _MODEL_DIR.parent / "scenarios" / "_validated"  # the packaged scenarios' entries (packaged_cache.py)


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


def _entry_name(text: str, default_name: str) -> str:
    digest = hashlib.sha256()
    for part in (__version__, sys.version, np.__version__, _code_stamp(), default_name, text):
        digest.update(part.encode("utf-8", "surrogatepass") + b"\0")
    return f"{digest.hexdigest()}.pickle"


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


def _folders() -> list[tuple[Path, set[int]]]:
    """The folders of entries to read, first to last, each with the owners its entries may have."""
    user = cache_dir()
    folders = [] if user is None else [(user, {os.getuid()})]
    if os.environ.get(PACKAGED_SWITCH) != "0" and PACKAGED.is_dir():
        folders.append((PACKAGED, {os.getuid(), _MODEL_DIR.stat().st_uid}))
    return folders


def cached_scenario(text: str, default_name: str, base_dir: Path, kind: type) -> Any | None:
    """The scenario (an instance of ``kind``, the ``Scenario`` class) stored for this text and
    default name, read from ``base_dir``, in the user's cache or among the packaged entries; None
    when there is no usable entry."""
    folders = _folders()
    name = _entry_name(text, default_name) if folders else ""
    for folder, owners in folders:
        scenario = _read(folder / name, kind, owners, base_dir)
        if scenario is not None:
            return scenario
    return None


def _read(entry: Path, kind: type, owners: set[int], base_dir: Path) -> Any | None:
    """The scenario in one entry, None when it is missing, not a scenario, owned by someone else or
    stale (a file it refers to is not as it was)."""
    try:
        with open(entry, "rb") as file:
            if os.fstat(file.fileno()).st_uid not in owners:
                return None
            scenario, writeable, references = pickle.load(file)
    except Exception:  # noqa: BLE001 - no entry, or an unreadable one: validate the file instead
        return None
    arrays = list(_arrays(scenario)) if isinstance(scenario, kind) else []
    if not arrays or len(arrays) != len(writeable):
        return None
    if not isinstance(references, References) or not references.hold(base_dir):
        return None
    for array, flag in zip(arrays, writeable, strict=True):
        if not flag:
            array.setflags(write=False)
    return scenario


def store_scenario(text: str, default_name: str, scenario: Any, references: References) -> None:
    """Store a scenario validated from ``text`` with what it read besides (atomically; nothing when
    the cache cannot be written)."""
    folder = cache_dir()
    if folder is None:
        return
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        write_entry(folder, text, default_name, scenario, references)
    except (OSError, pickle.PicklingError):
        return


def write_entry(folder: Path, text: str, default_name: str, scenario: Any, references: References,
                mode: int = 0o600) -> Path:
    """Pickle ``scenario`` (with its arrays' read-only flags and its references) atomically into its
    entry in ``folder``."""
    target = folder / _entry_name(text, default_name)
    handle, temporary = tempfile.mkstemp(dir=folder, suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as file:
            pickle.dump((scenario, [a.flags.writeable for a in _arrays(scenario)], references), file,
                        protocol=pickle.HIGHEST_PROTOCOL)
        os.chmod(temporary, mode)
        os.replace(temporary, target)
    except BaseException:
        os.unlink(temporary)
        raise
    return target
