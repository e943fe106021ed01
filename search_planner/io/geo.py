"""Coordinate reference systems of survey data (docs/survey-data.md "The CRS and the map frame"): checking a
scenario's CRS and carrying map-frame points to it and to WGS84 longitude/latitude."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from pyproj import CRS, Geod, Transformer
from pyproj.exceptions import CRSError

WGS84 = "EPSG:4326"


@lru_cache(maxsize=32)
def _crs(text: str) -> CRS:
    try:
        return CRS.from_user_input(text)
    except CRSError as exc:
        raise ValueError(f"not a CRS pyproj accepts ({exc})") from None


def projected_crs(text: str) -> CRS:
    """The CRS of ``text`` if it is projected with both axes in metres; a ValueError saying why not
    otherwise (a CRS in feet would silently scale every cell, docs/survey-data.md "The CRS and the map frame")."""
    crs = _crs(text)
    if crs.is_geographic:
        raise ValueError(f"{crs.name} is geographic (degrees): give a projected CRS in metres, "
                         "e.g. the survey's UTM zone (EPSG:326xx / 327xx)")
    if not crs.is_projected:
        raise ValueError(f"{crs.name} is not a projected CRS: give one in metres on a plane, e.g. a UTM zone")
    # the unit's size decides (WKT1 may spell the metre "Meter", "meters", "m"); its name is for the message
    other = sorted({axis.unit_name for axis in crs.axis_info if axis.unit_conversion_factor != 1.0})
    if other:
        name = "the CRS" if crs.name == "unknown" else crs.name
        raise ValueError(f"{name} has axes in {', '.join(other)}, not metres: the grid's resolution and origin "
                         "are metres, so give a projected CRS in metres (e.g. the survey's UTM zone)")
    return crs


def same_crs(a: str, b: str) -> bool:
    """Whether two CRS descriptions mean the same CRS (EPSG:32619 and its WKT are the same)."""
    return _crs(a).equals(_crs(b), ignore_axis_order=True)


def crs_name(text: str) -> str:
    """A short readable name: the authority code if there is one, else the CRS's name."""
    crs = _crs(text)
    code = crs.to_authority()
    return f"{code[0]}:{code[1]}" if code else crs.name


@lru_cache(maxsize=32)
def _to_wgs84(crs: str) -> Transformer:
    return Transformer.from_crs(_crs(crs), _crs(WGS84), always_xy=True)


def to_lonlat(crs: str, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Longitude and latitude (degrees, WGS84) of points ``(x, y)`` in ``crs``."""
    lon, lat = _to_wgs84(crs).transform(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return np.asarray(lon), np.asarray(lat)


def from_lonlat(crs: str, lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points of ``crs`` at WGS84 longitude/latitude (the inverse of :func:`to_lonlat`)."""
    x, y = _to_wgs84(crs).transform(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float),
                                    direction="INVERSE")
    return np.asarray(x), np.asarray(y)


def grid_east_yaw(crs: str, x: float, y: float, step: float = 1.0) -> float:
    """The ENU heading referenced to true north (radians, 0 east, counter-clockwise) of the CRS's
    grid east at ``(x, y)``: minus the meridian convergence there, i.e. minus the WGS84 azimuth
    of a ``step``-metre move grid north."""
    lon, lat = to_lonlat(crs, np.array([x, x]), np.array([y, y + step]))
    azimuth, _, _ = Geod(ellps="WGS84").inv(lon[0], lat[0], lon[1], lat[1])
    return -math.radians(azimuth)


def navsat_datum(crs: str, origin: tuple[float, float]) -> tuple[float, float, float]:
    """``[latitude, longitude, yaw]`` of the grid origin for robot_localization's
    ``navsat_transform_node`` ``datum`` (docs/survey-data.md "Setting up a GPS → map transform"):
    WGS84 degrees and the ENU yaw of grid east (radians), so that with ``wait_for_datum`` its world
    frame is the map frame. Subtract the node's ``magnetic_declination_radians`` and
    ``yaw_offset`` from the yaw when they are not 0 (it adds them to the datum's yaw)."""
    lon, lat = to_lonlat(crs, np.array([origin[0]]), np.array([origin[1]]))
    return float(lat[0]), float(lon[0]), grid_east_yaw(crs, origin[0], origin[1])
