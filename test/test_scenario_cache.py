"""The cache of validated scenarios (search_planner/model/scenario_cache.py): a cached scenario is
the one validation builds, field for field; refused files are never stored; an entry of a file
that refers to other files is used only while they are unchanged; unusable entries are ignored;
a warm ``plan paper`` imports neither yaml nor pydantic."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from search_planner.model import scenario as scenario_module
from search_planner.model import scenario_cache, scenario_references
from search_planner.model.scenario import ScenarioError, load_scenario, parse_scenario, scenario_document

SCENARIOS = Path(scenario_module.__file__).resolve().parents[1] / "scenarios"


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv(scenario_cache.SWITCH, raising=False)
    monkeypatch.setenv(scenario_cache.PACKAGED_SWITCH, "0")  # every file validated once (test_packaged_scenarios.py)
    return tmp_path / "xdg" / "search_planner" / "scenarios"


def _same(a, b) -> None:
    """Field-for-field equality, arrays compared by value, dtype and read-only flag."""
    assert type(a) is type(b)
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and np.array_equal(a, b) and a.flags.writeable == b.flags.writeable
    elif dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            _same(getattr(a, f.name), getattr(b, f.name))
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _same(x, y)
    elif isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            _same(a[key], b[key])
    else:
        assert a == b


def _validated(source) -> object:
    return parse_scenario(*scenario_document(source))


@pytest.mark.parametrize("source", ["paper", "small", str(SCENARIOS / "paper40.yaml")])
def test_a_second_load_is_the_cached_scenario_equal_to_a_validated_one(cache, monkeypatch, source):
    first = load_scenario(source)
    assert len(list(cache.glob("*.pickle"))) == 1
    monkeypatch.setattr(scenario_module, "parse_scenario", lambda *a, **k: pytest.fail("validated again"))
    second = load_scenario(source)
    monkeypatch.undo()
    _same(second, first)
    _same(second, _validated(source))
    assert not second.env_prior.flags.writeable  # pickle alone would hand back writeable arrays


def test_a_survey_area_and_no_go_zone_come_back_from_the_cache(cache, tmp_path):
    doc, _, _ = scenario_document("small")  # 3 x 4 cells of 5 m
    doc["area"] = {"exterior": [[0, 0], [20, 0], [20, 15], [0, 15]]}
    doc["no_go"] = [{"exterior": [[15, 10], [20, 10], [20, 15], [15, 15]]}]  # over cell (2, 3)
    (tmp_path / "area.yaml").write_text(json.dumps(doc))
    first = load_scenario(tmp_path / "area.yaml")
    second = load_scenario(tmp_path / "area.yaml")
    assert len(list(cache.glob("*.pickle"))) == 1
    assert second.lanes.is_blocked(2, 3) and not second.lanes.is_blocked(2, 2)  # (2, 2) only shares an edge
    _same(second, first)


def test_the_default_name_is_part_of_the_key(cache, tmp_path):
    text = (SCENARIOS / "small.yaml").read_text().replace("\nname: small\n", "\n", 1)
    assert "name: small" not in text  # the name comes from the file
    for stem in ("alpha", "beta"):
        (tmp_path / f"{stem}.yaml").write_text(text)
        assert load_scenario(tmp_path / f"{stem}.yaml").name == stem
    assert load_scenario(tmp_path / "alpha.yaml").name == "alpha"
    assert len(list(cache.glob("*.pickle"))) == 2


def test_a_refused_file_is_never_stored_and_refused_alike_every_time(cache, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text((SCENARIOS / "small.yaml").read_text().replace("detection: 0.9", "detection: 1.5", 1))
    messages = []
    for _ in range(2):
        with pytest.raises(ScenarioError) as refused:
            load_scenario(path)
        messages.append(str(refused.value))
    assert messages == ["environments[1].detection = 1.5: must be in (0, 1]"] * 2  # the second entry
    assert not list(cache.glob("*.pickle"))


def _counting(monkeypatch) -> list[str]:
    """The default names of the files validated from here on (parse_scenario's calls)."""
    calls: list[str] = []
    parse = scenario_module.parse_scenario

    def counted(data, default_name="scenario", base_dir=None):
        calls.append(default_name)
        return parse(data, default_name, base_dir)

    monkeypatch.setattr(scenario_module, "parse_scenario", counted)
    return calls


def test_a_file_that_refers_to_an_array_is_cached_while_the_array_is_unchanged(cache, tmp_path, monkeypatch):
    doc, _, _ = scenario_document("small")
    rows, cols, m = doc["grid"]["rows"], doc["grid"]["cols"], len(doc["environments"])
    np.save(tmp_path / "prior.npy", np.full((rows, cols, m), 1.0 / m))
    for key in ("regions", "layout"):
        doc.pop(key)
    doc["environment_prior"] = {"npy": "prior.npy"}
    (tmp_path / "raster.yaml").write_text(json.dumps(doc))  # JSON is YAML
    validations = _counting(monkeypatch)
    first = load_scenario(tmp_path / "raster.yaml")
    _same(load_scenario(tmp_path / "raster.yaml"), first)
    assert validations == ["raster"] and len(list(cache.glob("*.pickle"))) == 1
    np.save(tmp_path / "prior.npy", np.eye(m)[np.zeros((rows, cols), dtype=int)])  # the array changes
    changed = load_scenario(tmp_path / "raster.yaml")
    assert validations == ["raster", "raster"]
    assert changed.env_prior[0].tolist() == [1.0] + [0.0] * (m - 1)  # env_prior is [cells, m]: surely environment 0
    _same(load_scenario(tmp_path / "raster.yaml"), changed)
    assert validations == ["raster", "raster"]
    (tmp_path / "prior.npy").unlink()  # gone: validated again, and refused with the key
    with pytest.raises(ScenarioError, match="environment_prior.npy = 'prior.npy'"):
        load_scenario(tmp_path / "raster.yaml")


def _survey_box_copy(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("survey_box.yaml", "survey_box_prior.tif"):
        (folder / name).write_bytes((SCENARIOS / name).read_bytes())
    return folder / "survey_box.yaml"


def test_a_geotiff_prior_is_cached_with_its_sidecars_and_its_folder(cache, tmp_path, monkeypatch):
    path = _survey_box_copy(tmp_path / "a")
    validations = _counting(monkeypatch)
    first = load_scenario(path)
    _same(load_scenario(path), first)
    _same(first, _validated(path))
    assert validations == ["survey_box"]  # the second load was the entry's
    sidecar = tmp_path / "a" / "survey_box_prior.tif.aux.xml"  # GDAL would read it: the entry is stale
    sidecar.write_text("<PAMDataset></PAMDataset>")
    load_scenario(path)
    assert validations == ["survey_box"] * 2
    load_scenario(path)
    sidecar.unlink()
    load_scenario(path)
    assert validations == ["survey_box"] * 3
    other = _survey_box_copy(tmp_path / "b")  # the same text elsewhere refers to another raster: validated
    _same(load_scenario(other), first)
    assert validations == ["survey_box"] * 4


def test_an_entry_is_stale_when_a_raster_library_is_another_install(cache, tmp_path, monkeypatch):
    path = _survey_box_copy(tmp_path)
    load_scenario(path)
    validations = _counting(monkeypatch)
    stamp = scenario_references._version
    monkeypatch.setattr(scenario_references, "_version", lambda name: stamp(name) + (":upgraded" if
                                                                                      name == "rasterio" else ""))
    load_scenario(path)
    assert validations == ["survey_box"]


def test_the_files_a_document_refers_to():
    doc = {"environment_prior": {"geotiff": "prior.tif", "normalise": True},
           "area": {"geojson": "area.json"}, "no_go": [{"exterior": [[0, 0], [1, 0], [1, 1]]}, {"geojson": "/z.json"}]}
    assert scenario_references.written_files(doc) == [("prior.tif", True), ("area.json", False), ("/z.json", False)]
    assert scenario_references.written_files({"environment_prior": {"classes": "c.tif", "confusion": []}}) == [
        ("c.tif", True)]
    assert scenario_references.written_files({"area": {"exterior": [[0, 0], [1, 0], [1, 1]]}, "no_go": []}) == []
    for odd in ({"environment_prior": {"npy": 3}}, {"environment_prior": "prior.npy"},
                {"environment_prior": {"npy": "a.npy", "geotiff": "b.tif"}}, {"no_go": [{"geojson": None}]}, []):
        assert scenario_references.written_files(odd) is None


def test_an_unusable_entry_is_ignored(cache):
    load_scenario("paper")
    (entry,) = cache.glob("*.pickle")
    for content in (b"not a pickle", __import__("pickle").dumps(("not a scenario", [])), b""):
        entry.write_bytes(content)
        _same(load_scenario("paper"), _validated("paper"))
        entry.write_bytes(content)  # the load above rewrote it
    entry.unlink()
    cache.chmod(0o500)  # not writable: nothing stored, the scenario still loads
    try:
        _same(load_scenario("paper"), _validated("paper"))
        assert os.geteuid() == 0 or not list(cache.glob("*.pickle"))
    finally:
        cache.chmod(0o700)


def test_switched_off_nothing_is_stored(cache, monkeypatch):
    monkeypatch.setenv(scenario_cache.SWITCH, "0")
    load_scenario("paper")
    assert not cache.exists()


def test_a_warm_plan_paper_imports_no_parser_validator_or_compiler(cache):
    code = ("import sys\nfrom search_planner.cli.main import main\n"
            "main(['plan', 'paper', '--vehicle', 'search', '--method', 'proposed', '--json'])\n"
            "heavy = ('yaml', 'pydantic', 'numba', 'scipy', 'matplotlib', 'rasterio', 'pyproj')\n"
            "print('@@', *sorted(m for m in heavy if m in sys.modules))\n")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                           env={**os.environ}) for _ in range(2)]
    imported = [run.stdout.rsplit("@@", 1)[1].split() for run in runs]
    assert imported[0] == ["pydantic", "yaml"], runs[0].stderr  # the first run validates the file
    assert imported[1] == [], runs[1].stderr
    plans = [json.loads(run.stdout.rsplit("@@", 1)[0]) for run in runs]
    for plan in plans:
        plan.pop("seconds", None)
    assert plans[0] == plans[1]
