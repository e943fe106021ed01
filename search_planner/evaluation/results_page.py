"""Regenerate ``docs/results.md`` and its figures: ``python -m search_planner.evaluation.results_page``
(``make results``). Runs the Monte Carlo study of the paper scenario in both modes."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from search_planner.evaluation.figures import evaluation_figures
from search_planner.evaluation.monte_carlo import BASELINE, Evaluation, EvaluationResult
from search_planner.evaluation.progress import ProgressBar
from search_planner.model.environment_loss import bayes_environment_estimate
from search_planner.model.likelihood import environment_sensor_from_accuracy
from search_planner.model.scenario import load_scenario

SHARP = 0.99
PAPER_REDUCTION = {"combined": {"proposed": 0.85, "entropy": 0.56, "lawnmower": 0.60},
                   "separate": {"proposed": 0.60, "entropy": 0.16}}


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


def _table(result: EvaluationResult) -> list[str]:
    summary, q = result.summary(), result.quantiles()
    paper = PAPER_REDUCTION[result.mode]
    rows = ["| method | error mean | error median | error q10–q90 | perf mean | perf median | error reduction "
            "| paper |", "|---|---|---|---|---|---|---|---|"]
    for method, r in summary.items():
        ref = f"{paper[method]:.0%}" if method in paper else ("baseline" if method == BASELINE[result.mode] else "—")
        rows.append(f"| {method} | {r['error_mean']:.4f} | {r['error_median']:.4f} | "
                    f"{q[method]['error'][0]:.3f}–{q[method]['error'][3]:.3f} | {r['perf_mean']:.3f} | "
                    f"{r['perf_median']:.3f} | **{r['error_reduction']:.1%}** | {ref} |")
    return rows


def write_page(out: Path, trials: int, seed: int, jobs: int) -> Path:
    scenario = load_scenario("paper")
    figures = out / "figures"
    sections, results = [], {}
    for mode in ("combined", "separate"):
        evaluation = Evaluation(scenario, mode)
        progress = ProgressBar(f"results {mode}") if ProgressBar.wanted() else None
        result = evaluation.run(trials, seed, jobs=jobs, progress=progress)
        results[mode] = (evaluation, result)
        paths = evaluation_figures(scenario, evaluation.paths, result, figures)
        sections.append((mode, result, [p.relative_to(out) for p in paths]))
    sharp = dataclasses.replace(scenario, name="paper, environment sensor 0.99",
                                env_sensor=environment_sensor_from_accuracy(np.full(scenario.n_env, SHARP)))
    sharp_results = {}
    for mode in ("combined", "separate"):
        progress = ProgressBar(f"sensitivity {mode}") if ProgressBar.wanted() else None
        sharp_results[mode] = Evaluation(sharp, mode).run(trials, seed, jobs=jobs, progress=progress)
    evaluation, combined = results["combined"]
    miss = environment_miss_rate(evaluation, "proposed", min(trials, 2000), seed)
    n_searched = int(np.count_nonzero(evaluation.counts["proposed"]))
    s_comb, s_sep = combined.summary(), results["separate"][1].summary()
    lines = [
        "# Results: the paper's Monte Carlo study",
        "",
        "Regenerate with `make results` (`python -m search_planner.evaluation.results_page`): the packaged `paper`",
        f"scenario, {trials:,} trials per mode, seed {seed}; the same numbers come from",
        f"`search-planner evaluate paper --mode MODE --trials {trials} --seed {seed}` for any `--jobs`.",
        "Definitions: docs/evaluation.md. Error reduction = 1 − mean error / mean error of the baseline",
        "(`no-env` for combined, `none` for separate); the paper's figures are in the last column.",
        "",
    ]
    for mode, result, paths in sections:
        title = {"combined": "Both sensors on one vehicle (combined)",
                 "separate": "Sensors on separate vehicles (separate)"}[mode]
        lines += [f"## {title}", "", *_table(result), "",
                  f"{result.trials:,} trials in {result.seconds:.1f} s on {jobs} process(es).", ""]
        lines += [f"![{p.stem}]({p.as_posix()})" for p in paths]
        lines.append("")
    lines += [
        "## Where ours differ from the paper, and why",
        "",
        "What agrees:",
        "",
        f"- **Separate vehicles, the paper's main claim**: characterizing where the proposed gain points "
        f"reduces the error more than entropy does ({s_sep['proposed']['error_reduction']:.0%} vs "
        f"{s_sep['entropy']['error_reduction']:.0%}; paper 60 % vs 16 %).",
        f"- **Combined, performance**: the proposed path equals the no-env path, so their actual search "
        f"performance is identical trial by trial ({s_comb['proposed']['perf_mean']:.3f} both), as the paper "
        f"notes for its Figs. 4 b.1 and b.4; the lawnmower has by far the worst actual performance "
        f"({s_comb['lawnmower']['perf_mean']:.2f}) because it spends its budget on A1, the least informative "
        f"seabed.",
        "- The lawnmower's error is lower than entropy's, as in the paper, because it searches A1 where the "
        "environment is known.",
        "",
        "What does not:",
        "",
        f"- **Combined, proposed error reduction**: {s_comb['proposed']['error_reduction']:.0%} here against 85 % "
        f"in the paper, and below entropy ({s_comb['entropy']['error_reduction']:.0%}) and lawnmower "
        f"({s_comb['lawnmower']['error_reduction']:.0%}). The error is the "
        "`|Σ log â − Σ log a|` over the searched cells. It is zero in a trial only if `δ*_W` picks the "
        "true environment in every searched cell. With one environment measurement per cell and "
        "sensor accuracies 0.90–0.94, "
        f"`δ*_W` misses the true environment in {miss:.1%} of the cells the proposed path searches "
        f"(measured here over {min(trials, 2000):,} trials), i.e. {miss * n_searched:.1f} of its {n_searched} "
        f"searched cells per trial; all of them are right in only about {(1 - miss) ** n_searched:.0%} of the "
        "trials. With the paper's sensor accuracies, its remark that the error is 'very close to zero' in many "
        "trials is therefore not reproduced under these definitions; with a sharper sensor it is (the "
        "sensitivity study below). The paper's figures plot 'the negative log of the results' of "
        "products of accuracies and do not define the error more precisely; a signed or product-scale error "
        "would give different reductions.",
        "- The reduction a path achieves scales with how many *uncertain* cells it searches: the proposed "
        "path maximises expected estimated accuracy and goes for A2/A5, which carry environment uncertainty, "
        "while the lawnmower spends much of its budget on A1 (known, no error possible). This makes the "
        "layout decisive, and ours is a reconstruction (docs/scenarios.md): the paper's figure is not "
        "available.",
        "- Separate vehicles: our reductions are smaller than the paper's, for the same two reasons.",
        "",
        f"## Sensitivity: a sharper environment sensor ({SHARP})",
        "",
        f"The same study with every `a_ii = {SHARP}` instead of 0.90/0.92/0.94 (all else equal), "
        f"{trials:,} trials per mode. It tests the explanation above: if the combined gap is the "
        "environment sensor's error rate, a sharper sensor should close it.",
        "",
        *_table(sharp_results["combined"]),
        "",
        *_table(sharp_results["separate"]),
        "",
        f"With the sharper sensor the combined proposed method reaches "
        f"{sharp_results['combined'].summary()['proposed']['error_reduction']:.0%} (paper: 85 %), and its "
        f"median error is {sharp_results['combined'].summary()['proposed']['error_median']:.3f}, which is the "
        "paper's 'very close to zero in many trials'. The combined results are governed by the environment "
        "sensor's accuracy more than by the choice of path. The separate-vehicle ordering (proposed well ahead "
        "of entropy) holds at both accuracies.",
    ]
    out.mkdir(parents=True, exist_ok=True)
    page = out / "results.md"
    page.write_text("\n".join(lines) + "\n")
    return page


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m search_planner.evaluation.results_page", description=__doc__)
    parser.add_argument("--trials", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default="docs", help="folder for results.md and figures/ (default: docs)")
    args = parser.parse_args(argv)
    print(write_page(Path(args.out), args.trials, args.seed, args.jobs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
