"""Scenario keys of survey areas (docs/survey-areas.md): grid.rotation, area, no_go, missions' end;
the survey and blocked masks and runs of hand-worked grids; every refusal names its key (exit 2)."""

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rasterio
import yaml
from rasterio.transform import Affine

from search_planner.io.geo import to_lonlat
from search_planner.model.lane_geometry import EAST, WEST
from search_planner.model.scenario import ScenarioError, load_scenario, parse_scenario

UTM19N = "EPSG:32619"
VEHICLES = ("search", "characterization", "combined")


def base(rows: int = 4, cols: int = 5, **grid) -> dict:
    return {"grid": {"rows": rows, "cols": cols, **grid}, "objects": {"max_count": 1},
            "environments": [{"detection": 0.9, "false_alarm": 0.1}, {"detection": 0.6, "false_alarm": 0.3}],
            "environment_sensor": {"accuracy": [0.9, 0.9]}, "regions": {"A": [0.5, 0.5]},
            "layout": [" ".join(["A"] * cols)] * rows, "missions": {v: {"budget": 20} for v in VEHICLES}}


def worked_example() -> dict:
    """docs/survey-areas.md "A worked example": 4 x 5 cells of 1 m rotated 90 degrees, a triangle area,
    a no-go square over the half of cell (1, 5) nearer row 2, recovery at (3, 5)."""
    doc = base(rotation=90)
    doc["area"] = {"exterior": [[0, 0], [0, 5], [-4, 5]]}
    doc["no_go"] = [{"exterior": [[-2, 5], [-1.5, 5], [-1.5, 6], [-2, 6]]}]
    for v in VEHICLES:
        doc["missions"][v]["end"] = {"row": 3, "col": 5}
    return doc


def test_worked_example_by_hand():
    s = parse_scenario(worked_example())
    g = s.geometry
    # centres inside the triangle: c >= 1, 2, 3, 4 in rows 0..3; row 1's east edge (1, 5) is blocked, so
    # the run gives up (1, 4), which becomes its edge cell
    assert np.array_equal(g.survey, np.array([[0, 1, 1, 1, 1], [0, 0, 1, 1, 0], [0, 0, 0, 1, 1], [0, 0, 0, 0, 1]],
                                             dtype=bool))
    blocked = np.zeros((4, 7), dtype=bool)
    blocked[1, 5 + 1] = True  # only (1, 5): its neighbours (2, 5), (1, 4), (2, 4) only touch the zone
    assert np.array_equal(g.blocked, blocked)
    assert [g.edge_col(r, WEST) for r in range(4)] == [0, 1, 2, 3]
    assert [g.edge_col(r, EAST) for r in range(4)] == [5, 4, 5, 5]
    # east, row 0 -> 1: e' = 4 < e = 5, so across to (1, 5) then along; (1, 5) is blocked: along row 0 instead
    assert g.step_route(0, 1, EAST) == [(0, 4), (1, 4)]
    assert g.step_route(1, 2, EAST) == [(2, 4), (2, 5)]
    assert g.step_route(0, 1, WEST) == [(1, 0), (1, 1)]
    assert g.transit_route(0, 3, WEST) == [(1, 0), (1, 1), (2, 1), (2, 2), (3, 2), (3, 3)]
    assert g.transit_route(0, 3, EAST) == [(0, 4), (1, 4), (2, 4), (2, 5), (3, 5)]
    assert g.uturn_route(0, WEST) == [(1, 0), (1, 1), (1, 0), (0, 0)]
    assert g.recovery_route((1, 2), (3, 5)) == [(2, 2), (3, 2), (3, 3), (3, 4), (3, 5)]
    assert s.mission("search").end == (3, 5) and s.rotation == 90.0
    assert np.allclose(s.cell_centre(0, 0), (-0.5, 0.5)) and s.cell_of(-3.2, 4.9) == (3, 4)


def test_whole_grid_keeps_lanes_none():
    assert parse_scenario(base()).lanes is None
    assert load_scenario("paper").lanes is None and load_scenario("paper").survey_area is None
    doc = base(rotation=30)
    assert parse_scenario(doc).lanes is None and parse_scenario(doc).geometry.is_full
    doc = base()
    doc["area"] = {"exterior": [[-1, -1], [6, -1], [6, 5], [-1, 5]]}  # holds every centre
    assert parse_scenario(doc).lanes is None


def test_a_hole_in_the_area_at_the_end_of_a_row():
    doc = base()
    doc["area"] = {"exterior": [[0, 0], [6, 0], [6, 4], [0, 4]], "holes": [[[3, 1], [5.5, 1], [5.5, 2], [3, 2]]]}
    g = parse_scenario(doc).geometry  # row 1's centres (3.5, 1.5), (4.5, 1.5) lie in the hole
    assert g.run_start.tolist() == [0, 0, 0, 0] and g.run_end.tolist() == [4, 2, 4, 4]


def test_geojson_area_matches_the_same_polygon_inline(tmp_path):
    origin = (500000.0, 4700000.0)
    ring = np.array([[1.0, 0.2], [4.6, 0.2], [4.6, 3.8], [1.0, 3.8]])  # map frame
    lon, lat = to_lonlat(UTM19N, ring[:, 0] + origin[0], ring[:, 1] + origin[1])
    feature = {"type": "Feature", "properties": {},
               "geometry": {"type": "MultiPolygon", "coordinates": [[np.column_stack([lon, lat]).tolist()]]}}
    (tmp_path / "area.geojson").write_text(json.dumps(feature))
    doc = base(origin=list(origin), crs=UTM19N)
    doc["area"] = {"geojson": "area.geojson"}
    from_file = parse_scenario(doc, base_dir=tmp_path).geometry
    # centres x = c + 1/2 inside 1.0 .. 4.6 for c = 1..4; every row's centre y = r + 1/2 inside 0.2 .. 3.8
    assert from_file.run_start.tolist() == [1, 1, 1, 1] and from_file.run_end.tolist() == [4, 4, 4, 4]
    doc["area"] = {"exterior": ring.tolist()}
    assert np.array_equal(parse_scenario(doc).geometry.survey, from_file.survey)


def write_tif(path: Path, bands: np.ndarray, west: float, north: float, nodata=None) -> Path:
    with rasterio.open(path, "w", driver="GTiff", width=bands.shape[2], height=bands.shape[1], count=bands.shape[0],
                       dtype="float64", crs=UTM19N, transform=Affine(10.0, 0.0, west, 0.0, -10.0, north),
                       nodata=nodata) as dataset:
        dataset.write(bands)
    return path


def raster_doc(tif: str, **grid) -> dict:
    doc = base(**grid)
    for key in ("regions", "layout"):
        doc.pop(key)
    if not grid:
        doc["grid"] = {}
    doc["environment_prior"] = {"geotiff": tif}
    return doc


def test_nodata_pixels_are_non_survey_cells(tmp_path):
    bands = np.full((2, 2, 3), 0.5)
    bands[:, 0, 2] = -9999.0  # raster row 0 = grid row 1, col 2: the north-east corner
    bands[0, 1, 0], bands[1, 1, 0] = 0.2, 0.8
    write_tif(tmp_path / "p.tif", bands, 500000.0, 4700020.0, nodata=-9999.0)
    s = parse_scenario(raster_doc("p.tif"), base_dir=tmp_path)
    assert np.array_equal(s.geometry.survey, [[True, True, True], [True, True, False]])
    assert np.allclose(s.env_prior[1 * 3 + 2], [0.5, 0.5]) and s.region_names[1 * 3 + 2] == "nodata"
    assert np.allclose(s.env_prior[0], [0.2, 0.8]) and s.region_names[0] == "p1"


def test_rotated_grid_samples_the_pixel_at_each_centre(tmp_path):
    # raster: 4 x 4 pixels of 10 m, E 500000..500040, N 4700000..4700040; pixel (R, C) holds [v, 1 - v],
    # v = (4R + C + 1) / 20; pixel (R 0, C 3) is nodata
    bands = np.zeros((2, 4, 4))
    for r in range(4):
        for c in range(4):
            bands[:, r, c] = [(4 * r + c + 1) / 20, 1 - (4 * r + c + 1) / 20]
    bands[:, 0, 3] = -1.0
    write_tif(tmp_path / "p.tif", bands, 500000.0, 4700040.0, nodata=-1.0)
    # grid 2 x 5 of 10 m at the raster's south-east corner, rotated 90: centre of (r, c) at
    # E = 500040 - 10 (r + 1/2), N = 4700000 + 10 (c + 1/2): pixel column 3 - r, raster row 3 - c
    doc = raster_doc("p.tif", rows=2, cols=5, resolution=10.0, origin=[500040.0, 4700000.0], rotation=90,
                     crs=UTM19N)
    s = parse_scenario(doc, base_dir=tmp_path)
    prior = s.env_prior.reshape(2, 5, 2)
    assert prior[1, 1, 0] == pytest.approx((4 * 2 + 2 + 1) / 20)  # pixel (R 2, C 2)
    assert prior[0, 0, 0] == pytest.approx((4 * 3 + 3 + 1) / 20)  # pixel (R 3, C 3)
    # (0, 3) lands on the nodata pixel (R 0, C 3); column 4's centres (N 4700045) are north of the raster
    assert np.array_equal(s.geometry.survey, [[1, 1, 1, 0, 0], [1, 1, 1, 1, 0]])
    assert np.allclose(prior[0, 3], [0.5, 0.5]) and np.allclose(prior[1, 4], [0.5, 0.5])


def test_rotated_grid_over_a_raster_must_be_given_in_full(tmp_path):
    write_tif(tmp_path / "p.tif", np.full((2, 2, 2), 0.5), 500000.0, 4700020.0)
    doc = raster_doc("p.tif", rows=2, cols=2, resolution=10.0, rotation=30)
    with pytest.raises(ScenarioError, match=r"^grid.origin: required key is missing \(a rotated grid"):
        parse_scenario(doc, base_dir=tmp_path)


def test_rotated_grid_over_a_raster_in_another_crs_is_refused(tmp_path):
    write_tif(tmp_path / "p.tif", np.full((2, 2, 2), 0.5), 500000.0, 4700020.0)
    doc = raster_doc("p.tif", rows=2, cols=2, resolution=10.0, origin=[500000.0, 4700000.0], rotation=30,
                     crs="EPSG:32618")
    with pytest.raises(ScenarioError, match=r"^grid.crs = 'EPSG:32618': disagrees with the CRS of the "
                                            r"environment_prior raster 'p.tif'"):
        parse_scenario(doc, base_dir=tmp_path)


def cli(*argv):
    return subprocess.run([sys.executable, "-m", "search_planner", *argv], capture_output=True, text=True, timeout=120)


def with_keys(doc: dict, **changes) -> dict:
    doc = copy.deepcopy(doc)
    for key, value in changes.items():
        node = doc
        *path, last = key.split("__")
        for part in path:
            node = node[part]
        node[last] = value
    return doc


U_SHAPE = [[0, 0], [5, 0], [5, 4], [3, 4], [3, 2], [2, 2], [2, 4], [0, 4]]  # rows 2, 3: columns 0..1 and 3..4
STAIRS = [[0, 0], [1, 0], [1, 1], [5, 1], [5, 2], [3, 2], [3, 1.05], [0, 1.05]]  # row 0: col 0; row 1: 3..4


def square(x: float, y: float, side: float = 0.6) -> dict:
    return {"exterior": [[x, y], [x + side, y], [x + side, y + side], [x, y + side]]}


REFUSED = [
    ("two points", with_keys(base(), area={"exterior": [[0, 0], [1, 1]]}), "area.exterior = ",
     "must have at least 3 entries"),
    ("two distinct points", with_keys(base(), area={"exterior": [[0, 0], [1, 1], [0, 0]]}),
     "area.exterior = [[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]]: ", "fewer than 3 distinct points"),
    ("self-intersecting", with_keys(base(), area={"exterior": [[0, 0], [2, 2], [2, 0], [0, 2]]}),
     "area.exterior = ", "self-intersecting"),
    ("empty", with_keys(base(), area={"exterior": [[0, 0], [1, 1], [2, 2]]}), "area.exterior = ", "zero area"),
    ("bad no-go hole", with_keys(base(), no_go=[square(0.2, 0.2), {"exterior": [[0, 0], [1, 0], [1, 1]],
                                                                   "holes": [[[3, 3], [4, 3], [4, 4]]]}]),
     "no_go[1].holes[0] = ", "outside the exterior"),
    ("outside the grid", with_keys(base(), area={"exterior": [[10, 10], [12, 10], [12, 12]]}), "area: ",
     "no survey cell"),
    ("two runs (area)", with_keys(base(), area={"exterior": U_SHAPE}), "area: ", "row 2 has two runs"),
    ("two runs (no-go)", with_keys(base(), no_go=[square(2.2, 1.2)]), "no_go[0]: ", "row 1 has two runs"),
    ("gap", with_keys(base(), no_go=[{"exterior": [[-2, 1.1], [7, 1.1], [7, 1.9], [-2, 1.9]]}]), "no_go[0]: ",
     "row 1 has no survey cell between rows 0 and 3"),
    ("start row without a run", with_keys(base(), area={"exterior": [[0, 1], [5, 1], [5, 4], [0, 4]]}),
     "missions.search.start.row = 0: ", "row 0 has no survey cell (the rows with survey cells are 1..3)"),
    ("blocked edge path", with_keys(base(rows=2), area={"exterior": STAIRS}, no_go=[square(3.2, 0.2),
                                                                                   square(1.2, 1.2)]),
     "no_go[1]: ", "the edge path on the east side between rows 0 and 1 crosses a blocked cell in both rows"),
    ("blocked end", with_keys(worked_example(), missions__search__end={"row": 1, "col": 5}),
     "missions.search.end = {'row': 1, 'col': 5}: ", "blocked"),
    ("unreachable end", with_keys(base(rows=5), area={"exterior": [[0, 0], [3, 0], [3, 5], [0, 5]]},
                                  no_go=[square(5.2, 1.2), square(4.2, 2.2), square(5.2, 3.2)],
                                  missions__search__end={"row": 2, "col": 5}),
     "missions.search.end = {'row': 2, 'col': 5}: ", "unreachable from the start edge cell (0, -1)"),
    ("end off the grid", with_keys(base(), missions__combined__end={"row": 0, "col": 6}),
     "missions.combined.end.col = 6: ", "must be <= grid.cols = 5"),
    ("end below -1", with_keys(base(), missions__combined__end={"row": 0, "col": -2}),
     "missions.combined.end.col = -2: ", "must be >= -1"),
    ("geojson without a crs", with_keys(base(), area={"geojson": "area.geojson"}), "area.geojson = 'area.geojson': ",
     "needs grid.crs"),
    ("neither form", with_keys(base(), area={"points": [[0, 0], [1, 0], [1, 1]]}), "area = ",
     "exactly one of 'exterior' (and 'holes') or 'geojson'"),
    ("rotation out of range", with_keys(base(), grid__rotation=400), "grid.rotation = 400: ", "must be in [-360, 360]"),
]


@pytest.mark.parametrize(("case", "doc", "key", "reason"), REFUSED, ids=[c[0] for c in REFUSED])
def test_bad_geometry_is_refused_naming_the_key(tmp_path, case, doc, key, reason):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(doc))
    run = cli("inspect", str(path), "--json")
    assert run.returncode == 2 and run.stdout == "" and "Traceback" not in run.stderr
    assert run.stderr.count("\n") == 1, run.stderr
    message = run.stderr.removeprefix("search-planner: error: ")
    assert message.startswith(key) and reason in message, message


SQUARE_LONLAT = [[-69.0, 42.0], [-68.99, 42.0], [-68.99, 42.01], [-69.0, 42.0]]


@pytest.mark.parametrize(("content", "reason"), [
    ("{not json", "is not JSON"),
    (json.dumps({"type": "Feature", "geometry": {"type": "LineString", "coordinates": SQUARE_LONLAT}}),
     "has a LineString geometry: the area must be a Polygon"),
    (json.dumps({"type": "MultiPolygon", "coordinates": [[SQUARE_LONLAT], [SQUARE_LONLAT]]}),
     "is a MultiPolygon of 2 polygons"),
    (json.dumps({"type": "FeatureCollection", "features": []}), "is a FeatureCollection of 0 features"),
    (json.dumps({"type": "Polygon", "coordinates": [[["a", "b"], [1, 2], [3, 4]]]}), "not lists of [lon, lat] numbers"),
    # on the zone's central meridian: a straight line in UTM 19N too
    (json.dumps({"type": "Polygon", "coordinates": [[[-69.0, 42.0], [-69.0, 42.01], [-69.0, 42.02]]]}), "zero area"),
])
def test_bad_geojson_areas_are_refused(tmp_path, content, reason):
    (tmp_path / "a.geojson").write_text(content)
    doc = base(origin=[500000.0, 4700000.0], crs=UTM19N)
    doc["no_go"] = [{"geojson": "a.geojson"}]
    with pytest.raises(ScenarioError, match=r"^no_go\[0\]\.geojson = 'a.geojson': ") as error:
        parse_scenario(doc, base_dir=tmp_path)
    assert reason in str(error.value)
