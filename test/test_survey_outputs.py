"""Geographic outputs (docs/survey-data.md): plan/replay --geojson in WGS84 lon/lat, replay
--geotiff in the scenario's CRS, and the refusals without a CRS."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rasterio
import yaml
from pyproj import Transformer

from search_planner.io.bags import open_writer, typestore
from search_planner.model.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "search_planner" / "scenarios"
# UTM zone 19N: central meridian 69 W. With this origin the centres of grid column 0 lie at
# easting 500000, i.e. exactly on the central meridian (longitude -69).
ORIGIN = (499_995.0, 4_700_000.0)


def cli(*argv, cwd=None):
    return subprocess.run([sys.executable, "-m", "search_planner", *argv], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


@pytest.fixture
def utm_scenario(tmp_path) -> Path:
    doc = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    doc["grid"].update(crs="EPSG:32619", origin=list(ORIGIN))
    path = tmp_path / "utm.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_map_frame_is_the_crs_translated_to_the_origin(utm_scenario):
    s = load_scenario(utm_scenario)
    assert s.origin == (0.0, 0.0) and s.crs_origin == ORIGIN and s.crs == "EPSG:32619"
    assert s.cell_centre(0, 0) == (5.0, 5.0)  # map frame, as without a CRS


@pytest.mark.parametrize("vehicle", ["search", "characterization", "combined"])
def test_plan_geojson_round_trips_to_the_cell_centres(utm_scenario, tmp_path, vehicle):
    out = tmp_path / "plan.geojson"
    run = cli("plan", str(utm_scenario), "--vehicle", vehicle, "--geojson", str(out), "--json")
    assert run.returncode == 0, run.stderr
    plan = json.loads(run.stdout)
    doc = json.loads(out.read_text())
    assert doc["type"] == "FeatureCollection" and "crs" not in doc  # RFC 7946: WGS84 only, no crs member
    path, *cells = doc["features"]
    assert path["geometry"]["type"] == "LineString"
    start = [0, -1]  # every packaged mission starts at row 0, west
    assert path["properties"]["cells"] == [start, *plan["positions"]]

    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32619", always_xy=True)
    lon, lat = np.array(path["geometry"]["coordinates"]).T
    east, north = to_utm.transform(lon, lat)
    rows, cols = np.array(path["properties"]["cells"]).T
    # cell centres in the CRS: origin + ((c + 0.5) res, (r + 0.5) res), res = 10 m
    assert np.abs(east - (ORIGIN[0] + (cols + 0.5) * 10.0)).max() < 0.01
    assert np.abs(north - (ORIGIN[1] + (rows + 0.5) * 10.0)).max() < 0.01
    on_meridian = cols == 0
    np.testing.assert_allclose(lon[on_meridian], -69.0, atol=1e-12)
    assert 42.0 < lat.min() < lat.max() < 42.5  # 4.70e6 m north of the equator

    # headings: yaw 0 east; along the outside column north (+pi/2) at the start of every packaged mission
    yaw = np.array(path["properties"]["yaw_rad"])
    bearing = np.array(path["properties"]["grid_bearing_deg"])
    steps = np.diff(np.array(path["properties"]["cells"]), axis=0)
    moving = np.any(steps != 0, axis=1)
    np.testing.assert_allclose(yaw[1:][moving], np.arctan2(steps[moving, 0], steps[moving, 1]))
    np.testing.assert_allclose(bearing[1:][moving & (steps[:, 1] == 1)], 90.0)  # due east
    np.testing.assert_allclose(bearing[1:][moving & (steps[:, 0] == 1)], 0.0)  # due (grid) north

    measured = {tuple(m) for m in plan["measured"]}
    assert {(c["properties"]["row"], c["properties"]["col"]) for c in cells} == measured
    assert sum(c["properties"]["visits"] for c in cells) == len(plan["measured"])
    for cell in cells:
        ring = np.array(cell["geometry"]["coordinates"][0])
        assert ring.shape == (5, 2) and np.array_equal(ring[0], ring[-1])
        x, y = to_utm.transform(ring[:, 0], ring[:, 1])
        r, c = cell["properties"]["row"], cell["properties"]["col"]
        corners_x = ORIGIN[0] + 10.0 * np.array([c, c + 1, c + 1, c, c])
        corners_y = ORIGIN[1] + 10.0 * np.array([r, r, r + 1, r + 1, r])
        assert np.abs(x - corners_x).max() < 0.01 and np.abs(y - corners_y).max() < 0.01
        shoelace = np.sum(ring[:-1, 0] * ring[1:, 1] - ring[1:, 0] * ring[:-1, 1])
        assert shoelace > 0  # counter-clockwise exterior ring (RFC 7946 right-hand rule)
    if vehicle == "characterization":
        assert all("anticipated_accuracy" not in c["properties"] for c in cells)
    else:
        accuracy = [c["properties"]["anticipated_accuracy"] for c in cells]
        assert all(0.0 < a <= 1.0 for a in accuracy)


def test_anticipated_accuracy_of_the_cells_is_the_objective(utm_scenario, tmp_path):
    """The search objective is sum_i log A_i(k_i) (eq:bestPath_searchonly) over every cell: the
    measured cells' accuracies times A_i(0) of the rest give exp(objective)."""
    from search_planner.model.sensor_model import SensorModel

    out = tmp_path / "plan.geojson"
    run = cli("plan", str(utm_scenario), "--geojson", str(out), "--json")
    objective = json.loads(run.stdout)["objective"]
    s = load_scenario(utm_scenario)
    a0 = SensorModel.for_scenario(s).anticipated_accuracy(s.env_prior)[:, 0]
    cells = json.loads(out.read_text())["features"][1:]
    measured = {c["properties"]["row"] * s.cols + c["properties"]["col"] for c in cells}
    log_total = sum(np.log(c["properties"]["anticipated_accuracy"]) for c in cells)
    log_total += sum(np.log(a0[i]) for i in range(s.n_cells) if i not in measured)
    assert log_total == pytest.approx(objective, abs=1e-9)


def test_geographic_output_needs_a_crs(tmp_path):
    run = cli("plan", "paper", "--geojson", str(tmp_path / "x.geojson"))
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert "--geojson" in run.stderr and "grid.crs" in run.stderr
    assert not (tmp_path / "x.geojson").exists()


def write_bag(path: Path, scenario_text: str, detections) -> None:
    store = typestore()
    point, header = store.types["geometry_msgs/msg/PointStamped"], store.types["std_msgs/msg/Header"]
    time_, xyz = store.types["builtin_interfaces/msg/Time"], store.types["geometry_msgs/msg/Point"]
    with open_writer(path, "mcap", scenario_text) as writer:
        conns = {k: writer.add_connection(f"/detections/{k}", "geometry_msgs/msg/PointStamped", typestore=store)
                 for k in ("search", "environment")}
        for i, (kind, x, y, z) in enumerate(detections):
            msg = point(header=header(stamp=time_(sec=i, nanosec=0), frame_id="map"), point=xyz(x=x, y=y, z=z))
            writer.write(conns[kind], 10 + i, store.serialize_cdr(msg, "geometry_msgs/msg/PointStamped"))


def test_replay_geotiff_and_geojson(utm_scenario, tmp_path):
    # map frame (x, y) = CRS - origin: (35, 75) is cell (7, 3); (95, 5) is cell (0, 9)
    bag = tmp_path / "bag"
    write_bag(bag, utm_scenario.read_text(), [("environment", 35.0, 75.0, 2.0), ("environment", 35.0, 75.0, 2.0),
                                               ("search", 35.0, 75.0, 1.0), ("environment", 95.0, 5.0, 0.0)])
    tifs, geojson = tmp_path / "tifs", tmp_path / "replay.geojson"
    run = cli("replay", str(bag), "--geotiff", str(tifs), "--geojson", str(geojson), "--json")
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    s = load_scenario(utm_scenario)
    assert sorted(p.name for p in tifs.iterdir()) == ["environment_w1.tif", "environment_w2.tif",
                                                     "environment_w3.tif", "object_certainty.tif"]
    environment = np.array(out["environment"])  # [rows][cols][m], grid order
    for j, name in enumerate(s.env_names):
        with rasterio.open(tifs / f"environment_{name}.tif") as dataset:
            assert dataset.crs.to_epsg() == 32619 and dataset.count == 1
            assert dataset.transform.a == 10.0 and dataset.transform.e == -10.0  # north-up, square
            assert (dataset.transform.c, dataset.transform.f) == (ORIGIN[0], ORIGIN[1] + 100.0)  # north-west corner
            image = dataset.read(1)
            assert np.array_equal(image[::-1], environment[:, :, j])
            # the pixel at the CRS point of the detected cell's centre holds that cell's belief
            row, col = dataset.index(ORIGIN[0] + 35.0, ORIGIN[1] + 75.0)
            assert (row, col) == (2, 3)  # raster row 0 is grid row 9
            assert image[row, col] == environment[7, 3, j]
    assert environment[7, 3, 2] > s.env_prior[7 * s.cols + 3, 2]  # two y = w3 raised P(w3) there
    with rasterio.open(tifs / "object_certainty.tif") as dataset:
        np.testing.assert_array_equal(dataset.read(1)[::-1], np.array(out["objects"]).max(axis=2))
    path = json.loads(geojson.read_text())["features"][0]
    assert path["properties"]["cells"][1:] == out["search_plan"]["positions"]


def test_replay_geotiff_needs_a_crs(tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag, (SCENARIOS / "small.yaml").read_text(), [("search", 2.5, 2.5, 1.0)])
    run = cli("replay", str(bag), "--geotiff", str(tmp_path / "t"))
    assert run.returncode == 2 and "--geotiff" in run.stderr and "grid.crs" in run.stderr
    assert "Traceback" not in run.stderr


def test_plan_geojson_in_flight_starts_at_the_state(utm_scenario, tmp_path):
    """With --state the path starts at the state's position, visits are the new ones, and the
    accuracies are the evidence-conditioned A_i(k | Z, Y) whose logs (with A_i(0 | Z, Y) of the
    unmeasured cells) sum to the objective."""
    from search_planner.io.mission_state import load_mission_state
    from search_planner.model.sensor_model import SensorModel

    state = tmp_path / "state.yaml"
    state.write_text(yaml.safe_dump({
        "used": 23, "position": {"row": 4, "col": 6, "heading": "east"},
        "detections": [{"row": 4, "col": 5, "sensor": "search", "value": 0},
                       {"row": 4, "col": 6, "sensor": "search", "value": 1},
                       {"row": 4, "col": 6, "sensor": "environment", "value": 2}]}))
    out = tmp_path / "rest.geojson"
    run = cli("plan", str(utm_scenario), "--state", str(state), "--geojson", str(out), "--json")
    assert run.returncode == 0, run.stderr
    plan = json.loads(run.stdout)
    path, *cells = json.loads(out.read_text())["features"]
    assert path["properties"]["cells"] == [[4, 6], *plan["positions"]]
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32619", always_xy=True)
    east, north = to_utm.transform(*path["geometry"]["coordinates"][0])
    assert abs(east - (ORIGIN[0] + 65.0)) < 0.01 and abs(north - (ORIGIN[1] + 45.0)) < 0.01
    assert sum(c["properties"]["visits"] for c in cells) == len(plan["measured"])

    s = load_scenario(utm_scenario)
    model = SensorModel.for_scenario(s)
    evidence = load_mission_state(state).resolve(s, "search").evidence
    a0 = model.anticipated_accuracy_given(model.evidence_groups(evidence, s.env_prior), s.env_prior)[:, 0]
    measured = {c["properties"]["row"] * s.cols + c["properties"]["col"] for c in cells}
    log_total = sum(np.log(c["properties"]["anticipated_accuracy"]) for c in cells)
    log_total += sum(np.log(a0[i]) for i in range(s.n_cells) if i not in measured)
    assert log_total == pytest.approx(plan["objective"], abs=1e-9)


def test_replay_geojson_accuracies_are_those_of_the_search_plan_on_the_final_environment_belief(
        utm_scenario, tmp_path):
    """replay's search plan is the search mission planned on the final environment belief, as the
    search vehicle's planner plans it from the characterization data (docs/bags.md): a measured
    cell's anticipated accuracy is A_i(k) with P(w_j | Y) from the bag's environment readings and
    the objects at their prior (brute force over z-sequences from the paper's likelihood); search
    detections in the bag move the object belief, not these values. Their logs with A_i(0) =
    max_x P(x) of the unmeasured cells sum to the plan's objective."""
    from test.reference import accuracy_given

    s = load_scenario(utm_scenario)
    # map (x, y) = ((c + 0.5)·10, (r + 0.5)·10); the prior's plan measures rows 4-8
    z_at = {(4, 1): [1], (5, 2): [0, 2], (6, 4): [1], (7, 7): [0], (5, 5): [3], (0, 3): [1]}
    y_at = {(5, 2): 1, (6, 4): 0}  # environment measurements y = w2 and y = w1
    detections = [("search", (c + 0.5) * 10, (r + 0.5) * 10, float(z)) for (r, c), zs in z_at.items() for z in zs]
    detections += [("environment", (c + 0.5) * 10, (r + 0.5) * 10, float(y)) for (r, c), y in y_at.items()]
    bag = tmp_path / "bag"
    write_bag(bag, utm_scenario.read_text(), detections)
    geojson = tmp_path / "replay.geojson"
    run = cli("replay", str(bag), "--geojson", str(geojson), "--json")
    assert run.returncode == 0, run.stderr
    plan = json.loads(run.stdout)["search_plan"]

    def reference(r: int, c: int, k: int) -> float:
        prior = s.env_prior[r * s.cols + c]
        weights = list(prior)
        if (r, c) in y_at:  # P(w_j | Y) ∝ p_j(i) a[y][j]
            weights = [p * s.env_sensor[y_at[r, c], j] for j, p in enumerate(prior)]
            weights = [w / sum(weights) for w in weights]
        return accuracy_given(list(s.object_prior), weights, list(s.detection), list(s.false_alarm), [], k)

    cells = json.loads(geojson.read_text())["features"][1:]
    measured = {(c["properties"]["row"], c["properties"]["col"]): c["properties"] for c in cells}
    assert set(y_at) <= set(measured), "the re-planned path should cross the characterized cells"
    for (r, c) in sorted(y_at) + sorted(set(measured) - set(y_at))[:3]:
        props = measured[r, c]
        assert props["anticipated_accuracy"] == pytest.approx(reference(r, c, props["visits"]), abs=1e-9)
    log_total = sum(np.log(p["anticipated_accuracy"]) for p in measured.values())
    log_total += np.log(np.max(s.object_prior)) * (s.n_cells - len(measured))
    assert log_total == pytest.approx(plan["objective"], abs=1e-9)


@pytest.mark.parametrize("origin", [(500_000.0, 4_700_000.0), (600_000.0, 4_700_000.0), (400_000.0, 5_500_000.0)])
def test_navsat_datum_is_the_origin_and_grid_east(origin):
    """The datum for navsat_transform_node: the origin's WGS84 latitude/longitude (back in the CRS
    within 1 mm) and the ENU yaw of grid east, -gamma, gamma the Transverse Mercator meridian
    convergence gamma = dl sin(phi) (1 + dl^2 cos^2(phi) (1 + 3 eta^2 + 2 eta^4) / 3) (dl from the
    zone's central meridian, 69 W; eta^2 = e'^2 cos^2(phi)); 0 on the central meridian."""
    from search_planner.io.geo import navsat_datum

    lat, lon, yaw = navsat_datum("EPSG:32619", origin)
    east, north = Transformer.from_crs("EPSG:4326", "EPSG:32619", always_xy=True).transform(lon, lat)
    assert abs(east - origin[0]) < 1e-3 and abs(north - origin[1]) < 1e-3
    phi, dl = np.radians(lat), np.radians(lon + 69.0)
    e2 = 0.00669437999014  # WGS84 first eccentricity squared
    eta2 = e2 / (1 - e2) * np.cos(phi) ** 2
    gamma = dl * np.sin(phi) * (1 + dl**2 * np.cos(phi) ** 2 * (1 + 3 * eta2 + 2 * eta2**2) / 3)
    assert yaw == pytest.approx(-gamma, abs=1e-7)
    if origin[0] == 500_000.0:
        assert abs(yaw) < 1e-9


@pytest.mark.parametrize("origin", [[1e8, 1e8], [6e6, 4.5e7]])
def test_cells_outside_the_crs_area_are_refused_for_geojson(tmp_path, origin):
    """Outside a CRS's domain pyproj gives inf (1e8, 1e8) or longitudes/latitudes that do not convert
    back (a northing of 45,000 km comes back 40,000 km off): --geojson refuses both with exit 2
    naming grid.origin, and writes nothing."""
    doc = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    doc["grid"].update(crs="EPSG:32619", origin=origin)
    path = tmp_path / "far.yaml"
    path.write_text(yaml.safe_dump(doc))
    run = cli("plan", str(path), "--geojson", str(tmp_path / "far.geojson"), "--json")
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert f"grid.origin = {[float(v) for v in origin]}" in run.stderr and "within 1 cm" in run.stderr
    assert not (tmp_path / "far.geojson").exists()


def test_geotiff_names_that_would_collide_are_refused(tmp_path):
    """Two environments whose names give one file name ("a/b", "a b" -> environment_a_b.tif) would
    lose one belief: refused before anything is written, naming both."""
    from search_planner.io.geojson import GeoError
    from search_planner.io.geotiff import write_belief_geotiffs

    doc = yaml.safe_load((SCENARIOS / "small.yaml").read_text())
    doc["grid"].update(crs="EPSG:32619", origin=list(ORIGIN))
    doc["environments"][0]["name"], doc["environments"][1]["name"] = "a/b", "a b"
    (tmp_path / "coll.yaml").write_text(yaml.safe_dump(doc))
    s = load_scenario(tmp_path / "coll.yaml")
    with pytest.raises(GeoError, match="'a/b' and 'a b' would both be written to environment_a_b.tif"):
        write_belief_geotiffs(tmp_path / "out", s, np.full((s.n_cells, 2), 0.5), np.full((s.n_cells, 2), 0.5))
    assert not (tmp_path / "out").exists()
