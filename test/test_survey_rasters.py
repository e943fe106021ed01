"""Environment priors from survey rasters (docs/survey-data.md): GeoTIFF, classified raster,
npy; orientation; every bad raster refused with the key named (exit 2, no traceback)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rasterio
import yaml
from rasterio.transform import Affine

from search_planner.model.scenario import ScenarioError, load_scenario

PAPER_YAML = Path(__file__).resolve().parents[1] / "search_planner" / "scenarios" / "paper.yaml"
UTM19N = "EPSG:32619"
WEST, NORTH = 500000.0, 4_700_100.0  # north-west corner of the test rasters


def from_origin(west: float, north: float, xsize: float, ysize: float) -> Affine:
    """A north-up transform: top-left corner (west, north), pixels xsize wide and ysize high."""
    return Affine(xsize, 0.0, west, 0.0, -ysize, north)


def write_tif(path: Path, bands: np.ndarray, transform=None, crs=UTM19N, nodata=None, dtype="float64") -> Path:
    """``bands [count, height, width]`` as a GeoTIFF; row 0 is the north edge, as in any north-up raster."""
    bands = np.asarray(bands)
    with rasterio.open(path, "w", driver="GTiff", width=bands.shape[2], height=bands.shape[1], count=bands.shape[0],
                       dtype=dtype, crs=crs, transform=transform or from_origin(WEST, NORTH, 10.0, 10.0),
                       nodata=nodata) as dataset:
        dataset.write(bands.astype(dtype))
    return path


def paper_without_regions() -> dict:
    doc = yaml.safe_load(PAPER_YAML.read_text())
    for key in ("regions", "layout"):
        doc.pop(key)
    doc["grid"] = {"frame_id": "map"}
    return doc


def write_scenario(folder: Path, doc: dict, name: str = "survey.yaml") -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(doc))
    return path


def cli(*argv):
    return subprocess.run([sys.executable, "-m", "search_planner", *argv], capture_output=True, text=True, timeout=120)


def without_seconds(text: str) -> dict:
    out = json.loads(text)
    out.pop("seconds", None)
    return out


def test_geotiff_reproduces_the_paper_scenario(tmp_path):
    paper = load_scenario("paper")
    grid_order = paper.env_prior.reshape(paper.rows, paper.cols, paper.n_env)
    raster = np.moveaxis(grid_order[::-1], -1, 0)  # north-up: raster row 0 is grid row 9
    (tmp_path / "priors").mkdir()
    write_tif(tmp_path / "priors" / "paper.tif", raster)
    doc = paper_without_regions()
    doc["environment_prior"] = {"geotiff": "priors/paper.tif"}  # relative to the scenario file
    scenario_path = write_scenario(tmp_path, doc)

    survey = load_scenario(scenario_path)
    assert (survey.rows, survey.cols, survey.resolution) == (10, 10, 10.0)
    assert survey.crs_origin == (WEST, NORTH - 100.0) and survey.origin == (0.0, 0.0)
    assert np.array_equal(survey.env_prior, paper.env_prior)

    elsewhere = tmp_path / "run"
    elsewhere.mkdir()
    def both(*argv):
        a = cli(*argv[:1], "paper", *argv[1:], "--json")
        b = subprocess.run([sys.executable, "-m", "search_planner", argv[0], str(scenario_path), *argv[1:], "--json"],
                           capture_output=True, text=True, timeout=120, cwd=elsewhere)
        assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
        return without_seconds(a.stdout), without_seconds(b.stdout)

    a, b = both("inspect")
    assert a == b
    for vehicle in ("search", "characterization", "combined"):
        a, b = both("plan", "--vehicle", vehicle)
        assert a == b, vehicle


def test_orientation_with_an_asymmetric_raster(tmp_path):
    # 2 rows x 3 cols, 2 environments. Raster row 0 is the NORTH edge: only its east cell is sand.
    sand = np.array([[0.0, 0.0, 1.0],   # raster row 0 (north)
                     [0.25, 0.0, 0.0]])  # raster row 1 (south)
    write_tif(tmp_path / "p.tif", np.stack([1.0 - sand, sand]), from_origin(WEST, NORTH, 5.0, 5.0))
    doc = yaml.safe_load((PAPER_YAML.parent / "small.yaml").read_text())
    for key in ("regions", "layout"):
        doc.pop(key)
    doc["grid"] = {"rows": 2, "resolution": 5.0}  # agrees with the raster
    doc["missions"] = {v: {"budget": 4} for v in ("search", "characterization", "combined")}
    doc["environment_prior"] = {"geotiff": "p.tif"}
    s = load_scenario(write_scenario(tmp_path, doc))
    p = s.env_prior.reshape(2, 3, 2)
    # grid row 0 is at the origin (south): raster row 1; grid row 1 is raster row 0
    assert p[1, 2].tolist() == [0.0, 1.0] and p[0, 0].tolist() == [0.75, 0.25]
    assert p[0, 2].tolist() == [1.0, 0.0] and p[1, 0].tolist() == [1.0, 0.0]
    # the south-west corner of the raster is the grid origin in the CRS
    assert s.crs_origin == (WEST, NORTH - 10.0)
    assert s.region_names == ("p1", "p2", "p2", "p2", "p2", "p3")  # one label per distinct prior
    assert s.region_names[3] == s.region_names[4]


def test_classified_raster_with_confusion_and_base_rate(tmp_path):
    classes = np.array([[[0, 1], [1, 1]]])  # raster row 0 north
    write_tif(tmp_path / "c.tif", classes, dtype="uint8")
    doc = paper_without_regions()
    doc["environments"] = doc["environments"][:2]
    doc["environment_sensor"] = {"accuracy": [0.9, 0.8]}
    doc["missions"] = {v: {"budget": 4} for v in ("search", "characterization", "combined")}
    doc["environment_prior"] = {"classes": "c.tif", "confusion": [[0.8, 0.1], [0.2, 0.9]], "base_rate": [0.3, 0.7]}
    s = load_scenario(write_scenario(tmp_path, doc))
    # Bayes by hand: class 0: (0.8*0.3, 0.1*0.7) / 0.31; class 1: (0.2*0.3, 0.9*0.7) / 0.69
    c0, c1 = [0.24 / 0.31, 0.07 / 0.31], [0.06 / 0.69, 0.63 / 0.69]
    np.testing.assert_allclose(s.env_prior, [c1, c1, c0, c1], rtol=1e-12)  # grid row 0 = raster row 1
    assert s.region_names == ("c1", "c1", "c0", "c1")
    doc["environment_prior"].pop("base_rate")  # default uniform: class 0 -> (0.8, 0.1) / 0.9
    s = load_scenario(write_scenario(tmp_path, doc))
    np.testing.assert_allclose(s.env_prior[2], [0.8 / 0.9, 0.1 / 0.9], rtol=1e-12)


def test_npy_prior_is_in_grid_order(tmp_path):
    prior = np.array([[[0.5, 0.5], [1.0, 0.0]], [[0.5, 0.5], [0.2, 0.8]], [[0.0, 1.0], [0.0, 1.0]]])  # [3, 2, 2]
    np.save(tmp_path / "p.npy", prior)
    doc = yaml.safe_load((PAPER_YAML.parent / "small.yaml").read_text())
    for key in ("regions", "layout"):
        doc.pop(key)
    doc["grid"] = {"resolution": 5.0, "origin": [100.0, 200.0]}
    doc["environment_prior"] = {"npy": "p.npy"}
    s = load_scenario(write_scenario(tmp_path, doc))
    assert (s.rows, s.cols, s.origin, s.crs) == (3, 2, (100.0, 200.0), None)
    assert np.array_equal(s.env_prior, prior.reshape(6, 2))
    assert s.region_names == ("p1", "p2", "p1", "p3", "p4", "p4")
    np.save(tmp_path / "p.npy", prior * 0.5)
    doc["environment_prior"]["normalise"] = True
    assert np.array_equal(load_scenario(write_scenario(tmp_path, doc)).env_prior, prior.reshape(6, 2))


def test_normalise_divides_by_the_band_sum(tmp_path):
    write_tif(tmp_path / "p.tif", np.array([[[2.0]], [[1.0]], [[1.0]]]) / 5.0)  # sums to 0.8
    doc = paper_without_regions()
    doc["missions"] = {v: {"budget": 2} for v in ("search", "characterization", "combined")}
    doc["environment_prior"] = {"geotiff": "p.tif", "normalise": True}
    s = load_scenario(write_scenario(tmp_path, doc))
    np.testing.assert_allclose(s.env_prior, [[0.5, 0.25, 0.25]], rtol=1e-12)


def test_grid_crs_and_raster_crs_must_agree(tmp_path):
    write_tif(tmp_path / "p.tif", np.ones((3, 1, 1)) / 3)
    doc = paper_without_regions()
    doc["missions"] = {v: {"budget": 2} for v in ("search", "characterization", "combined")}
    doc["environment_prior"] = {"geotiff": "p.tif"}
    doc["grid"]["crs"] = 32619  # the same CRS as an EPSG integer
    assert load_scenario(write_scenario(tmp_path, doc)).rows == 1
    doc["grid"]["crs"] = "EPSG:32618"
    with pytest.raises(ScenarioError, match=r"grid.crs = 'EPSG:32618': disagrees with the CRS"):
        load_scenario(write_scenario(tmp_path, doc))


THREE = np.ones((3, 2, 2)) / 3


def _bad_cases():
    rotated = Affine(10.0, 1.0, WEST, 0.0, -10.0, NORTH)
    values = THREE.copy()
    values[0, 1, 0], values[1, 1, 0] = 1.2, -0.2 + 1 / 3  # sums still 1, one value > 1
    sums = THREE.copy()
    sums[2, 0, 1] += 1e-5
    nan = THREE.copy()
    nan[1, 0, 0] = np.nan
    return [
        ("missing file", None, {}, "environment_prior.geotiff", "no such file"),
        ("band count", np.ones((2, 2, 2)) / 2, {}, "environment_prior.geotiff", "has 2 bands"),
        ("value outside [0, 1]", values, {}, "environment_prior.geotiff", "outside [0, 1]"),
        ("bands not summing to 1", sums, {}, "environment_prior.geotiff", "normalise: true"),
        ("nan", nan, {}, "environment_prior.geotiff", "not a finite number"),
        ("non-square pixels", THREE, {"transform": from_origin(WEST, NORTH, 10.0, 5.0)},
         "environment_prior.geotiff", "non-square pixels"),
        ("rotated transform", THREE, {"transform": rotated}, "environment_prior.geotiff", "rotated"),
        ("south-up", THREE, {"transform": Affine(10.0, 0.0, WEST, 0.0, 10.0, NORTH)},
         "environment_prior.geotiff", "not north-up"),
        ("no georeferencing", THREE, {"transform": Affine.identity(), "crs": None},
         "environment_prior.geotiff", "no georeferencing"),
        ("geographic CRS", THREE, {"crs": "EPSG:4326", "transform": from_origin(-69.0, 42.0, 1e-4, 1e-4)},
         "environment_prior", "geographic"),
        ("CRS in feet", THREE, {"crs": "EPSG:2263", "transform": from_origin(980000.0, 200100.0, 10.0, 10.0)},
         "environment_prior", "has axes in US survey foot, not metres"),
    ]


@pytest.mark.parametrize(("case", "bands", "options", "key", "reason"), _bad_cases(), ids=[c[0] for c in _bad_cases()])
def test_bad_rasters_are_refused_with_the_key(tmp_path, case, bands, options, key, reason):
    if bands is not None:
        write_tif(tmp_path / "p.tif", bands, **options)
    doc = paper_without_regions()
    doc["missions"] = {v: {"budget": 2} for v in ("search", "characterization", "combined")}
    doc["environment_prior"] = {"geotiff": "p.tif"}
    run = cli("inspect", str(write_scenario(tmp_path, doc)), "--json")
    assert run.returncode == 2 and run.stdout == ""
    assert "Traceback" not in run.stderr and len(run.stderr.strip().splitlines()) == 1
    assert f"{key} = 'p.tif'" in run.stderr and reason in run.stderr, run.stderr


def _scenario_with(tmp_path, prior: dict, **grid) -> Path:
    doc = paper_without_regions()
    doc["missions"] = {v: {"budget": 2} for v in ("search", "characterization", "combined")}
    doc["environment_prior"] = prior
    doc["grid"].update(grid)
    return write_scenario(tmp_path, doc)


IDENTITY = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]


@pytest.mark.parametrize(("prior", "grid", "shown"), [
    ({"classes": "c.tif", "confusion": [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]]}, {}, "class 2 at raster row 0, col 1"),
    ({"classes": "c.tif", "confusion": [[0.5, 0.5], [0.5, 0.5]]}, {}, "environment_prior.confusion"),
    ({"classes": "c.tif", "confusion": [[0.5, 0.5, 0.6], [0.5, 0.5, 0.5]]}, {}, "environment_prior.confusion[*][2]"),
    ({"classes": "c.tif", "confusion": [[1, 1, 1], [0, 0, 0], [0, 0, 0]]}, {}, "class 1 occurs but has probability 0"),
    ({"geotiff": "c.tif"}, {}, "has 1 bands"),
    ({"classes": "c.tif", "confusion": IDENTITY}, {"rows": 3}, "grid.rows = 3: disagrees"),
    ({"classes": "c.tif", "confusion": IDENTITY}, {"resolution": 5.0},
     "grid.resolution = 5.0: disagrees"),
    ({"classes": "c.tif", "confusion": [[1, 1, 1]], "geotiff": "c.tif"}, {}, "exactly one of 'geotiff'"),
    ({"npy": "missing.npy"}, {}, "environment_prior.npy = 'missing.npy': no such file"),
    ({"npy": "two.npz"}, {}, "environment_prior.npy = 'two.npz': is an .npz archive"),
    ({"npy": "."}, {}, "environment_prior.npy = '.': is a directory"),
    ({"geotiff": "."}, {}, "environment_prior.geotiff = '.': is a directory"),
])
def test_bad_classified_rasters_and_forms(tmp_path, prior, grid, shown):
    write_tif(tmp_path / "c.tif", np.array([[[0, 2], [1, 0]]]), dtype="uint8")
    np.savez(tmp_path / "two.npz", a=np.ones((2, 2, 3)) / 3)
    run = cli("plan", str(_scenario_with(tmp_path, prior, **grid)), "--json")
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert shown in run.stderr, run.stderr


def test_exactly_one_form_of_the_prior(tmp_path):
    doc = yaml.safe_load(PAPER_YAML.read_text())
    doc["environment_prior"] = {"npy": "p.npy"}
    with pytest.raises(ScenarioError, match="regions: give either environment_prior or regions \\+ layout"):
        load_scenario(write_scenario(tmp_path, doc))
    doc.pop("environment_prior")
    doc.pop("regions")
    with pytest.raises(ScenarioError, match="regions: required key is missing"):
        load_scenario(write_scenario(tmp_path, doc))


def test_grid_origin_must_agree_with_the_raster(tmp_path):
    write_tif(tmp_path / "p.tif", np.ones((3, 1, 1)) / 3)  # one 10 m pixel, north-west corner (WEST, NORTH)
    doc = paper_without_regions()
    doc["missions"] = {v: {"budget": 2} for v in ("search", "characterization", "combined")}
    doc["environment_prior"] = {"geotiff": "p.tif"}
    doc["grid"]["origin"] = [WEST, NORTH - 10.0]  # its south-west corner
    assert load_scenario(write_scenario(tmp_path, doc)).crs_origin == (WEST, NORTH - 10.0)
    doc["grid"]["origin"] = [WEST, NORTH]  # the north-west corner is not the origin
    with pytest.raises(ScenarioError, match=r"grid.origin = \[500000.0, 4700100.0\]: disagrees"):
        load_scenario(write_scenario(tmp_path, doc))
