"""Survey-area polygons (docs/survey-areas.md): validity, centres inside, square-polygon overlap
(hand-worked areas, and the blocked mask against brute-force sampling on a rotated grid)."""

import math

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from search_planner.model.survey_area import (
    Polygon,
    blocked_mask,
    cell_centres,
    centres_inside,
    grid_units,
    overlap_area,
    polygon_problem,
)

TRIANGLE = Polygon.from_points([[0, 0], [2, 0], [0, 2]])
FRAME = Polygon.from_points([[0, 0], [4, 0], [4, 4], [0, 4]], [[[1, 1], [3, 1], [3, 3], [1, 3]]])
L_SHAPE = Polygon.from_points([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]])


@pytest.mark.parametrize(("polygon", "box", "area"), [
    (TRIANGLE, (0, 0, 1, 1), 1.0),  # the hypotenuse x + y = 2 passes through (1, 1): the box is inside
    (TRIANGLE, (1, 0, 2, 1), 0.5),  # integral of (2 - x) over x in [1, 2]
    (TRIANGLE, (1, 1, 2, 2), 0.0),  # touches at the corner (1, 1) only
    (TRIANGLE, (2, 0, 3, 1), 0.0),  # touches at the vertex (2, 0)
    (TRIANGLE, (-1, 0, 0, 1), 0.0),  # shares the edge x = 0
    (FRAME, (0.5, 0.5, 1.5, 1.5), 0.75),  # a quarter of the box is in the hole
    (FRAME, (1.5, 1.5, 2.5, 2.5), 0.0),  # wholly in the hole
    (L_SHAPE, (0.5, 0.5, 1.5, 1.5), 0.75),  # the notch [1, 1.5]^2 is outside
    (L_SHAPE, (1.0, 1.0, 2.0, 2.0), 0.0),  # the notch itself, touching the L along two edges
])
def test_overlap_area_by_hand(polygon, box, area):
    assert overlap_area(polygon, box) == pytest.approx(area, abs=1e-12)


@pytest.mark.parametrize(("points", "holes", "ring", "reason"), [
    ([[0, 0], [1, 1], [0, 0]], [], "exterior", "fewer than 3 distinct points"),
    ([[0, 0], [1, 1], [2, 2], [0, 0]], [], "exterior", "zero area"),
    ([[0, 0], [2, 2], [2, 0], [0, 2]], [], "exterior", "self-intersecting: its edges 0 and 2 meet"),
    ([[0, 0], [4, 0], [4, 4], [2, 4], [2, 6], [2, 4], [0, 4]], [], "exterior", "self-intersecting"),  # a spike
    ([[0, 0], [4, 0], [2, 0], [2, 3]], [], "exterior", "self-intersecting"),  # doubles back along an edge
    ([[0, 0], [4, 0], [4, 4], [0, 4]], [[[5, 5], [6, 5], [6, 6]]], "holes[0]", "outside the exterior"),
    ([[0, 0], [4, 0], [4, 4], [0, 4]], [[[1, 1], [5, 1], [3, 3]]], "exterior", "meets edge 0 of holes[0]"),
    ([[0, 0], [4, 0], [4, 4], [0, 4]], [[[1, 1], [3, 1], [3, 3], [1, 3]], [[1.5, 1.5], [2, 1.5], [2, 2]]],
     "holes[1]", "inside holes[0]"),
])
def test_bad_polygons(points, holes, ring, reason):
    problem = polygon_problem(Polygon.from_points(points, holes))
    assert problem is not None and problem[0] == ring and reason in problem[1]


def test_good_polygons_and_closing_vertex():
    assert polygon_problem(FRAME) is None and polygon_problem(L_SHAPE) is None
    closed = Polygon.from_points([[0, 0], [2, 0], [0, 2], [0, 0]])
    assert polygon_problem(closed) is None and len(closed.exterior) == 3


def test_centres_inside_a_rotated_grid_by_hand():
    # 4 x 5 cells of 1 m rotated 90 degrees about (0, 0): the centre of (r, c) is map (-(r + 1/2), c + 1/2).
    # The triangle (0, 0), (0, 5), (-4, 5) holds the points with y >= -1.25 x: c + 1/2 >= 1.25 (r + 1/2),
    # i.e. c >= 1, 2, 3, 4 in rows 0..3.
    centres = cell_centres(4, 5, (0.0, 0.0), 1.0, 90.0)
    assert np.allclose(centres[1 * 5 + 2], [-1.5, 2.5])
    inside = centres_inside(Polygon.from_points([[0, 0], [0, 5], [-4, 5]]), centres).reshape(4, 5)
    expected = np.array([[0, 1, 1, 1, 1], [0, 0, 1, 1, 1], [0, 0, 0, 1, 1], [0, 0, 0, 0, 1]], dtype=bool)
    assert np.array_equal(inside, expected)


def test_centres_on_the_boundary_are_inside_the_area_and_outside_a_hole():
    points = np.array([[0.0, 2.0], [4.0, 4.0], [1.0, 2.0], [2.0, 2.0], [5.0, 2.0]])
    assert centres_inside(FRAME, points).tolist() == [True, True, True, False, False]


def test_grid_units_inverts_the_centre_formula():
    # origin (10, 20), 2 m cells, rotated 90: cell (1, 2) centre at u = 5, v = 3 -> map (10 - 3, 20 + 5)
    centre = cell_centres(2, 3, (10.0, 20.0), 2.0, 90.0)[1 * 3 + 2]
    assert np.allclose(centre, [7.0, 25.0])
    assert np.allclose(grid_units(centre[None], (10.0, 20.0), 2.0, 90.0), [[2.5, 1.5]])


def test_blocked_mask_against_sampling_on_a_rotated_grid():
    rng = np.random.default_rng(3)
    angles = np.sort(rng.uniform(0, 2 * math.pi, 9))
    radii = rng.uniform(1.5, 4.0, 9)
    star = np.column_stack([5.3 + radii * np.cos(angles), 4.1 + radii * np.sin(angles)])  # non-convex, map frame
    hole = np.array([[5.0, 3.9], [5.6, 3.9], [5.4, 4.6]])
    origin, res, rotation, rows, cols = (1.0, -2.0), 1.3, 30.0, 9, 8
    zone = Polygon.from_points(star, [hole])
    assert polygon_problem(zone) is None
    blocked = blocked_mask(zone.mapped(lambda p: grid_units(p, origin, res, rotation)), rows, cols)
    # sample 50 x 50 points inside each cell square, in the map frame, against matplotlib's point-in-path
    t = math.radians(rotation)
    s = (np.arange(50) + 0.5) / 50
    su, sv = np.meshgrid(s, s)
    outer, inner = MplPath(star), MplPath(hole)
    for r in range(rows):
        for c in range(-1, cols + 1):
            u, v = (c + su.ravel()) * res, (r + sv.ravel()) * res
            xy = np.column_stack([origin[0] + math.cos(t) * u - math.sin(t) * v,
                                  origin[1] + math.sin(t) * u + math.cos(t) * v])
            share = np.mean(outer.contains_points(xy) & ~inner.contains_points(xy))
            area = overlap_area(zone.mapped(lambda p: grid_units(p, origin, res, rotation)), (c, r, c + 1, r + 1))
            assert area == pytest.approx(share, abs=0.03)
            if share > 0.01 or share == 0.0 and area < 1e-3:
                assert blocked[r, c + 1] == (share > 0.0), (r, c, share, area)
    assert blocked.any() and not blocked.all()
