"""Writes the packaged ``survey_box`` scenario's prior, ``survey_box_prior.tif``, and its figure
``docs/figures/survey_box.png``, and prints its ``area`` and ``no_go`` polygons in map coordinates
(docs/scenarios.md "survey_box"). Run from anywhere:

    python search_planner/scenarios/make_survey_box.py

The box: 100 x 100 cells of 25 m rotated 30 degrees about its origin (UTM 19N 500000 E, 4700000 N), an
irregular convex area (so every row is one run), a no-go zone cutting into its east edge, and a
north-up GeoTIFF of the paper's five region distributions (50 m pixels) whose pixels more than 100 m
outside the area are nodata.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CRS = "EPSG:32619"
ORIGIN = (500000.0, 4700000.0)  # the grid's origin (its south-west corner before the rotation), CRS metres
RESOLUTION, ROTATION, ROWS, COLS = 25.0, 30.0, 100, 100
PIXEL = 50.0
REGIONS = [[1.00, 0.00, 0.00], [0.15, 0.20, 0.65], [0.40, 0.30, 0.30], [0.15, 0.80, 0.05], [0.05, 0.05, 0.90]]
# in grid units (cells along the columns, the rows): a convex, irregular outline, and the no-go zone over
# the east edge between rows 40 and 56 (it reaches past the grid's east side, so no row is split)
AREA_CELLS = [(6.3, 4.2), (58.7, 1.6), (93.4, 9.8), (97.2, 44.6), (91.3, 79.4), (71.6, 96.1), (29.8, 97.3),
              (7.9, 85.2), (2.6, 49.7)]
NO_GO_CELLS = [(84.6, 40.3), (104.0, 38.0), (104.0, 58.0), (88.2, 55.7), (82.9, 48.1)]


def to_map(points_uv: list[tuple[float, float]]) -> list[list[float]]:
    """Grid units to map coordinates (metres from the origin, the grid's rotation applied), to 0.1 m."""
    t = math.radians(ROTATION)
    out = []
    for u, v in points_uv:
        x, y = u * RESOLUTION, v * RESOLUTION
        out.append([round(math.cos(t) * x - math.sin(t) * y, 1), round(math.sin(t) * x + math.cos(t) * y, 1)])
    return out


def region(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Index 0..4 of the region at map points: bands across the box, bent by a long swell."""
    s = 0.8 * x + 0.6 * y + 260.0 * np.sin(y / 380.0) + 120.0 * np.cos(x / 270.0)
    return np.floor(s / 420.0).astype(int) % len(REGIONS)


def write_prior(path: Path) -> None:
    import rasterio
    from matplotlib.path import Path as MplPath
    from rasterio.transform import Affine

    area = np.array(to_map(AREA_CELLS))
    west, south = np.floor(area.min(axis=0) / PIXEL) * PIXEL - 2 * PIXEL  # whole pixels from the origin
    east, north = area.max(axis=0) + 2 * PIXEL
    width, height = int(math.ceil((east - west) / PIXEL)), int(math.ceil((north - south) / PIXEL))
    north = south + height * PIXEL
    cx = west + (np.arange(width) + 0.5) * PIXEL
    cy = north - (np.arange(height) + 0.5) * PIXEL  # raster row 0 is the north edge
    x, y = np.meshgrid(cx, cy)
    points = np.column_stack([x.ravel(), y.ravel()])
    outline = MplPath(np.vstack([area, area[:1]]), closed=True)
    near = outline.contains_points(points, radius=2 * PIXEL) | outline.contains_points(points, radius=-2 * PIXEL)
    bands = np.asarray(REGIONS, dtype=np.float32)[region(x, y)]  # [height, width, 3]
    bands[~near.reshape(height, width)] = -1.0
    transform = Affine(PIXEL, 0.0, ORIGIN[0] + west, 0.0, -PIXEL, ORIGIN[1] + north)
    with rasterio.open(path, "w", driver="GTiff", width=width, height=height, count=3, dtype="float32", crs=CRS,
                       transform=transform, nodata=-1.0, compress="deflate") as dataset:
        dataset.write(np.moveaxis(bands, -1, 0))


def write_figure(path: Path) -> None:
    """The packaged scenario in grid axes: the prior (non-survey cells pale, blocked cells grey), the
    area outline, the no-go zone, and the search mission's start and recovery cells."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from search_planner.evaluation.figures import draw_survey_area, environment_image
    from search_planner.model.lane_geometry import EAST, WEST
    from search_planner.model.scenario import load_scenario

    s = load_scenario("survey_box")
    g = s.geometry
    image = environment_image(s, s.env_prior)
    image[~g.survey] = 0.5 + 0.5 * image[~g.survey]
    image[g.blocked_grid()] = 0.35
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    ax.imshow(image, origin="lower", extent=(-0.5, s.cols - 0.5, -0.5, s.rows - 0.5))
    draw_survey_area(ax, s)
    first, last = g.run_rows
    for side, colour in ((WEST, "black"), (EAST, "dimgrey")):
        edge = [g.edge_col(r, side) for r in range(first, last + 1)]
        ax.plot(edge, range(first, last + 1), ".", ms=1.5, color=colour)
    mission = s.mission("search")
    ax.plot(g.edge_col(mission.start_row, WEST), mission.start_row, "o", color="blue", label="search start")
    ax.plot(mission.end[1], mission.end[0], "s", color="blue", label="search recovery")
    ax.set_xlim(-1.5, s.cols + 0.5)
    ax.set_ylim(-0.5, s.rows - 0.5)
    ax.set_xlabel("column (along the lanes, 30 degrees from east)")
    ax.set_ylabel("row")
    ax.legend(loc="lower right", fontsize=7)
    ax.set_title(f"survey_box: {int(g.survey.sum())} survey cells, runs on rows {first}..{last}, "
                 f"{int(g.blocked_grid().sum())} blocked\nprior colours mix w1, w2, w3; pale: not surveyed; "
                 "dots: edge cells", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    write_prior(HERE / "survey_box_prior.tif")
    write_figure(HERE.parents[1] / "docs" / "figures" / "survey_box.png")
    print("area:", {"exterior": to_map(AREA_CELLS)})
    print("no_go:", [{"exterior": to_map(NO_GO_CELLS)}])
