"""Plans on a chart (docs/survey-data.md "GeoJSON"): a planned path and its measured cells as
RFC 7946 GeoJSON in WGS84 longitude/latitude, for a scenario with a CRS."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from search_planner.io.geo import crs_name, from_lonlat, to_lonlat
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import Scenario
from search_planner.model.sensor_model import SensorModel
from search_planner.model.units import duration_s, length_m
from search_planner.planning.plan_accuracy import cell_accuracy
from search_planner.planning.planner import PlanResult

ROUND_TRIP = 0.01  # metres: what a cell centre may move converted to lon/lat and back


class GeoError(ValueError):
    """Geographic output asked of a scenario that has no CRS."""


def crs_points(scenario: Scenario, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map-frame points in the scenario's CRS: the map frame is the CRS translated to the grid origin."""
    if scenario.crs is None or scenario.crs_origin is None:
        raise GeoError(f"scenario {scenario.name!r} has no grid.crs: geographic output needs one "
                       "(docs/survey-data.md)")
    return np.asarray(x, dtype=float) + scenario.crs_origin[0], np.asarray(y, dtype=float) + scenario.crs_origin[1]


def _lonlat(scenario: Scenario, x: np.ndarray, y: np.ndarray) -> list[list[float]]:
    east, north = crs_points(scenario, x, y)
    lon, lat = to_lonlat(scenario.crs, east, north)
    # outside the CRS's domain pyproj gives inf, or a point that does not come back: check the round trip
    back_e, back_n = from_lonlat(scenario.crs, lon, lat) if np.all(np.isfinite([lon, lat])) else (np.inf, np.inf)
    if not np.all(np.hypot(np.asarray(back_e) - east, np.asarray(back_n) - north) <= ROUND_TRIP):
        raise GeoError(f"grid.origin = {list(scenario.crs_origin)}: the grid's cells cannot be converted from "
                       f"grid.crs ({crs_name(scenario.crs)}) to longitude/latitude and back within 1 cm "
                       "(outside the CRS's area of use?)")
    return [[float(a), float(b)] for a, b in zip(np.atleast_1d(lon), np.atleast_1d(lat), strict=True)]


def cell_polygon(scenario: Scenario, row: int, col: int) -> list[list[list[float]]]:
    """The cell's outline, counter-clockwise from its south-west corner (RFC 7946 exterior ring), rotated
    with the grid: the corner ``(row + i, col + j)`` is the centre formula at ``row + i - ½, col + j - ½``."""
    corners = [scenario.cell_centre(row + i - 0.5, col + j - 0.5) for i, j in ((0, 0), (0, 1), (1, 1), (1, 0), (0, 0))]
    return [_lonlat(scenario, np.array([x for x, _ in corners]), np.array([y for _, y in corners]))]


def _units(scenario: Scenario, moves: int) -> dict[str, float]:
    """The path's length in km (and duration in hours with ``vehicle.speed``), as chart tools show them."""
    out = {"length_km": length_m(scenario, moves) / 1000.0}
    seconds = duration_s(scenario, moves)
    if seconds is not None:
        out["duration_h"] = seconds / 3600.0
    return out


def plan_geojson(scenario: Scenario, result: PlanResult, accuracy: np.ndarray | None = None) -> dict[str, Any]:
    """A FeatureCollection: the path (a LineString through the start and every position, at cell
    centres, with the heading into each vertex) and one Polygon per measured cell with its visit
    count and, given ``accuracy [K, k_max+1]``, its anticipated accuracy after those visits."""
    waypoints = result.lanes.waypoints(result.plan, scenario)
    xs = np.array([w[0] for w in waypoints])
    ys = np.array([w[1] for w in waypoints])
    yaws = [w[2] for w in waypoints]
    path = {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": _lonlat(scenario, xs, ys)},
        "properties": {
            "kind": "path", "vehicle": result.vehicle, "method": result.method, "cost": result.cost,
            "objective": result.objective, "optimal": result.optimal,
            **_units(scenario, result.cost),
            "cells": [list(scenario.cell_of(x, y)) for x, y in zip(xs, ys, strict=True)],
            "yaw_rad": yaws,  # map frame, REP-103: 0 east, counter-clockwise
            "grid_bearing_deg": [(90.0 - math.degrees(y)) % 360.0 for y in yaws],  # clockwise from grid north
            "crs": crs_name(scenario.crs),
        },
    }
    counts = result.visit_counts()
    cells = []
    for r, c in zip(*np.nonzero(counts), strict=True):
        visits = int(counts[r, c])
        properties: dict[str, Any] = {"kind": "measured_cell", "row": int(r), "col": int(c), "visits": visits}
        if accuracy is not None:
            properties["anticipated_accuracy"] = float(accuracy[r * scenario.cols + c, visits])
        cells.append({"type": "Feature", "properties": properties,
                      "geometry": {"type": "Polygon", "coordinates": cell_polygon(scenario, int(r), int(c))}})
    return {"type": "FeatureCollection", "features": [path, *cells]}


def write_plan_geojson(path: str | Path, scenario: Scenario, result: PlanResult, env_belief: np.ndarray,
                       model: SensorModel | None = None, evidence: CellEvidence | None = None) -> None:
    """Write :func:`plan_geojson` of ``result`` (planned on ``env_belief`` and ``evidence``) to ``path``."""
    document = plan_geojson(scenario, result, cell_accuracy(scenario, result, env_belief, model, evidence))
    Path(path).write_text(json.dumps(document, allow_nan=False) + "\n")
