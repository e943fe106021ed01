"""Beliefs as GeoTIFFs in the scenario's CRS (docs/survey-data.md "GeoTIFF"), north-up, to
open on top of the survey in a GIS."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from search_planner.io.geojson import GeoError, crs_points
from search_planner.model.scenario import Scenario


def grid_transform(scenario: Scenario):
    """The affine transform of the grid in its CRS (raster row 0 = grid row rows-1): north-up, or turned
    by the grid's rotation (pixel ``(i, j)`` at ``origin + Rot · (i·res, (rows − j)·res)``)."""
    from rasterio.transform import Affine

    x0, y0 = crs_points(scenario, scenario.origin[0], scenario.origin[1])
    res, height = scenario.resolution, scenario.rows * scenario.resolution
    if scenario.rotation == 0.0:
        return Affine(res, 0.0, float(x0), 0.0, -res, float(y0) + height)
    t = math.radians(scenario.rotation)
    cos, sin = math.cos(t), math.sin(t)
    return Affine(res * cos, res * sin, float(x0) - sin * height, res * sin, -res * cos, float(y0) + cos * height)


def _file_name(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", label)


def write_grid(path: Path, scenario: Scenario, values: np.ndarray, description: str) -> None:
    """One float64 band of per-cell ``values`` (row-major grid order) as a GeoTIFF."""
    import rasterio

    image = np.asarray(values, dtype=np.float64).reshape(scenario.rows, scenario.cols)[::-1]
    with rasterio.open(path, "w", driver="GTiff", width=scenario.cols, height=scenario.rows, count=1,
                       dtype="float64", crs=scenario.crs, transform=grid_transform(scenario)) as dataset:
        dataset.write(image, 1)
        dataset.set_band_description(1, description)


def write_belief_geotiffs(folder: str | Path, scenario: Scenario, environment: np.ndarray,
                          objects: np.ndarray) -> list[Path]:
    """``environment_<name>.tif`` (``P(E = w)`` per cell) for every environment and
    ``object_certainty.tif`` (``max_x P(x)``) from beliefs ``[K, m]`` and ``[K, L+1]``."""
    if scenario.crs is None:
        raise GeoError(f"scenario {scenario.name!r} has no grid.crs: GeoTIFF output needs one (docs/survey-data.md)")
    files: dict[str, str] = {}
    for name in scenario.env_names:  # before anything is written
        other = files.setdefault(_file_name(name), name)
        if other != name:
            raise GeoError(f"environments {other!r} and {name!r} would both be written to "
                           f"environment_{_file_name(name)}.tif: rename one")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for j, name in enumerate(scenario.env_names):
        path = folder / f"environment_{_file_name(name)}.tif"
        write_grid(path, scenario, environment[:, j], f"P(E = {name})")
        written.append(path)
    path = folder / "object_certainty.tif"
    write_grid(path, scenario, np.asarray(objects).max(axis=1), "max_x P(X = x)")
    written.append(path)
    return written
