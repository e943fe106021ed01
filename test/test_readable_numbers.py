"""What a survey engineer reads (docs/planning.md "Accuracy per cell", docs/scenario-file.md
"Units"): the geometric-mean accuracy per cell worked out by hand from the A_i(k) table of
``small``, lengths and durations, budgets in km and hours, and figures of survey-sized grids."""

import json
import math

import matplotlib.image
import pytest
import yaml

from search_planner.cli.main import main
from search_planner.model.scenario import ScenarioError, load_scenario, parse_scenario, scenario_text
from search_planner.model.units import duration_s, length_m, moves_text
from search_planner.planning.plan_accuracy import geometric_means, mean_accuracy
from search_planner.planning.planner import Planner

# small (scenarios/small.yaml): object prior (0.6, 0.4); V_k(w) from docs/scenarios.md's table via inspect:
# V_1 = 0.708 (mud), 0.904 (sand); V_2 = 0.75336, 0.92524; V_0 = max_x P(x) = 0.6
V = {"mud": (0.6, 0.708, 0.75336), "sand": (0.6, 0.904, 0.92524)}
REGIONS = {"M": (0.9, 0.1), "S": (0.2, 0.8), "U": (0.5, 0.5)}
LAYOUT = ["M M U S", "U S S M", "S U M M"]  # row 0 first


def hand_accuracy(region: str, k: int) -> float:
    """A_i(k) = sum_j p_j(i) V_k(w_j)."""
    p_mud, p_sand = REGIONS[region]
    return p_mud * V["mud"][k] + p_sand * V["sand"][k]


def test_v_table_of_small_by_hand():
    """V_1(mud) = sum_z max_x P(z|x) P(x) with one look: the detection model of docs/model.md gives
    the inspect table's value; here A_i(1) of region M is 0.9·0.708 + 0.1·0.904 = 0.7276 (inspect)."""
    assert hand_accuracy("M", 1) == pytest.approx(0.7276)
    assert hand_accuracy("U", 1) == pytest.approx(0.8060)
    assert hand_accuracy("S", 2) == pytest.approx(0.2 * 0.75336 + 0.8 * 0.92524)


def test_mean_cell_accuracy_of_the_small_search_plan_by_hand(capsys):
    assert main(["plan", "small", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    visits = [[0] * 4 for _ in range(3)]
    for r, c in plan["measured"]:
        visits[r][c] += 1
    terms = [hand_accuracy(LAYOUT[r].split()[c], visits[r][c]) for r in range(3) for c in range(4)]
    searched = [hand_accuracy(LAYOUT[r].split()[c], visits[r][c]) for r in range(3) for c in range(4) if visits[r][c]]
    assert plan["mean_cell_accuracy"] == pytest.approx(math.prod(terms) ** (1 / 12), rel=1e-4)
    assert plan["mean_searched_cell_accuracy"] == pytest.approx(math.prod(searched) ** (1 / len(searched)), rel=1e-4)
    # the objective is the log of the product over the area: exp(objective / K) is the mean over the area
    assert plan["mean_cell_accuracy"] == pytest.approx(math.exp(plan["objective"] / 12), rel=1e-9)
    # 14 moves of 5 m cells; no vehicle speed in small: no duration
    assert plan["length_m"] == 70.0
    assert "duration_s" not in plan


def test_characterization_plans_carry_no_cell_accuracy(capsys):
    assert main(["plan", "small", "--vehicle", "characterization", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert plan["mean_cell_accuracy"] is None and plan["mean_searched_cell_accuracy"] is None
    assert plan["length_m"] == plan["cost"] * 5.0


def test_geometric_means_pick_each_cells_visit_count():
    accuracy = [[0.5, 0.8], [0.5, 0.9], [0.25, 0.6]]  # three cells, k = 0..1
    means = geometric_means(accuracy, [[1, 0, 1]], [[0, 1, 0]], [[True, True, False]])
    # area: cells 0 and 1 (cell 2 outside the area): sqrt(0.8 · 0.5); searched: cell 0 (planned) and
    # cell 1 (searched before the plan, no further visit): sqrt(0.8 · 0.5) as well
    assert means.area == pytest.approx(math.sqrt(0.4))
    assert means.searched == pytest.approx(math.sqrt(0.4))
    assert (means.area_cells, means.searched_cells) == (2, 2)
    none = geometric_means(accuracy, [[0, 0, 0]], [[0, 0, 0]], [[True, True, True]])
    assert none.searched is None and none.area == pytest.approx((0.5 * 0.5 * 0.25) ** (1 / 3))


def test_combined_mean_uses_c_i():
    s = load_scenario("small")
    planner = Planner(s)
    result = planner.plan("combined")
    means = mean_accuracy(s, result, s.env_prior, planner.model)
    assert means.area == pytest.approx(math.exp(result.objective / s.n_cells), rel=1e-9)


def _small_with(**changes) -> dict:
    doc = yaml.safe_load(scenario_text("small"))
    for key, value in changes.items():
        section, _, leaf = key.partition("__")
        if leaf:
            doc.setdefault(section, {})[leaf] = value
        else:
            doc[section] = value
    return doc


def test_budgets_in_km_and_hours_round_down():
    doc = _small_with(vehicle={"speed": 1.5})
    doc["missions"]["search"]["budget"] = {"km": 0.0729}  # 72.9 m of 5 m cells: 14.58 -> 14 moves
    doc["missions"]["characterization"]["budget"] = {"hours": 0.01}  # 36 s at 1.5 m/s = 54 m -> 10 moves
    doc["missions"]["combined"]["budget"] = {"km": 0.3}  # exactly 60 moves (not 59 from 299.99999 m)
    s = parse_scenario(doc, "units")
    assert [s.mission(v).budget for v in ("search", "characterization", "combined")] == [14, 10, 60]
    assert length_m(s, 14) == 70.0
    assert duration_s(s, 14) == pytest.approx(70.0 / 1.5)
    assert moves_text(s, 14) == "14 moves (0.070 km, 0.01 h)"


@pytest.mark.parametrize(("budget", "speed", "shown"), [
    ({"hours": 1.0}, None, "missions.search.budget = {'hours': 1.0}: a budget in hours needs vehicle.speed"),
    ({"km": 1.0, "hours": 1.0}, 1.0, "give exactly one of 'km' or 'hours'"),
    ({"km": -1.0}, None, "missions.search.budget.km = -1.0: must be > 0"),
    ({"km": 1000.0}, None, "is 200000 moves of 5 m: must be at most 100000"),
    ({"miles": 3}, None, "missions.search.budget.miles = 3: unknown key"),
])
def test_bad_budgets_are_refused_with_the_key(budget, speed, shown):
    doc = _small_with(**({"vehicle": {"speed": speed}} if speed else {}))
    doc["missions"]["search"]["budget"] = budget
    with pytest.raises(ScenarioError, match=None) as caught:
        parse_scenario(doc, "bad")
    assert shown in str(caught.value)


def test_plan_text_and_json_with_a_vehicle_speed(tmp_path, capsys):
    path = tmp_path / "fast.yaml"
    path.write_text(yaml.safe_dump(_small_with(vehicle={"speed": 2.0})))
    assert main(["plan", str(path), "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert plan["duration_s"] == pytest.approx(70.0 / 2.0)
    assert main(["plan", str(path)]) == 0
    text = capsys.readouterr().out
    assert "length: 14 moves (0.070 km, 0.01 h) of a budget of 14 moves (0.070 km, 0.01 h)" in text
    assert "mean cell accuracy 0.7657 over the area (12 cells)" in text


def test_plan_figure_of_a_200_by_200_grid_has_no_cell_labels(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from search_planner.evaluation import figures

    saved = {}
    real_close = plt.close

    def keep(fig=None):  # look at the figure before it is closed
        if fig is not None:
            from matplotlib.text import Annotation  # the path's arrow head is one

            saved["texts"] = sum(1 for ax in fig.axes for t in ax.texts if not isinstance(t, Annotation))
            saved["legends"] = [t.get_text() for legend in fig.legends for t in legend.get_texts()]
            saved["title"] = fig._suptitle.get_text()
        real_close(fig)

    monkeypatch.setattr(figures.plt, "close", keep)
    assert main(["plan", "paper200", "--figure", str(tmp_path / "plan")]) == 0
    image = matplotlib.image.imread(tmp_path / "plan.png")
    assert image.shape[0] > 500
    assert saved["texts"] == 0  # 40,000 cells: no region or visit labels
    assert saved["legends"] == ["w1", "w2", "w3"]  # the seabed key
    assert "paper200: search / proposed plan" in saved["title"] and "100.000 km" in saved["title"]
    assert main(["plan", "small", "--figure", str(tmp_path / "small.png")]) == 0
    assert saved["texts"] == 12  # one region label a cell on a 3x4 grid


def test_geojson_path_properties_in_km_and_hours(tmp_path, capsys):
    doc = yaml.safe_load(scenario_text("paper"))
    doc["grid"].update(crs="EPSG:32619", origin=[499_995.0, 4_700_000.0])
    doc["vehicle"] = {"speed": 2.0}
    path = tmp_path / "utm.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "plan.geojson"
    assert main(["plan", str(path), "--geojson", str(out), "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    properties = json.loads(out.read_text())["features"][0]["properties"]
    # paper: 10 m cells; 2 m/s
    assert properties["length_km"] == pytest.approx(plan["cost"] * 10.0 / 1000.0)
    assert properties["duration_h"] == pytest.approx(plan["cost"] * 10.0 / 2.0 / 3600.0)
    assert plan["duration_s"] == pytest.approx(plan["cost"] * 5.0)
