"""Survey-area polygons on the cell grid (docs/survey-areas.md): polygon checks, which cell centres
lie inside the area, and which cell squares share interior with a no-go zone.

Pure numpy. The masks are computed in *grid units*: a map-frame point is rotated and scaled into the
grid's frame, where cell ``(r, c)`` is the unit square ``[c, c + 1] × [r, r + 1]`` and its centre is
``(c + ½, r + ½)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Polygon", "SurveyArea", "blocked_mask", "cell_centres", "centres_inside", "grid_centres", "grid_units",
           "overlap_area", "polygon_problem"]

INSIDE_TOLERANCE = 1e-9  # grid units: a centre this close to the boundary lies on it (inside the closed area)
OVERLAP_TOLERANCE = 1e-9  # cell areas: a shared area below this is touching, not overlapping


@dataclass(frozen=True, eq=False)
class Polygon:
    """An exterior ring and holes, each ``[n, 2]`` without the closing vertex."""

    exterior: np.ndarray
    holes: tuple[np.ndarray, ...] = ()

    @classmethod
    def from_points(cls, exterior, holes=()) -> Polygon:
        return cls(_ring(exterior), tuple(_ring(h) for h in holes))

    @property
    def rings(self) -> tuple[np.ndarray, ...]:
        return (self.exterior, *self.holes)

    def mapped(self, transform) -> Polygon:
        """The polygon with ``transform([n, 2]) -> [n, 2]`` applied to every ring."""
        return Polygon(transform(self.exterior), tuple(transform(h) for h in self.holes))


@dataclass(frozen=True, eq=False)
class SurveyArea:
    """The scenario's ``area`` (None: the whole grid) and ``no_go`` polygons, in map coordinates."""

    area: Polygon | None
    no_go: tuple[Polygon, ...] = ()


def _ring(points) -> np.ndarray:
    """``[n, 2]`` floats with repeated consecutive vertices and the closing vertex dropped."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) > 1:
        keep = np.ones(len(p), dtype=bool)
        keep[1:] = np.any(p[1:] != p[:-1], axis=1)
        p = p[keep]
    if len(p) > 1 and np.all(p[0] == p[-1]):
        p = p[:-1]
    return p


def signed_area(ring: np.ndarray) -> float:
    """Shoelace area, positive for a counter-clockwise ring."""
    if len(ring) < 3:
        return 0.0
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


# ----------------------------------------------------------------------------- validity


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Sign of the cross product (b - a) × (c - a), row-wise."""
    return np.sign((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
                   - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))


def _on_segment(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """For collinear ``p``: whether it lies within the bounding box of segment ``ab``."""
    return ((np.minimum(a[..., 0], b[..., 0]) <= p[..., 0]) & (p[..., 0] <= np.maximum(a[..., 0], b[..., 0]))
            & (np.minimum(a[..., 1], b[..., 1]) <= p[..., 1]) & (p[..., 1] <= np.maximum(a[..., 1], b[..., 1])))


def _segments_touch(a, b, c, d) -> np.ndarray:
    """Whether closed segments ``ab`` and ``cd`` share a point (broadcast over rows)."""
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    return (proper | ((o1 == 0) & _on_segment(a, b, c)) | ((o2 == 0) & _on_segment(a, b, d))
            | ((o3 == 0) & _on_segment(c, d, a)) | ((o4 == 0) & _on_segment(c, d, b)))


def _crossing(polygon: Polygon) -> tuple[int, int] | None:
    """The first pair of edges (numbered over all rings, exterior first) that meet where they should not."""
    starts = np.concatenate(polygon.rings)
    ends = np.concatenate([np.roll(r, -1, axis=0) for r in polygon.rings])
    ring_of = np.concatenate([np.full(len(r), k) for k, r in enumerate(polygon.rings)])
    first = np.concatenate([[0], np.cumsum([len(r) for r in polygon.rings])[:-1]])
    index = np.arange(len(starts)) - first[ring_of]  # position within its ring
    sizes = np.array([len(r) for r in polygon.rings])[ring_of]
    for i in range(len(starts)):
        j = np.arange(i + 1, len(starts))
        same = ring_of[j] == ring_of[i]
        step = (index[j] - index[i]) % sizes[i]
        adjacent = same & ((step == 1) | (step == sizes[i] - 1))
        meet = _segments_touch(starts[i], ends[i], starts[j], ends[j])
        # adjacent edges share a vertex; they are wrong only where one doubles back along the other
        d_i, d_j = ends[i] - starts[i], ends[j] - starts[j]
        cross = d_i[0] * d_j[:, 1] - d_i[1] * d_j[:, 0]
        back = adjacent & (cross == 0) & (d_i @ d_j.T < 0) if len(j) else adjacent
        bad = np.flatnonzero((meet & ~adjacent) | back)
        if bad.size:
            return i, int(j[bad[0]])
    return None


def _ring_name(k: int) -> str:
    return "exterior" if k == 0 else f"holes[{k - 1}]"


def polygon_problem(polygon: Polygon) -> tuple[str, str] | None:
    """Why ``polygon`` is no survey polygon (fewer than 3 distinct points, zero area, self-intersecting,
    a hole outside the exterior or inside another hole) as ``(ring, reason)`` (ring ``exterior`` or
    ``holes[k]``), or None."""
    for k, ring in enumerate(polygon.rings):
        what = _ring_name(k)
        if len(np.unique(ring, axis=0)) < 3:
            return what, "has fewer than 3 distinct points"
        d = ring - ring[0]
        far = d[np.argmax((d * d).sum(axis=1))]
        if np.abs(d[:, 0] * far[1] - d[:, 1] * far[0]).max() <= 1e-12 * float(far @ far):
            return what, "has zero area (all its points on one line: an empty polygon)"
    crossing = _crossing(polygon)
    if crossing is not None:
        offsets = np.concatenate([[0], np.cumsum([len(r) for r in polygon.rings])])
        k, k2 = (int(np.searchsorted(offsets, e, side="right")) - 1 for e in crossing)
        i, j = crossing[0] - int(offsets[k]), crossing[1] - int(offsets[k2])
        where = f"its edges {i} and {j} meet" if k == k2 else f"its edge {i} meets edge {j} of {_ring_name(k2)}"
        return _ring_name(k), f"is self-intersecting: {where} (edge n runs from point n to point n + 1)"
    exterior = Polygon(polygon.exterior)
    for k, hole in enumerate(polygon.holes):
        if not centres_inside(exterior, hole[:1])[0]:
            return _ring_name(k + 1), "lies outside the exterior"
        for other, outer in enumerate(polygon.holes):
            if other != k and centres_inside(Polygon(outer), hole[:1])[0]:
                return _ring_name(k + 1), f"lies inside holes[{other}]"
    return None


# ----------------------------------------------------------------------------- grid units


def grid_units(points: np.ndarray, origin: tuple[float, float], resolution: float, rotation: float) -> np.ndarray:
    """Map-frame points ``[n, 2]`` in grid units: ``Rot(-rotation) · (p - origin) / resolution``."""
    t = math.radians(rotation)
    d = (np.asarray(points, dtype=float) - np.asarray(origin, dtype=float)) / resolution
    c, s = math.cos(t), math.sin(t)
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


CHUNK = 2_000_000  # point-edge pairs per numpy block (bounds the memory of long rings)


def _chunks(points: np.ndarray, edges: int):
    step = max(1, CHUNK // max(edges, 1))
    for k in range(0, len(points), step):
        yield points[k:k + step]


def cell_centres(rows: int, cols: int, origin: tuple[float, float], resolution: float,
                 rotation: float) -> np.ndarray:
    """``[rows * cols, 2]`` map-frame centres of the grid cells, row-major (the inverse of :func:`grid_units`)."""
    t = math.radians(rotation)
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    u, v = (c.ravel() + 0.5) * resolution, (r.ravel() + 0.5) * resolution
    return np.column_stack([origin[0] + math.cos(t) * u - math.sin(t) * v,
                            origin[1] + math.sin(t) * u + math.cos(t) * v])


def grid_centres(rows: int, cols: int) -> np.ndarray:
    """``[rows * cols, 2]`` cell centres in grid units, row-major."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    return np.column_stack([c.ravel() + 0.5, r.ravel() + 0.5])


def _distance_to_rings(polygon: Polygon, points: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest edge of any ring."""
    edges = sum(len(r) for r in polygon.rings)
    if len(points) * edges > CHUNK:
        return np.concatenate([_distance_to_rings(polygon, p) for p in _chunks(points, edges)] or [np.zeros(0)])
    best = np.full(len(points), np.inf)
    for ring in polygon.rings:
        a, b = ring, np.roll(ring, -1, axis=0)
        ab = b - a
        t = ((points[:, None, :] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300)
        nearest = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
        best = np.minimum(best, np.sqrt(((points[:, None, :] - nearest) ** 2).sum(-1)).min(axis=1))
    return best


def _inside_ring(ring: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Even-odd crossing test (a point on the ring has no defined answer here; see the callers)."""
    if len(points) * len(ring) > CHUNK:
        return np.concatenate([_inside_ring(ring, p) for p in _chunks(points, len(ring))] or [np.zeros(0, bool)])
    a, b = ring[None], np.roll(ring, -1, axis=0)[None]
    px, py = points[:, 0:1], points[:, 1:2]
    straddle = (a[..., 1] > py) != (b[..., 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[..., 0] + (py - a[..., 1]) * (b[..., 0] - a[..., 0]) / (b[..., 1] - a[..., 1])
    return ((straddle & (px < x_cross)).sum(axis=1) % 2) == 1


def centres_inside(polygon: Polygon, points: np.ndarray) -> np.ndarray:
    """Whether each point lies in the closed area: inside or on the exterior, not strictly inside a hole."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    on_edge = _distance_to_rings(polygon, points) <= INSIDE_TOLERANCE
    inside = _inside_ring(polygon.exterior, points)
    for hole in polygon.holes:
        inside &= ~_inside_ring(hole, points)
    return inside | on_edge


# ----------------------------------------------------------------------------- cell squares


def _clip(ring: np.ndarray, axis: int, bound: float, keep_below: bool) -> np.ndarray:
    """Sutherland–Hodgman: the part of ``ring`` with ``x[axis] <= bound`` (or ``>=``)."""
    if len(ring) == 0:
        return ring
    side = ring[:, axis] - bound
    inside = side <= 0 if keep_below else side >= 0
    out = []
    for k in range(len(ring)):
        p, q = ring[k - 1], ring[k]
        if inside[k]:
            if not inside[k - 1]:
                out.append(p + (q - p) * (bound - p[axis]) / (q[axis] - p[axis]))
            out.append(q)
        elif inside[k - 1]:
            out.append(p + (q - p) * (bound - p[axis]) / (q[axis] - p[axis]))
    return np.array(out).reshape(-1, 2)


def _clipped_area(ring: np.ndarray, box: tuple[float, float, float, float]) -> float:
    x0, y0, x1, y1 = box
    for axis, bound, below in ((0, x0, False), (0, x1, True), (1, y0, False), (1, y1, True)):
        ring = _clip(ring, axis, bound, below)
    return abs(signed_area(ring))


def overlap_area(polygon: Polygon, box: tuple[float, float, float, float]) -> float:
    """Area shared by the polygon's interior and the axis-aligned box ``(x0, y0, x1, y1)``
    (clipping each ring against the convex box: exact for simple rings)."""
    return _clipped_area(polygon.exterior, box) - sum(_clipped_area(h, box) for h in polygon.holes)


def blocked_mask(polygon: Polygon, rows: int, cols: int) -> np.ndarray:
    """``[rows, cols + 2]``: cell ``(r, c)`` for ``c`` in ``-1 .. cols`` (index ``c + 1``) whose unit
    square shares interior with ``polygon`` (in grid units). A square whose centre is farther than
    half its diagonal from every edge is wholly inside or outside; only the others are clipped."""
    centres = grid_centres(rows, cols + 2) - [1.0, 0.0]  # columns -1 .. cols
    far = _distance_to_rings(polygon, centres) > math.sqrt(0.5) + INSIDE_TOLERANCE
    blocked = far & centres_inside(polygon, centres)
    for k in np.flatnonzero(~far):
        x, y = centres[k] - 0.5
        blocked[k] = overlap_area(polygon, (x, y, x + 1.0, y + 1.0)) > OVERLAP_TOLERANCE
    return blocked.reshape(rows, cols + 2)
