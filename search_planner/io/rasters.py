"""Environment priors from survey products (docs/survey-data.md "Priors from rasters"):
a GeoTIFF of per-class probabilities, a classified raster with its confusion matrix, or a
numpy array. Every result is in grid order: row 0 at the map origin (the south edge), so a
north-up raster's rows are reversed.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SUM_TOLERANCE = 1e-6


class RasterError(ValueError):
    """A raster that cannot be a prior; the message says why (the scenario adds the key)."""


@dataclass(frozen=True)
class PriorRaster:
    """A per-cell environment prior and, for a georeferenced raster, the grid it defines."""

    path: Path
    prior: np.ndarray  # [rows, cols, m], grid order (row 0 south)
    labels: tuple[str, ...]  # [rows * cols] row-major: equal label <=> equal prior
    resolution: float | None = None
    origin: tuple[float, float] | None = None  # south-west corner, in the raster's coordinates
    crs: str | None = None  # WKT, or None when the raster has none


def _existing(path: Path) -> None:
    """A RasterError unless ``path`` is a file."""
    if path.is_dir():
        raise RasterError(f"is a directory ({path}): give a file")
    if not path.is_file():
        raise RasterError(f"no such file ({path})")


def _open(path: Path):
    import rasterio
    from rasterio.errors import NotGeoreferencedWarning, RasterioIOError

    _existing(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotGeoreferencedWarning)  # refused below, with the reason
            dataset = rasterio.open(path)
    except RasterioIOError as exc:
        raise RasterError(f"cannot be read as a raster ({exc})") from None
    if dataset.transform.is_identity:  # what GDAL reports for a raster without a geotransform
        dataset.close()
        raise RasterError("has no georeferencing (no geotransform); give a georeferenced GeoTIFF or use {npy: FILE}")
    return dataset


def _cell(raster_row: int, col: int, height: int) -> str:
    return f"raster row {raster_row}, col {col} (grid row {height - 1 - raster_row})"


def _read(dataset) -> tuple[np.ndarray, float, tuple[float, float], str | None]:
    """Bands ``[bands, height, width]`` (nodata refused) and the north-up grid they define."""
    t = dataset.transform
    if t.b != 0 or t.d != 0:
        raise RasterError(f"has a rotated or sheared transform ({tuple(t)[:6]}): only north-up rasters are supported")
    if t.e >= 0:
        raise RasterError(f"is not north-up (pixel height {t.e} must be negative): only north-up rasters are supported")
    if not np.isclose(t.a, -t.e, rtol=1e-9, atol=0.0):
        raise RasterError(f"has non-square pixels ({t.a} x {-t.e}): grid cells are square")
    data = dataset.read(masked=True)
    masked = np.ma.getmaskarray(data).any(axis=0)
    if masked.any():
        r, c = np.argwhere(masked)[0]
        raise RasterError(f"has {int(masked.sum())} nodata cells (first at {_cell(r, c, data.shape[1])}); "
                          "a prior needs a value in every cell")
    origin = (float(t.c), float(t.f + t.e * dataset.height))
    crs = dataset.crs.to_wkt() if dataset.crs else None
    return np.ma.getdata(data), float(t.a), origin, crs


def _probabilities(prior: np.ndarray, normalise: bool, where) -> np.ndarray:
    """``prior [rows, cols, m]`` checked to be per-cell distributions (or normalised to them)."""
    bad = ~np.isfinite(prior)
    if bad.any():
        r, c, j = np.argwhere(bad)[0]
        raise RasterError(f"value {prior[r, c, j]} at {where(r, c)}, band {j + 1}, is not a finite number")
    bad = (prior < 0) | (prior > 1)
    if bad.any():
        r, c, j = np.argwhere(bad)[0]
        raise RasterError(f"value {prior[r, c, j]:.9g} at {where(r, c)}, band {j + 1}, is outside [0, 1]")
    sums = prior.sum(axis=2)
    if normalise:
        if (sums <= 0).any():
            r, c = np.argwhere(sums <= 0)[0]
            raise RasterError(f"all bands are 0 at {where(r, c)}: cannot normalise")
        return prior / sums[..., None]
    bad = np.abs(sums - 1.0) > SUM_TOLERANCE
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise RasterError(f"bands sum to {sums[r, c]:.9g} at {where(r, c)} ({int(bad.sum())} cells off by more "
                          f"than {SUM_TOLERANCE:g}); fix the raster or set normalise: true")
    return prior


def _labels(prior: np.ndarray, prefix: str = "p") -> tuple[str, ...]:
    """One label per distinct distribution, numbered by first appearance in row-major grid order."""
    flat = prior.reshape(-1, prior.shape[-1])
    _, first, inverse = np.unique(flat, axis=0, return_index=True, return_inverse=True)
    rank = np.empty(first.size, dtype=int)
    rank[np.argsort(first)] = np.arange(first.size)
    return tuple(f"{prefix}{rank[k] + 1}" for k in inverse.ravel())


def read_geotiff_prior(path: Path, m: int, normalise: bool = False) -> PriorRaster:
    """Band ``j`` = ``P(E = w_{j+1})`` per cell of a north-up GeoTIFF."""
    with _open(path) as dataset:
        if dataset.count != m:
            raise RasterError(f"has {dataset.count} bands, the scenario has {m} environments (one band each)")
        data, resolution, origin, crs = _read(dataset)
    height = data.shape[1]
    raster = np.moveaxis(data.astype(float), 0, -1)
    prior = _probabilities(raster, normalise, lambda r, c: _cell(r, c, height))[::-1]
    return PriorRaster(path, np.ascontiguousarray(prior), _labels(prior), resolution, origin, crs)


def read_classes_prior(path: Path, confusion: np.ndarray, base_rate: np.ndarray) -> PriorRaster:
    """Bayes' rule per cell: ``P(E = w_j | class c) ∝ confusion[c, j] · base_rate[j]``."""
    with _open(path) as dataset:
        if dataset.count != 1:
            raise RasterError(f"has {dataset.count} bands; a classified raster has one (the class index)")
        data, resolution, origin, crs = _read(dataset)
    classes = data[0]
    height = classes.shape[0]
    whole = np.isfinite(classes) & (classes == np.round(classes))
    if not whole.all():
        r, c = np.argwhere(~whole)[0]
        raise RasterError(f"value {classes[r, c]} at {_cell(r, c, height)} is not a class index (an integer)")
    n_classes = confusion.shape[0]
    bad = (classes < 0) | (classes >= n_classes)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise RasterError(f"class {int(classes[r, c])} at {_cell(r, c, height)} has no row in confusion "
                          f"(classes 0..{n_classes - 1})")
    joint = confusion * base_rate  # [C, m]  P(class c, E = w_j)
    evidence = joint.sum(axis=1)
    present = np.unique(classes.astype(int))
    impossible = [int(c) for c in present if evidence[c] <= 0]
    if impossible:
        raise RasterError(f"class {impossible[0]} occurs but has probability 0 under every environment "
                          "(its confusion row times base_rate is all 0)")
    posterior = np.divide(joint, evidence[:, None], out=np.zeros_like(joint), where=evidence[:, None] > 0)
    grid_classes = classes.astype(int)[::-1]
    prior = posterior[grid_classes]
    labels = tuple(f"c{k}" for k in grid_classes.ravel())
    return PriorRaster(path, np.ascontiguousarray(prior), labels, resolution, origin, crs)


def read_npy_prior(path: Path, m: int, normalise: bool = False) -> PriorRaster:
    """An array ``[rows, cols, m]`` already in grid order (row 0 at the origin); no georeferencing."""
    _existing(path)
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise RasterError(f"cannot be read as a .npy array ({exc})") from None
    if not isinstance(array, np.ndarray):  # np.load opens an .npz archive too
        array.close()
        raise RasterError("is an .npz archive: need one array saved with np.save (.npy)")
    if array.ndim != 3 or array.shape[2] != m or 0 in array.shape or not np.issubdtype(array.dtype, np.number):
        raise RasterError(f"has shape {array.shape} and dtype {array.dtype}: need a numeric [rows, cols, {m}] array")
    if np.issubdtype(array.dtype, np.complexfloating):
        raise RasterError("is complex: need real probabilities")
    prior = _probabilities(array.astype(float), normalise, lambda r, c: f"grid row {r}, col {c}")
    return PriorRaster(path, np.ascontiguousarray(prior), _labels(prior))
