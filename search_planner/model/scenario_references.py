"""The files a scenario refers to, as a cache entry records them (docs/scaling.md "Start-up"): a
prior raster, a prior array, GeoJSON polygons. A scenario read from the cache of validated
scenarios is the one validation would build only while every such file has the contents it had
then, is found where it was found then, and the libraries that read rasters and reprojected
polygons are the same installs; :meth:`References.hold` checks exactly that without importing any
of them.

A raster ``X.tif`` stands for every file of its folder whose name starts with ``X.``: GDAL reads
sidecars named after the raster (``X.tif.aux.xml``, ``X.tfw``, ``X.tif.ovr`` …), so one that
appears, changes or goes away makes the entry stale too.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

_PRIOR_FILES = (("geotiff", True), ("classes", True), ("npy", False))  # environment_prior's keys: is a raster
_LIBRARIES = ("rasterio", "pyproj")  # read the rasters and reproject the polygons


def written_files(data: Any) -> list[tuple[str, bool]] | None:
    """``(file as written, is a raster)`` for every file a parsed scenario document refers to;
    None when a key that names a file holds something else (such a document is not cached)."""
    if not isinstance(data, dict):
        return None
    files: list[tuple[str, bool]] = []
    prior = data.get("environment_prior")
    if prior is not None:
        if not isinstance(prior, dict):
            return None
        named = [(prior[key], raster) for key, raster in _PRIOR_FILES if key in prior]
        if len(named) != 1 or not isinstance(named[0][0], str):
            return None
        files += named
    no_go = data.get("no_go")
    for polygon in [data.get("area"), *(no_go if isinstance(no_go, list) else [no_go])]:
        if isinstance(polygon, dict) and "geojson" in polygon:
            if not isinstance(polygon["geojson"], str):
                return None
            files.append((polygon["geojson"], False))
    return files


def _digest(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        while chunk := file.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()


def _group(path: Path) -> tuple[str, ...]:
    """The names in ``path``'s folder that start with its stem and a dot (the raster and its sidecars)."""
    prefix = path.name.split(".", 1)[0] + "."
    return tuple(sorted(name for name in os.listdir(path.parent) if name.startswith(prefix)))


def _version(name: str) -> str:
    """An installed library's stamp (its ``__init__``'s path, size and modification time), found
    without importing it (an upgrade rewrites the file); empty when it is not installed."""
    spec = importlib.util.find_spec(name)
    if spec is None or spec.origin is None:
        return ""
    stat = os.stat(spec.origin)
    return f"{spec.origin}:{stat.st_size}:{stat.st_mtime_ns}"


@dataclass(frozen=True)
class References:
    """What a cached scenario's validation read besides its text."""

    base_dir: str | None  # the folder relative names were found in (None: no relative name)
    files: tuple[tuple[str, str], ...]  # (path, SHA-256 of its contents)
    groups: tuple[tuple[str, tuple[str, ...]], ...]  # (a raster's path, the names of its group)
    libraries: tuple[tuple[str, str], ...]  # (library, its stamp)

    @classmethod
    def of(cls, data: Any, base_dir: Path) -> References | None:
        """The references of a scenario document read from ``base_dir``; None when they cannot be
        recorded (a file that cannot be read, a key that does not name one)."""
        written = written_files(data)
        if written is None:
            return None
        paths = [(Path(name) if Path(name).is_absolute() else base_dir / name, raster) for name, raster in written]
        try:
            groups = tuple((str(path), _group(path)) for path, raster in paths if raster)
            files = [path for path, _ in paths]
            files += [Path(raster).parent / name for raster, names in groups for name in names]
            digests = tuple((str(path), _digest(path)) for path in dict.fromkeys(files))
        except OSError:
            return None
        relative = any(not Path(name).is_absolute() for name, _ in written)
        libraries = tuple((name, _version(name)) for name in _LIBRARIES) if written else ()
        return cls(str(base_dir) if relative else None, digests, groups, libraries)

    def hold(self, base_dir: Path) -> bool:
        """Whether a document read from ``base_dir`` would find the same files with the same contents
        (and the same libraries would read them)."""
        if self.base_dir is not None and self.base_dir != str(base_dir):
            return False
        try:
            return (all(_group(Path(raster)) == names for raster, names in self.groups)
                    and all(_digest(Path(path)) == digest for path, digest in self.files)
                    and all(_version(name) == version for name, version in self.libraries))
        except OSError:
            return False
