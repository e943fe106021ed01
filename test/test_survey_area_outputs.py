"""Survey areas on the interfaces (docs/survey-areas.md "Interfaces"): inspect's masks, plan's map
marks, figure outlines, OccupancyGrid origin yaw, detections through the rotation and off the survey
area, rotated GeoJSON cells and GeoTIFF transforms, the model fingerprint."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import yaml

from search_planner.io.belief_file import array_digest
from search_planner.model.belief import BeliefState, DetectionError
from search_planner.model.fingerprint import model_arrays, model_fingerprint
from search_planner.model.scenario import load_scenario, parse_scenario
from test.test_survey_area_scenario import base, worked_example

UTM19N = "EPSG:32619"


def cli(*argv):
    return subprocess.run([sys.executable, "-m", "search_planner", *argv], capture_output=True, text=True, timeout=120)


def test_inspect_json_has_the_masks(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(worked_example()))
    run = cli("inspect", str(path), "--json")
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["survey"] == [[False, True, True, True, True], [False, False, True, True, False],
                             [False, False, False, True, True], [False, False, False, False, True]]
    assert out["blocked"] == [[False] * 5] * 4  # the one blocked cell, (1, 5), is an outside cell
    text = cli("inspect", str(path))
    assert "row   1: columns 2..3, edge cells (1, 1) west, (1, 4) east" in text.stdout


def test_inspect_json_masks_of_the_whole_grid():
    out = json.loads(cli("inspect", "small", "--json").stdout)
    assert out["survey"] == [[True] * 4] * 3 and out["blocked"] == [[False] * 4] * 3


def test_plan_map_marks():
    from search_planner.cli.plan_report import cell_marks

    doc = base(rows=5)
    doc["area"] = {"exterior": [[0, 0], [3, 0], [3, 5], [0, 5]]}
    doc["no_go"] = [{"exterior": [[4.2, 2.2], [4.8, 2.2], [4.8, 2.8], [4.2, 2.8]]}]
    marks = cell_marks(parse_scenario(doc))
    assert marks[2] == [".", ".", ".", "-", "#"] and marks[0] == [".", ".", ".", "-", "-"]
    assert cell_marks(load_scenario("small")) == [["."] * 4] * 3


def test_occupancy_grid_origin_carries_the_rotation():
    from msg_adapters.grids import map_metadata

    info = map_metadata(parse_scenario(worked_example()))
    q = info.origin.orientation
    assert (q.x, q.y) == (0.0, 0.0) and q.z == pytest.approx(math.sqrt(0.5)) and q.w == pytest.approx(math.sqrt(0.5))
    flat = map_metadata(load_scenario("paper")).origin.orientation
    assert (flat.x, flat.y, flat.z, flat.w) == (0.0, 0.0, 0.0, 1.0)


def test_detections_through_the_rotation_and_off_the_survey_area():
    from msg_adapters.detections import detection_cell, detection_msg

    s = parse_scenario(worked_example())
    msg = detection_msg(s, 2, 3, 1.0)
    assert (msg.point.x, msg.point.y) == pytest.approx((-2.5, 3.5))  # map (-(r + 1/2), c + 1/2)
    assert detection_cell(msg, s) == (2 * 5 + 3, 1.0)
    belief = BeliefState(s)
    assert belief.receive("search", 1, "map", -0.6, 1.4, 1.0) == "new"  # cell (0, 1), a survey cell
    with pytest.raises(DetectionError, match="outside the survey area"):
        belief.receive("search", 2, "map", -1.5, 4.5, 1.0)  # cell (1, 4): the trimmed edge cell
    with pytest.raises(DetectionError, match="outside the grid"):
        belief.receive("search", 3, "map", 0.5, 0.5, 1.0)  # v = -0.5: row -1
    assert (belief.counters.applied, belief.counters.dropped) == (1, 2)


def crs_scenario(rotation: float):
    doc = base(rows=2, cols=3, resolution=10.0, origin=[500000.0, 4700000.0], crs=UTM19N, rotation=rotation)
    return parse_scenario(doc)


def test_geojson_cells_follow_the_rotation():
    from search_planner.io.geo import from_lonlat
    from search_planner.io.geojson import cell_polygon

    s = crs_scenario(90.0)
    ring = np.array(cell_polygon(s, 0, 1)[0])
    x, y = from_lonlat(UTM19N, ring[:, 0], ring[:, 1])
    # cell (0, 1): grid corners (u, v) = (10, 0), (20, 0), (20, 10), (10, 10) -> map (-v, u)
    expected = np.array([[0, 10], [0, 20], [-10, 20], [-10, 10], [0, 10]]) + [500000.0, 4700000.0]
    assert np.allclose(np.column_stack([x, y]), expected, atol=1e-6)


def test_geotiff_transform_follows_the_rotation():
    from search_planner.io.geotiff import grid_transform

    t = grid_transform(crs_scenario(90.0))
    # raster row 0 is grid row 1: its top-left corner is grid (u 0, v 20) -> map (-20, 0)
    assert t @ (0, 0) == pytest.approx((499980.0, 4700000.0))
    assert t @ (1, 0) == pytest.approx((499980.0, 4700010.0))  # one pixel along the columns: +u -> +y
    assert t @ (0, 1) == pytest.approx((499990.0, 4700000.0))  # one pixel down: -v -> +x
    flat = grid_transform(crs_scenario(0.0))
    assert tuple(flat)[:6] == (10.0, 0.0, 500000.0, 0.0, -10.0, 4700020.0)


def test_figures_draw_the_area_and_the_no_go_zones():
    import matplotlib.pyplot as plt

    from search_planner.evaluation.figures import draw_survey_area

    fig, ax = plt.subplots()
    draw_survey_area(ax, parse_scenario(worked_example()))
    area, zone = ax.patches
    # map (0, 0), (0, 5), (-4, 5) -> grid units (u, v) = (y, -x) -> drawn at (u - 1/2, v - 1/2)
    assert np.allclose(area.get_xy()[:3], [[-0.5, -0.5], [4.5, -0.5], [4.5, 3.5]])
    assert np.allclose(zone.get_xy()[:4], [[4.5, 1.5], [4.5, 1.0], [5.5, 1.0], [5.5, 1.5]])
    plt.close(fig)
    fig, ax = plt.subplots()
    draw_survey_area(ax, load_scenario("small"))
    assert len(ax.patches) == 0
    plt.close(fig)


def test_fingerprint_of_a_whole_grid_is_unchanged_and_survey_areas_change_it():
    paper = load_scenario("paper")
    assert model_fingerprint(paper) == array_digest(model_arrays(paper))
    plain, rotated, area = (parse_scenario(d) for d in (base(), base(rotation=30), worked_example()))
    assert len({model_fingerprint(plain), model_fingerprint(rotated), model_fingerprint(area)}) == 3
