"""Environment priors from survey products (docs/survey-data.md "Priors from rasters"):
a GeoTIFF of per-class probabilities, a classified raster with its confusion matrix, or a
numpy array. Every result is in grid order: row 0 at the map origin (the south edge), so a
north-up raster's rows are reversed. Nodata pixels are not refused: they are marked in
``PriorRaster.valid`` and their cells become non-survey cells (docs/survey-areas.md).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SUM_TOLERANCE = 1e-6
NODATA_LABEL = "nodata"  # the region label of a cell without data (its prior row is uniform)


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
    valid: np.ndarray | None = None  # [rows, cols] bool, grid order: the raster has data there (None: everywhere)

    def sampled(self, x: np.ndarray, y: np.ndarray, shape: tuple[int, int]) -> PriorRaster:
        """The prior at points ``(x, y)`` in the raster's coordinates (e.g. a rotated grid's cell centres,
        row-major ``shape``): each takes the pixel containing it; a point outside the raster or on a
        nodata pixel gets a uniform row, the label ``nodata`` and ``valid`` False."""
        if self.resolution is None or self.origin is None:
            raise RasterError("has no georeferencing: a rotated grid can sample only a georeferenced raster")
        rows, cols = self.prior.shape[:2]
        r = np.floor((np.asarray(y, dtype=float).ravel() - self.origin[1]) / self.resolution).astype(np.int64)
        c = np.floor((np.asarray(x, dtype=float).ravel() - self.origin[0]) / self.resolution).astype(np.int64)
        inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        r, c = np.where(inside, r, 0), np.where(inside, c, 0)
        valid = inside & (True if self.valid is None else self.valid[r, c])
        m = self.prior.shape[2]
        prior = np.where(valid[:, None], self.prior[r, c], 1.0 / m)
        labels = np.asarray(self.labels, dtype=object).reshape(rows, cols)[r, c]
        labels = tuple(str(label) if ok else NODATA_LABEL for label, ok in zip(labels, valid, strict=True))
        return PriorRaster(self.path, np.ascontiguousarray(prior.reshape(*shape, m)), labels, self.resolution,
                           self.origin, self.crs, valid.reshape(shape))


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


def _read(dataset) -> tuple[np.ndarray, np.ndarray, float, tuple[float, float], str | None]:
    """Bands ``[bands, height, width]``, the pixels with data in every band ``[height, width]``
    (raster order) and the north-up grid they define."""
    t = dataset.transform
    if t.b != 0 or t.d != 0:
        raise RasterError(f"has a rotated or sheared transform ({tuple(t)[:6]}): only north-up rasters are supported")
    if t.e >= 0:
        raise RasterError(f"is not north-up (pixel height {t.e} must be negative): only north-up rasters are supported")
    if not np.isclose(t.a, -t.e, rtol=1e-9, atol=0.0):
        raise RasterError(f"has non-square pixels ({t.a} x {-t.e}): grid cells are square")
    data = dataset.read(masked=True)
    valid = ~np.ma.getmaskarray(data).any(axis=0)
    if not valid.any():
        raise RasterError("has no data: every pixel is nodata")
    origin = (float(t.c), float(t.f + t.e * dataset.height))
    crs = dataset.crs.to_wkt() if dataset.crs else None
    return np.ma.getdata(data), valid, float(t.a), origin, crs


def _grid_valid(valid: np.ndarray) -> np.ndarray | None:
    """The raster-order data mask in grid order, None where every pixel has data."""
    return None if valid.all() else np.ascontiguousarray(valid[::-1])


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


def _labels(prior: np.ndarray, valid: np.ndarray | None = None, prefix: str = "p") -> tuple[str, ...]:
    """One label per distinct distribution of the cells with data, numbered by first appearance in
    row-major grid order; ``nodata`` for the others."""
    flat = prior.reshape(-1, prior.shape[-1])
    ok = np.ones(len(flat), dtype=bool) if valid is None else valid.ravel()
    _, first, inverse = np.unique(flat[ok], axis=0, return_index=True, return_inverse=True)
    rank = np.empty(first.size, dtype=int)
    rank[np.argsort(first)] = np.arange(first.size)
    labels = np.full(len(flat), NODATA_LABEL, dtype=object)
    labels[ok] = [f"{prefix}{rank[k] + 1}" for k in inverse.ravel()]
    return tuple(labels)


def read_geotiff_prior(path: Path, m: int, normalise: bool = False) -> PriorRaster:
    """Band ``j`` = ``P(E = w_{j+1})`` per cell of a north-up GeoTIFF."""
    with _open(path) as dataset:
        if dataset.count != m:
            raise RasterError(f"has {dataset.count} bands, the scenario has {m} environments (one band each)")
        data, valid, resolution, origin, crs = _read(dataset)
    height = data.shape[1]
    raster = np.where(valid[..., None], np.moveaxis(data.astype(float), 0, -1), 1.0 / m)  # nodata: uniform
    prior = _probabilities(raster, normalise, lambda r, c: _cell(r, c, height))[::-1]
    grid_valid = _grid_valid(valid)
    return PriorRaster(path, np.ascontiguousarray(prior), _labels(prior, grid_valid), resolution, origin, crs,
                       grid_valid)


def read_classes_prior(path: Path, confusion: np.ndarray, base_rate: np.ndarray) -> PriorRaster:
    """Bayes' rule per cell: ``P(E = w_j | class c) ∝ confusion[c, j] · base_rate[j]``."""
    with _open(path) as dataset:
        if dataset.count != 1:
            raise RasterError(f"has {dataset.count} bands; a classified raster has one (the class index)")
        data, valid, resolution, origin, crs = _read(dataset)
    classes = np.where(valid, data[0], 0)  # nodata: any class; its cells get a uniform row below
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
    present = np.unique(classes[valid].astype(int))
    impossible = [int(c) for c in present if evidence[c] <= 0]
    if impossible:
        raise RasterError(f"class {impossible[0]} occurs but has probability 0 under every environment "
                          "(its confusion row times base_rate is all 0)")
    posterior = np.divide(joint, evidence[:, None], out=np.zeros_like(joint), where=evidence[:, None] > 0)
    grid_classes = classes.astype(int)[::-1]
    grid_valid = _grid_valid(valid)
    ok = np.ones(grid_classes.shape, dtype=bool) if grid_valid is None else grid_valid
    prior = np.where(ok[..., None], posterior[grid_classes], 1.0 / confusion.shape[1])
    labels = tuple(f"c{k}" if good else NODATA_LABEL for k, good in zip(grid_classes.ravel(), ok.ravel(), strict=True))
    return PriorRaster(path, np.ascontiguousarray(prior), labels, resolution, origin, crs, grid_valid)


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
