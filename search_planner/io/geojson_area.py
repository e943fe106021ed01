"""Survey-area polygons from GeoJSON files (docs/survey-areas.md "Areas from GeoJSON"): a Feature
whose geometry is a Polygon or a MultiPolygon of one polygon, in WGS84 longitude/latitude."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


class AreaFileError(ValueError):
    """A file that holds no single survey polygon; the message says why (the scenario adds the key)."""


def _geometry(document: Any) -> dict[str, Any]:
    if isinstance(document, dict) and document.get("type") == "FeatureCollection":
        features = document.get("features")
        if not isinstance(features, list) or len(features) != 1:
            raise AreaFileError(f"is a FeatureCollection of {len(features) if isinstance(features, list) else 'no'} "
                                "features: give one Feature (or a collection of exactly one)")
        document = features[0]
    if isinstance(document, dict) and document.get("type") == "Feature":
        document = document.get("geometry")
    if not isinstance(document, dict) or "type" not in document:
        raise AreaFileError("holds no GeoJSON geometry: give a Feature with a Polygon or MultiPolygon")
    return document


def read_polygon_lonlat(path: Path) -> tuple[np.ndarray, list[np.ndarray]]:
    """The exterior ring and the holes (``[n, 2]`` longitude, latitude) of the file's one polygon."""
    if not path.is_file():
        raise AreaFileError(f"no such file ({path})")
    try:
        document = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise AreaFileError(f"is not JSON ({exc})") from None
    geometry = _geometry(document)
    kind, coordinates = geometry["type"], geometry.get("coordinates")
    if kind == "MultiPolygon":
        if not isinstance(coordinates, list) or len(coordinates) != 1:
            count = len(coordinates) if isinstance(coordinates, list) else 0
            raise AreaFileError(f"is a MultiPolygon of {count} polygons: the area must be one polygon")
        kind, coordinates = "Polygon", coordinates[0]
    if kind != "Polygon":
        raise AreaFileError(f"has a {kind} geometry: the area must be a Polygon")
    try:
        rings = [np.asarray(ring, dtype=float) for ring in coordinates]
    except (TypeError, ValueError):
        raise AreaFileError("has Polygon coordinates that are not lists of [lon, lat] numbers") from None
    if not rings or any(r.ndim != 2 or r.shape[1] < 2 or not np.isfinite(r).all() for r in rings):
        raise AreaFileError("has Polygon coordinates that are not lists of [lon, lat] numbers")
    return rings[0][:, :2], [r[:, :2] for r in rings[1:]]
