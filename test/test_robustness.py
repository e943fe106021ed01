"""``search-planner robustness`` (docs/trade-studies.md): the layout generator's guarantees, the shares
and their Wilson intervals, and each layout's numbers equal to ``evaluate`` on that layout."""

import json
from collections import deque

import numpy as np
import pytest
import yaml

from search_planner.cli.main import main
from search_planner.evaluation.robustness import LayoutTask, draw_layout, random_layout, summarise
from search_planner.model.scenario import scenario_text

REGIONS = ("A1", "A2", "A3", "A4", "A5")


def components(layout, label):
    """Number of 4-connected patches of ``label`` (breadth-first search)."""
    rows, cols = len(layout), len(layout[0])
    seen, count = set(), 0
    for r0 in range(rows):
        for c0 in range(cols):
            if layout[r0][c0] != label or (r0, c0) in seen:
                continue
            count += 1
            queue = deque([(r0, c0)])
            seen.add((r0, c0))
            while queue:
                r, c = queue.popleft()
                for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                    if 0 <= rr < rows and 0 <= cc < cols and layout[rr][cc] == label and (rr, cc) not in seen:
                        seen.add((rr, cc))
                        queue.append((rr, cc))
    return count


def test_layouts_have_every_region_as_one_patch():
    for seed in range(60):
        layout = random_layout(np.random.default_rng(seed), 10, 10, REGIONS)
        assert len(layout) == 10 and all(len(row) == 10 for row in layout)
        for label in REGIONS:
            assert components(layout, label) == 1, (seed, label)


def test_layouts_are_seeded_and_vary():
    a = random_layout(np.random.default_rng([7, 0]), 10, 10, REGIONS)
    assert a == random_layout(np.random.default_rng([7, 0]), 10, 10, REGIONS)
    assert a != random_layout(np.random.default_rng([7, 1]), 10, 10, REGIONS)


def test_regions_are_exchangeable():
    # the generator treats the regions symmetrically, so each covers 1/5 of the grid on average
    shares = np.array([[sum(row.count(label) for row in random_layout(np.random.default_rng(s), 10, 10, REGIONS))
                        for label in REGIONS] for s in range(400)]) / 100
    assert np.allclose(shares.mean(axis=0), 0.2, atol=0.03)
    assert shares.std(axis=0).min() > 0.05  # sizes vary from layout to layout
    with pytest.raises(ValueError):
        random_layout(np.random.default_rng(0), 2, 2, REGIONS)


def _entry(sep_entropy, comb_entropy, comb_lawn, sep_ci=(-1, 1), comb_ci=(-1, 1)):
    diff = lambda mean, ci: {"mean": mean, "ci": list(ci), "tied": mean == 0}  # noqa: E731
    return {"index": 0,
            "separate": {"error_reduction": {"proposed": 0.3, "entropy": 0.1, "none": 0.0, "calibrated": 0.3},
                         "difference": {"entropy": diff(sep_entropy, sep_ci)}},
            "combined": {"error_reduction": {"proposed": 0.3, "entropy": 0.2, "lawnmower": 0.4, "no-env": 0.0,
                                             "calibrated": 0.3},
                         "difference": {"entropy": diff(comb_entropy, comb_ci), "lawnmower": diff(comb_lawn, comb_ci)}}}


def test_summary_shares_and_wilson_intervals():
    layouts = [_entry(-0.1, -0.1, -0.2, (-0.2, -0.05), (-0.3, -0.1)),
               _entry(-0.1, -0.1, 0.05),
               _entry(-0.2, 0.1, -0.1, comb_ci=(0.05, 0.2)),
               _entry(0.1, -0.1, -0.1, sep_ci=(0.05, 0.2)),
               {"index": 4, "error": "RuntimeError: boom"}]
    out = summarise(layouts)
    assert out["layouts"] == 4 and out["failed"] == [{"index": 4, "error": "RuntimeError: boom"}]
    sep, comb = out["separate"], out["combined"]
    assert sep["proposed_beats_entropy"] == 0.75 and sep["count"] == 3
    # Wilson 3/4 at 95 % by hand: centre (0.75 + z^2/8) / (1 + z^2/4) = 0.62753, half width 0.32689
    assert sep["ci"] == pytest.approx([0.3006, 0.9544], abs=1e-4)
    assert sep["significant"]["share"] == 0.25 and sep["significantly_worse"]["share"] == 0.25
    assert comb["proposed_beats_entropy_and_lawnmower"] == 0.5  # the first and the fourth beat both
    assert comb["per_rival"]["entropy"]["share"] == 0.75 and comb["per_rival"]["lawnmower"]["share"] == 0.75
    assert "proposed_beats_entropy" not in comb and "per_rival" not in sep
    assert comb["significant"]["share"] == 0.25 and comb["significantly_worse"]["share"] == 0.25
    assert sep["error_reduction_quantiles"]["proposed"]["median"] == pytest.approx(0.3)


def test_each_layout_equals_evaluate_on_that_layout(capsys, tmp_path):
    argv = ["robustness", "small", "--layouts", "3", "--trials", "60", "--seed", "9", "--out", str(tmp_path)]
    assert main([*argv, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["layouts"] == 3 and set(summary) >= {"layouts", "separate", "combined"}
    assert 0 <= summary["separate"]["proposed_beats_entropy"] <= 1
    low, high = summary["combined"]["ci"]
    assert 0 <= low <= summary["combined"]["proposed_beats_entropy_and_lawnmower"] <= high <= 1
    written = json.loads((tmp_path / "robustness.json").read_text())
    assert written == summary and len(summary["per_layout"]) == 3
    assert (tmp_path / "robustness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    base = yaml.safe_load(scenario_text("small"))
    for entry in written["per_layout"]:
        layout, seed = draw_layout(LayoutTask(entry["index"], base, "small", 60, 9))
        assert entry["layout"] == [" ".join(row) for row in layout] and entry["trial_seed"] == seed
        text = scenario_text("small")
        start = text.index("layout:")
        end = text.index("missions:")
        path = tmp_path / f"layout{entry['index']}.yaml"
        path.write_text(text[:start] + "layout:\n" + "".join(f'  - "{row}"\n' for row in entry["layout"]) + text[end:])
        for mode in ("separate", "combined"):
            assert main(["evaluate", str(path), "--mode", mode, "--trials", "60", "--seed", str(seed), "--json"]) == 0
            alone = json.loads(capsys.readouterr().out)["methods"]
            assert entry[mode]["error_reduction"] == {m: row["error_reduction"] for m, row in alone.items()}


def test_bad_arguments_exit_2(capsys):
    assert main(["robustness", "small", "--layouts", "0", "--trials", "5"]) == 2
    assert "--layouts" in capsys.readouterr().err
    assert main(["robustness", "small", "--layouts", "2", "--trials", "1"]) == 2
    assert "--trials = 1" in capsys.readouterr().err
    assert main(["robustness", "small", "--layouts", "100001", "--trials", "5"]) == 2
    assert "--layouts = 100001: must be <= 100,000" in capsys.readouterr().err


def test_scenarios_without_random_layouts_exit_2(capsys, tmp_path):
    """A raster prior has no regions to lay out, and more regions than cells cannot all be placed:
    both are refused before any layout, naming the reason."""
    np.save(tmp_path / "p.npy", np.full((2, 2, 2), 0.5))
    doc = yaml.safe_load(scenario_text("small"))
    raster = {k: v for k, v in doc.items() if k not in ("regions", "layout")}
    raster["grid"] = {"resolution": 5.0, "origin": [0.0, 0.0]}
    raster["environment_prior"] = {"npy": "p.npy"}
    (tmp_path / "raster.yaml").write_text(yaml.safe_dump(raster))
    tiny = {**doc, "grid": {"rows": 1, "cols": 2, "resolution": 5.0}, "layout": ["M S"]}
    tiny["missions"] = {name: {**m, "budget": 2} for name, m in doc["missions"].items()}
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(tiny))
    for name, reason in (("raster.yaml", "must give regions and layout"), ("tiny.yaml", "3 regions do not fit")):
        assert main(["robustness", str(tmp_path / name), "--layouts", "2", "--trials", "5"]) == 2
        err = capsys.readouterr().err
        assert reason in err and name in err and "Traceback" not in err


def test_when_every_layout_fails_no_share_is_claimed(capsys, monkeypatch):
    """0 of 0 layouts is no share: the JSON gives null shares and intervals, the text says so, exit 1."""
    from search_planner.evaluation.monte_carlo import Evaluation

    def broken(*args, **kwargs):
        raise RuntimeError("planted failure")

    monkeypatch.setattr(Evaluation, "run", broken)
    assert main(["robustness", "small", "--layouts", "2", "--trials", "5", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["layouts"] == 0 and len(out["failed"]) == 2
    assert out["separate"]["proposed_beats_entropy"] is None and out["separate"]["ci"] is None
    assert out["combined"]["per_rival"]["lawnmower"] == {"share": None, "count": 0, "ci": None}
    assert main(["robustness", "small", "--layouts", "2", "--trials", "5"]) == 1
    assert "no layout succeeded" in capsys.readouterr().out
