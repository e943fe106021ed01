"""The packaged survey_box scenario (docs/scenarios.md "survey_box"): its GeoTIFF is what the
generator writes, its geometry is accepted as documented, and a state-file detection off the survey
area is refused."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rasterio
from matplotlib.path import Path as MplPath

from search_planner.model.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "search_planner" / "scenarios"


def generator():
    spec = importlib.util.spec_from_file_location("make_survey_box", SCENARIOS / "make_survey_box.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_packaged_prior_is_what_the_generator_writes(tmp_path):
    make = generator()
    make.write_prior(tmp_path / "prior.tif")
    with rasterio.open(tmp_path / "prior.tif") as fresh, rasterio.open(SCENARIOS / "survey_box_prior.tif") as shipped:
        assert fresh.transform == shipped.transform and fresh.crs == shipped.crs
        assert np.array_equal(fresh.read(masked=True).mask, shipped.read(masked=True).mask)
        assert np.array_equal(fresh.read(), shipped.read())


def test_the_yaml_polygons_are_the_generators():
    make = generator()
    s = load_scenario("survey_box")
    assert np.allclose(s.survey_area.area.exterior, make.to_map(make.AREA_CELLS))
    assert np.allclose(s.survey_area.no_go[0].exterior, make.to_map(make.NO_GO_CELLS))


def test_survey_box_geometry_is_accepted_as_documented():
    run = subprocess.run([sys.executable, "-m", "search_planner", "inspect", "survey_box", "--json"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    survey, blocked = np.array(out["survey"]), np.array(out["blocked"])
    assert survey.shape == (100, 100) and int(survey.sum()) == 7702
    rows = np.flatnonzero(survey.any(axis=1))
    assert rows.tolist() == list(range(2, 97))  # consecutive
    for r in rows:  # one run per row
        cols = np.flatnonzero(survey[r])
        assert cols[-1] - cols[0] + 1 == cols.size
    assert not (survey & blocked).any()
    # every survey cell's centre is inside the area and outside the zone (matplotlib as the oracle)
    s = load_scenario("survey_box")
    centres = np.array([s.cell_centre(r, c) for r in range(100) for c in range(100)])
    inside = MplPath(s.survey_area.area.exterior).contains_points(centres).reshape(100, 100)
    zone = MplPath(s.survey_area.no_go[0].exterior).contains_points(centres).reshape(100, 100)
    assert not (survey & ~inside).any() and not (survey & zone).any()
    assert blocked[zone].all()  # a centre inside the zone: its square shares interior with it
    # the zone trims rows 38..56 on the east (docs/scenarios.md)
    g = s.geometry
    assert all(g.is_blocked(r, g.edge_col(r, 1) + 1) or g.edge_col(r, 1) + 1 > 100 for r in range(38, 57))
    # each survey cell has one of the paper's region distributions; cells without data are non-survey
    regions = np.array(generator().REGIONS)
    prior = s.env_prior.reshape(100, 100, 3)
    matches = np.isclose(prior[survey][:, None, :], regions[None], atol=1e-7).all(axis=2)  # [cells, regions]
    assert matches.any(axis=1).all()
    nodata = np.array(s.region_names).reshape(100, 100) == "nodata"
    assert nodata.any() and not (survey & nodata).any()
    assert np.allclose(prior[nodata], 1 / 3)


def test_survey_box_missions_start_and_end():
    s = load_scenario("survey_box")
    assert s.rotation == 30.0 and s.mission("search").end == (0, 5) and s.mission("characterization").end == (50, -1)
    assert s.geometry.has_run(s.mission("search").start_row)


def test_state_file_detection_off_the_survey_area_is_refused():
    from search_planner.io.mission_state import StateError, parse_mission_state

    state = parse_mission_state({"used": 0, "position": {"row": 4, "side": "west"},
                                 "detections": [{"row": 0, "col": 0, "sensor": "search", "value": 1}]})
    with pytest.raises(StateError, match=r"detections\[0\]: cell \(0, 0\) is not a survey cell"):
        state.resolve(load_scenario("survey_box"), "search")
