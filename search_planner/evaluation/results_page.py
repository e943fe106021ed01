"""Regenerate ``docs/results.md`` and its figures: ``python -m search_planner.evaluation.results_page``
(``make results``). Runs the Monte Carlo study of the paper scenario in both modes."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

from search_planner.evaluation import claims
from search_planner.evaluation.calibration_page import paper_planes, plot_plane, results_section
from search_planner.evaluation.figures import evaluation_figures
from search_planner.evaluation.intervals import excludes_zero
from search_planner.evaluation.monte_carlo import BASELINE, Evaluation, EvaluationResult
from search_planner.evaluation.progress import ProgressBar
from search_planner.evaluation.replan_study import (
    LONG_BUDGET,
    ReplanComparison,
    comparison_table,
    long_budget,
    paired_change,
    plot_comparisons,
    run_comparison,
)
from search_planner.evaluation.robustness import run_robustness
from search_planner.evaluation.sweep import Axis, point_document, run_sweep
from search_planner.evaluation.trade_figures import plot_robustness
from search_planner.evaluation.trade_report import write_sweep
from search_planner.model.environment_loss import bayes_environment_estimate
from search_planner.model.scenario import Scenario, load_scenario, parse_scenario, scenario_text
from search_planner.parallel import map_chunks

SHARP = 0.99
PAPER_REDUCTION = claims.PAPER_REDUCTION
# The sensitivity study (docs/trade-studies.md): one axis at a time, everything else as in `paper`.
SENSITIVITY = {
    "separate": (Axis("environment_sensor.accuracy", (0.80, 0.85, 0.90, 0.95, 0.99)),
                 Axis("missions.characterization.budget", (15, 25, 35, 45, 55))),
    "combined": (Axis("environment_sensor.accuracy", (0.80, 0.85, 0.90, 0.95, 0.99)),
                 Axis("missions.combined.budget", (40, 50, 60, 70, 80))),
}


def environment_miss_rate(evaluation: Evaluation, method: str, trials: int, seed: int) -> float:
    """Fraction of searched cells where the combined vehicle's ``delta*_W`` is not the true environment,
    over the evaluation's own trials."""
    s = evaluation.scenario
    misses = searched = 0
    for t in range(trials):
        truth, tables = evaluation.draws(t, seed)
        counts, _, _, evidence = evaluation.fly(tables, truth, method)
        post, _ = evidence.object_posteriors(s)
        estimate = bayes_environment_estimate(evidence.environment_belief(s), post.max(axis=-1), s.over, s.under)
        mask = counts > 0
        misses += int(np.sum(estimate[mask] != truth.environment[mask]))
        searched += int(mask.sum())
    return misses / searched


def _ci(value: float, ci: list[float], pct: bool) -> str:
    if pct:
        return f"{value:.1%} [{ci[0]:.1%}, {ci[1]:.1%}]"
    return f"{value:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]"


def _table(result: EvaluationResult) -> list[str]:
    summary, q = result.summary(), result.quantiles()
    paper = PAPER_REDUCTION[result.mode]
    rows = ["| method | error mean [95 % CI] | error median | error q10–q90 | perf mean [95 % CI] | perf median "
            "| error reduction [95 % CI] | paper |", "|---|---|---|---|---|---|---|---|"]
    for method, r in summary.items():
        ref = f"{paper[method]:.0%}" if method in paper else ("baseline" if method == BASELINE[result.mode] else "—")
        rows.append(f"| {method} | {_ci(r['error_mean'], r['error_mean_ci'], False)} | {r['error_median']:.4f} | "
                    f"{q[method]['error'][0]:.3f}–{q[method]['error'][3]:.3f} | "
                    f"{_ci(r['perf_mean'], r['perf_mean_ci'], False)} | {r['perf_median']:.3f} | "
                    f"**{_ci(r['error_reduction'], r['error_reduction_ci'], True)}** | {ref} |")
    return rows


def _reading(c: ReplanComparison) -> str:
    """What the paired numbers of one study say, method by method: a change is stated only where the
    95 % interval of the paired difference excludes 0."""
    parts = []
    for method in c.open_loop.error:
        d_err = c.replanned.error[method] - c.open_loop.error[method]
        d_perf = c.replanned.performance[method] - c.open_loop.performance[method]
        changed = float(np.mean((d_err != 0) | (d_perf != 0)))
        if method == "lawnmower":
            parts.append("`lawnmower`: not re-planned (the same path)")
            continue
        if changed == 0:
            parts.append(f"`{method}`: no trial changes (every re-plan keeps the rest of the open-loop path)")
            continue
        words = []
        for name, key, better in (("error", "error", -1), ("actual performance", "performance", 1)):
            mean, ci, _ = paired_change(getattr(c.open_loop, key)[method], getattr(c.replanned, key)[method])
            side = excludes_zero(ci)
            interval = f"{mean:+.4f} [{ci[0]:.4f}, {ci[1]:.4f}]"
            if side == 0:
                words.append(f"{name} unchanged within noise ({interval})")
            else:
                words.append(f"{name} {'better' if side == better else 'worse'}: {interval}")
        parts.append(f"`{method}`: {changed:.1%} of the trials end differently; " + ", ".join(words))
    return f"- **{c.label}**: " + "; ".join(parts) + "."


def replanning_section(scenario: Scenario, open_results: dict[str, EvaluationResult], trials: dict[str, int],
                       seed: int, jobs: int, out: Path) -> list[str]:
    """The "re-planning in flight" section: open loop vs ``--replan pass``, both modes, plus the
    combined mission with a longer budget (room to re-visit rows), with a figure. ``trials`` per
    study: ``combined``, ``separate``, ``long``."""
    comparisons = []
    for mode in ("combined", "separate"):
        reuse = open_results.get(mode)
        reuse = reuse if reuse is not None and reuse.trials == trials[mode] else None
        comparisons.append(run_comparison(scenario, mode, trials[mode], seed, jobs, f"paper {mode}", reuse))
    comparisons.append(run_comparison(long_budget(scenario), "combined", trials["long"], seed, jobs,
                                      f"paper combined, budget {LONG_BUDGET}"))
    figure = plot_comparisons(comparisons, out / "figures" / "paper_replanning.png")
    lines = [
        "## Re-planning in flight",
        "",
        "Open loop (every path planned before the mission, as above) against `--replan pass`: every vehicle",
        "whose method optimises re-plans the rest of its mission from its state after each completed pass, on",
        "everything measured so far (docs/replanning.md). Both runs use the same trials and the same pre-drawn",
        "measurement for the v-th visit of a cell, so the differences are paired: Δ = re-planned − open loop,",
        "with the 95 % interval of the paired mean; every mean and error reduction has its 95 % interval",
        "(docs/trade-studies.md). A change is stated only where the interval of Δ excludes 0. The lawnmower",
        "is not re-planned. One study:",
        f"`search-planner evaluate paper --mode MODE --trials N --seed {seed} --replan pass`.",
        "",
    ]
    for c in comparisons:
        lines += [f"### {c.label} ({c.replanned.trials:,} trials; the re-planning run took "
                  f"{c.replanned.seconds:.0f} s on {jobs} process(es))", "", *comparison_table(c), ""]
    lines += [f"![paper_replanning]({figure.relative_to(out).as_posix()})", "", "### Reading", ""]
    lines += [_reading(c) for c in comparisons]
    lines += [
        "",
        "Re-planning can only help where what has been measured changes which cells are worth the remaining",
        "moves. In the lanes model a second look at a cell costs a whole row (a U-turn and a full pass), and",
        "the evidence changes the values of the cells already flown, so with the paper's budget of 60 moves",
        "(five passes over ten rows) the rest of the open-loop plan, over fresh rows, tends to stay the best",
        "use of the moves left (how often it did is in the bullets above: a trial counts as changed when its error or",
        f"performance differs). With {LONG_BUDGET} moves the vehicle has to revisit rows, and which rows to",
        "revisit is what the measurements inform: that is where re-planning changes paths. Whether a change",
        "lowers the error or raises the actual performance is a separate question, answered by the table:",
        "each method optimises its own objective (expected estimated accuracy, entropy), not the error or",
        "the actual performance measured here.",
    ]
    return lines


def comparisons_table(result: EvaluationResult) -> list[str]:
    """Every pair of methods: paired differences with intervals, and the verdict they allow."""
    rows = ["| A − B | error difference [95 % CI] | who errs less | perf difference [95 % CI] | who performs better |",
            "|---|---|---|---|---|"]
    for c in result.comparisons():
        a, b = c["a"], c["b"]
        err_side = excludes_zero(c["error_difference_ci"])
        perf_side = excludes_zero(c["perf_difference_ci"])
        identical = np.array_equal(result.performance[a], result.performance[b])
        better = "identical in every trial" if identical else {1: a, -1: b, 0: "not distinguishable"}[perf_side]
        rows.append(f"| {a} − {b} | {_ci(c['error_difference'], c['error_difference_ci'], False)} | "
                    f"{ {-1: a, 1: b, 0: 'not distinguishable'}[err_side] } | "
                    f"{_ci(c['perf_difference'], c['perf_difference_ci'], False)} | "
                    f"{better} |")
    return rows


def mode_section(mode: str, result: EvaluationResult, figures: list[Path], jobs: int) -> list[str]:
    title = {"combined": "Both sensors on one vehicle (combined)",
             "separate": "Sensors on separate vehicles (separate)"}[mode]
    lines = [f"## {title}", "", *_table(result), "",
             f"{result.trials:,} trials in {result.seconds:.1f} s on {jobs} process(es). Paired differences "
             "(same trials; a verdict only where the 95 % interval excludes 0):", "",
             *comparisons_table(result), ""]
    lines += [f"![{p.stem}]({p.as_posix()})" for p in figures]
    return [*lines, ""]


def differences_section(results: dict[str, EvaluationResult], evaluation: Evaluation, miss: float,
                        miss_trials: int) -> list[str]:
    s_comb, comps = results["combined"].summary(), results["combined"].comparisons()
    n_searched = int(np.count_nonzero(evaluation.counts["proposed"]))
    # where proposed's reduction stands against each rival's: only what the paired interval allows
    place = {1: "below", -1: "above", 0: "not distinguishable from"}
    against = " and ".join(f"{place[claims.error_side(comps, 'proposed', m)]} {m}'s "
                           f"({s_comb[m]['error_reduction']:.0%})" for m in ("entropy", "lawnmower"))
    return [
        "## Where ours differ from the paper, and why",
        "",
        f"- **Combined, proposed error reduction**: {s_comb['proposed']['error_reduction']:.0%} here against 85 % "
        f"in the paper, {against}. The error is the "
        "`|Σ log â − Σ log a|` over the searched cells (docs/evaluation.md). It is zero in a trial only if "
        "`δ*_W` picks the true environment in every searched cell. With one environment measurement per cell "
        f"and sensor accuracies 0.90–0.94, `δ*_W` misses the true environment in {miss:.1%} of the cells the "
        f"proposed path searches (measured over {miss_trials:,} trials), i.e. {miss * n_searched:.1f} of its "
        f"{n_searched} searched cells per trial; all of them are right in only about "
        f"{(1 - miss) ** n_searched:.0%} of the trials. The paper's figures plot 'the negative log of the "
        "results' of products of accuracies and do not define the error more precisely; a signed or "
        "product-scale error would give different reductions.",
        "- The reduction a path achieves scales with how many *uncertain* cells it searches: the proposed "
        "path maximises expected estimated accuracy and goes for A2/A5, which carry environment uncertainty, "
        "while the lawnmower spends much of its budget on A1 (known, no error possible). This makes the "
        "layout decisive, and ours is a reconstruction (docs/scenarios.md): the paper's figure is not "
        "available. The random-layout study below measures how much the orderings depend on it.",
        "- Separate vehicles: our reductions are smaller than the paper's, for the same two reasons.",
        "",
    ]


def sensitivity_section(sweeps: dict[str, dict[str, dict]], trials: int, seed: int,
                        figures: list[Path]) -> list[str]:
    """Tables and plots of the one-axis sweeps (``search-planner sweep``)."""
    lines = ["## Sensitivity: environment-sensor accuracy and budget", "",
             f"Built with `search-planner sweep paper --mode MODE --set KEY=V1,… --trials {trials} --seed {seed}`: "
             "one key at a time, everything else as in `paper`. `environment_sensor.accuracy` sets every "
             "`a_ii` (the paper: 0.90/0.92/0.94). The budget swept is the characterization vehicle's in separate "
             "mode and the one vehicle's in combined mode (where there is no characterization leg: its "
             "budget is the characterization budget). Cells: error reduction [95 % CI]; last column: the rivals "
             "proposed errs significantly less than (paired interval below 0) / significantly more than.", ""]
    for mode, per_key in sweeps.items():
        for key, payload in per_key.items():
            methods = list(payload["points"][0]["result"]["methods"]) if payload["points"][0]["result"] else []
            lines += [f"**{mode}, `{key}`**", "",
                      "| " + " | ".join([key, *methods, "proposed beats / loses to"]) + " |",
                      "|" + "---|" * (len(methods) + 2)]
            for point in payload["points"]:
                value = point["set"][key]
                if point.get("result") is None:
                    lines.append(f"| {value} | failed: {point.get('error')} |")
                    continue
                rows = point["result"]["methods"]
                wins, losses = claims.proposed_record(point["result"]["comparisons"])
                lines.append("| " + " | ".join([str(value), *(_ci(rows[m]["error_reduction"],
                                                                     rows[m]["error_reduction_ci"], True)
                                                                 for m in methods),
                                                 f"{', '.join(wins) or '—'} / {', '.join(losses) or '—'}"]) + " |")
            lines.append("")
    lines += [f"![{p.stem}]({p.as_posix()})" for p in figures]
    return [*lines, ""]


def robustness_section(summary: dict, layouts: int, trials: int, seed: int, figure: Path) -> list[str]:
    sep, comb = summary["separate"], summary["combined"]

    def share(entry: dict) -> str:
        return f"{entry['share']:.1%} [{entry['ci'][0]:.1%}, {entry['ci'][1]:.1%}]"

    def headline(section: dict, key: str) -> str:
        return f"{section[key]:.1%} [{section['ci'][0]:.1%}, {section['ci'][1]:.1%}]"

    rows = ["| mode | proposed errs less than | share of layouts [95 % Wilson] | significantly less | "
            "significantly more | same errors (same path) |", "|---|---|---|---|---|---|",
            f"| separate | entropy | {headline(sep, 'proposed_beats_entropy')} | {share(sep['significant'])} | "
            f"{share(sep['significantly_worse'])} | {share(sep['tied'])} |",
            f"| combined | entropy and lawnmower | {headline(comb, 'proposed_beats_entropy_and_lawnmower')} | "
            f"{share(comb['significant'])} | {share(comb['significantly_worse'])} | {share(comb['tied'])} |",
            f"| combined | entropy | {share(comb['per_rival']['entropy'])} | | | |",
            f"| combined | lawnmower | {share(comb['per_rival']['lawnmower'])} | | | |"]
    quantiles = ["| mode | method | median error reduction | q10 – q90 over layouts |", "|---|---|---|---|"]
    for mode in ("separate", "combined"):
        for method, q in summary[mode]["error_reduction_quantiles"].items():
            if method != BASELINE[mode] and q:
                quantiles.append(f"| {mode} | {method} | {q['median']:.1%} | {q['q10']:.1%} – {q['q90']:.1%} |")
    failed = summary["failed"]
    return ["## Beyond one layout: random region layouts", "",
            f"`search-planner robustness paper --layouts {layouts} --trials {trials} --seed {seed}`: {layouts} "
            "random layouts of the five regions (each region one 4-connected patch, seeded flood fill; "
            "docs/trade-studies.md), every other setting as in `paper`, both modes, "
            f"{trials} trials per layout and mode. A layout counts for proposed when its mean error (on that "
            "layout's trials) is below the rival's; the 'significantly' columns use the paired interval.", "",
            *rows, "", *quantiles, "",
            *([f"{len(failed)} layout(s) failed: " + "; ".join(f"{f['index']}: {f['error']}" for f in failed), ""]
              if failed else []),
            f"![{figure.stem}]({figure.as_posix()})", ""]


def write_page(out: Path, trials: int, seed: int, jobs: int, sweep_trials: int, layouts: int,
               layout_trials: int, scheduler: str | None = None,
               replan_trials: dict[str, int | None] | None = None) -> Path:
    """The page; ``replan_trials`` overrides the trials of the re-planning studies (keys as
    :func:`replanning_section`; default: ``trials``, and at most 2,000 for ``long``)."""
    studies = {"combined": trials, "separate": trials, "long": min(trials, 2000)}
    studies.update({k: v for k, v in (replan_trials or {}).items() if v is not None})
    scenario = load_scenario("paper")
    document = yaml.safe_load(scenario_text("paper"))
    figures = out / "figures"

    def mapper(func, chunks, progress=None):
        return map_chunks(func, chunks, jobs=jobs, scheduler=scheduler, progress=progress)

    def bar(label: str) -> ProgressBar | None:
        return ProgressBar(label) if ProgressBar.wanted() else None

    evaluations, results, mode_lines = {}, {}, []
    for mode in ("combined", "separate"):
        evaluations[mode] = Evaluation(scenario, mode)
        results[mode] = evaluations[mode].run(trials, seed, jobs=jobs, progress=bar(f"results {mode}"))
        paths = evaluation_figures(scenario, evaluations[mode].paths, results[mode], figures)
        mode_lines += mode_section(mode, results[mode], [p.relative_to(out) for p in paths], jobs)
    sharp_doc = point_document(document, {"environment_sensor.accuracy": SHARP})
    sharp = Evaluation(parse_scenario(sharp_doc, "paper"), "combined").run(trials, seed, jobs=jobs,
                                                                            progress=bar("sharp sensor"))
    sweeps: dict[str, dict[str, dict]] = {}
    sweep_figures = []
    for mode, axes in SENSITIVITY.items():
        sweeps[mode] = {}
        for axis in axes:
            payload = run_sweep(document, "paper", [axis], mode, sweep_trials, seed, mapper,
                                bar(f"sweep {mode} {axis.key}"))
            stem = f"sensitivity_{mode}_{'budget' if axis.key.endswith('budget') else 'accuracy'}"
            written = write_sweep(payload, [axis.key], mode, figures, stem)
            sweep_figures.append(written[-1].relative_to(out))
            sweeps[mode][axis.key] = payload
    robust, per_layout = run_robustness(document, "paper", layouts, layout_trials, seed, mapper,
                                        bar("random layouts"))
    robust_figure = plot_robustness(per_layout, figures / "robustness_layouts.png").relative_to(out)
    miss_trials = min(trials, 2000)
    miss = environment_miss_rate(evaluations["combined"], "proposed", miss_trials, seed)
    lines = [
        "# Results: the paper's Monte Carlo study",
        "",
        "Regenerate with `make results` (`python -m search_planner.evaluation.results_page`): the packaged `paper`",
        f"scenario, {trials:,} trials per mode, seed {seed}; the same numbers come from",
        f"`search-planner evaluate paper --mode MODE --trials {trials} --seed {seed}` for any `--jobs`.",
        "Definitions: docs/evaluation.md; intervals: docs/trade-studies.md (95 %, normal for means and paired",
        "differences, delta method for error reductions, Wilson for shares of layouts). Error reduction =",
        "1 − mean error / mean error of the baseline (`no-env` for combined, `none` for separate); the paper's",
        "figures are in the last column. The verdict on each of the paper's claims is in the last section.",
        "",
        *mode_lines,
        *differences_section(results, evaluations["combined"], miss, miss_trials),
        *sensitivity_section(sweeps, sweep_trials, seed, sweep_figures),
        *robustness_section(robust, layouts, layout_trials, seed, robust_figure),
        *claims.claims_section(evaluations, results, sharp, SHARP, sweeps, robust),
    ]
    lines += replanning_section(scenario, results, studies, seed, jobs, out)
    planes = paper_planes({"combined": trials, "separate": min(trials, 2000)}, seed, jobs, scheduler)
    lines += ["", *results_section(planes, plot_plane(planes, figures / "calibration_plane.png").relative_to(out)
                                   .as_posix())]
    out.mkdir(parents=True, exist_ok=True)
    page = out / "results.md"
    page.write_text("\n".join(lines) + "\n")
    return page


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m search_planner.evaluation.results_page", description=__doc__)
    parser.add_argument("--trials", type=int, default=10_000, help="trials per mode of the main study")
    parser.add_argument("--sweep-trials", type=int, default=2_000, help="trials per sensitivity point")
    parser.add_argument("--layouts", type=int, default=200, help="random layouts")
    parser.add_argument("--layout-trials", type=int, default=200, help="trials per layout and mode")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2)
    for study, default in (("combined", "--trials"), ("separate", "--trials"), ("long", "min(--trials, 2000)")):
        parser.add_argument(f"--replan-{study}-trials", type=int,
                            help=f"trials of the {study} re-planning study (default: {default}; long = the "
                                 f"combined mission with budget {LONG_BUDGET})")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run sweeps and layouts on this Dask cluster")
    parser.add_argument("--out", default="docs", help="folder for results.md and figures/ (default: docs)")
    args = parser.parse_args(argv)
    replan = {study: getattr(args, f"replan_{study}_trials") for study in ("combined", "separate", "long")}
    print(write_page(Path(args.out), args.trials, args.seed, args.jobs, args.sweep_trials, args.layouts,
                     args.layout_trials, args.scheduler, replan))
    return 0


if __name__ == "__main__":
    sys.exit(main())
