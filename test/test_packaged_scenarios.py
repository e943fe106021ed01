"""The packaged scenarios validated at install time (model/packaged_cache.py, run by
``compile_kernels``, survey_box with its GeoTIFF): read back equal to a validated scenario field by
field, used for the packaged files only (an edited file, a file of another name or an edited
package is validated), and a first ``plan paper`` or ``plan survey_box`` with the user's cache off
then imports no yaml, pydantic, rasterio or pyproj."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from search_planner.model import scenario_cache
from search_planner.model.packaged_cache import build_packaged
from search_planner.model.scenario import load_scenario, packaged_scenarios
from test.test_scenario_cache import SCENARIOS, _counting, _same, _validated


@pytest.fixture
def packaged(tmp_path, monkeypatch) -> Path:
    """Packaged entries built into a folder of the test's own, the user's cache off."""
    folder = tmp_path / "validated"
    monkeypatch.setattr(scenario_cache, "PACKAGED", folder)
    monkeypatch.setenv(scenario_cache.SWITCH, "0")
    monkeypatch.delenv(scenario_cache.PACKAGED_SWITCH, raising=False)
    build_packaged(folder)
    return folder


@pytest.fixture
def validations(monkeypatch) -> list[str]:
    """The default names of the files validated from here on (parse_scenario's calls)."""
    return _counting(monkeypatch)


def test_every_packaged_scenario_is_built_and_read_back_as_validated(packaged, validations):
    built = build_packaged(packaged)
    assert built == packaged_scenarios() and "survey_box" in built  # with its GeoTIFF prior
    assert len(list(packaged.glob("*.pickle"))) == len(built)
    validations.clear()
    for name in built:
        by_name, by_path = load_scenario(name), load_scenario(SCENARIOS / f"{name}.yaml")
        assert validations == []  # neither was validated
        expected = _validated(name)
        _same(by_name, expected)
        _same(by_path, expected)
        assert not by_name.env_prior.flags.writeable


def test_an_edited_file_or_one_of_another_name_is_validated(packaged, validations, tmp_path):
    text = (SCENARIOS / "paper.yaml").read_text()
    edited = text.replace("search:           {budget: 60,", "search:           {budget: 59,", 1)
    assert edited != text
    (tmp_path / "paper.yaml").write_text(text)  # the packaged text under the packaged name: its entry
    assert load_scenario(tmp_path / "paper.yaml").mission("search").budget == 60
    assert validations == []
    (tmp_path / "paper.yaml").write_text(edited)
    assert load_scenario(tmp_path / "paper.yaml").mission("search").budget == 59
    assert validations == ["paper"]
    (tmp_path / "mine.yaml").write_text(text)  # the same text, another default name: another entry
    _same(load_scenario(tmp_path / "mine.yaml"), _validated("paper"))
    assert validations == ["paper", "mine"]


def test_entries_of_an_edited_package_are_not_used(packaged, validations, monkeypatch):
    stamp = scenario_cache._code_stamp()
    monkeypatch.setattr(scenario_cache, "_code_stamp", lambda: stamp + ";scenario.py:edited")
    _same(load_scenario("paper"), _validated("paper"))
    assert validations == ["paper"]


def test_unusable_entries_are_ignored_stale_ones_removed_and_the_switch_turns_them_off(packaged, validations,
                                                                                      monkeypatch):
    (packaged / "0123.pickle").write_bytes(b"an entry of an older package")
    build_packaged(packaged)
    assert not (packaged / "0123.pickle").exists()
    validations.clear()
    entry = packaged / scenario_cache._entry_name((SCENARIOS / "small.yaml").read_text(), "small")
    assert entry.exists() and entry.stat().st_mode & 0o777 == 0o644  # readable by every user
    entry.write_bytes(b"not a pickle")
    _same(load_scenario("small"), _validated("small"))
    assert validations == ["small"]
    monkeypatch.setenv(scenario_cache.PACKAGED_SWITCH, "0")
    load_scenario("paper")
    assert validations == ["small", "paper"]


@pytest.mark.parametrize("name", ["paper", "survey_box"])
def test_a_first_plan_with_the_cache_off_imports_no_parser_validator_or_raster_reader(packaged, name):
    heavy = ("yaml", "pydantic", "rasterio", "pyproj")
    code = ("import sys\nfrom pathlib import Path\nfrom search_planner.model import scenario_cache\n"
            f"scenario_cache.PACKAGED = Path({str(packaged)!r})\n"
            "from search_planner.cli.main import main\n"
            f"main(['plan', {name!r}, '--vehicle', 'search', '--method', 'proposed', '--json'])\n"
            f"print('@@', *sorted(m for m in {heavy!r} if m in sys.modules))\n")
    runs = {switch: subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                                   env={**os.environ, scenario_cache.PACKAGED_SWITCH: switch})
            for switch in ("1", "0")}
    imported = {switch: run.stdout.rsplit("@@", 1)[1].split() for switch, run in runs.items()}
    validating = ["pydantic", "pyproj", "rasterio", "yaml"] if name == "survey_box" else ["pydantic", "yaml"]
    assert imported == {"1": [], "0": validating}, runs["1"].stderr + runs["0"].stderr
    plans = [json.loads(run.stdout.rsplit("@@", 1)[0]) for run in runs.values()]
    for plan in plans:
        plan.pop("seconds")
    assert plans[0] == plans[1]


def test_compile_kernels_builds_the_entries_and_goes_on_when_it_cannot(tmp_path, monkeypatch, capsys):
    from search_planner.planning import compile_kernels

    monkeypatch.setattr(scenario_cache, "PACKAGED", tmp_path / "validated")
    assert compile_kernels.main(["--no-aot", "--no-jit-cache"]) == 0
    assert f"{len(packaged_scenarios())} packaged scenarios validated" in capsys.readouterr().out
    assert len(list((tmp_path / "validated").glob("*.pickle"))) == len(packaged_scenarios())
    (tmp_path / "a_file").write_text("")
    monkeypatch.setattr(scenario_cache, "PACKAGED", tmp_path / "a_file" / "validated")  # cannot be made
    assert compile_kernels.main(["--no-aot", "--no-jit-cache"]) == 0
    assert "packaged scenarios not validated (NotADirectoryError" in capsys.readouterr().err
