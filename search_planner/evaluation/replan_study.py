"""The results page section "re-planning in flight": open loop against ``--replan pass`` on the same
trials (common random numbers, so the comparison is paired), with a figure (docs/replanning.md)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from search_planner.evaluation.monte_carlo import MODES, Evaluation, EvaluationResult
from search_planner.evaluation.progress import ProgressBar
from search_planner.model.scenario import Scenario

LONG_BUDGET = 120


@dataclasses.dataclass
class ReplanComparison:
    """Open-loop and re-planning results of one scenario and mode, on the same trials."""

    label: str
    open_loop: EvaluationResult
    replanned: EvaluationResult


def run_comparison(scenario: Scenario, mode: str, trials: int, seed: int, jobs: int, label: str,
                   open_loop: EvaluationResult | None = None) -> ReplanComparison:
    """Both studies (the open-loop one reused when given: the same seed gives the same trials)."""
    if open_loop is None:
        bar = ProgressBar(f"{label} open loop") if ProgressBar.wanted() else None
        open_loop = Evaluation(scenario, mode).run(trials, seed, jobs=jobs, progress=bar)
    bar = ProgressBar(f"{label} --replan pass") if ProgressBar.wanted() else None
    replanned = Evaluation(scenario, mode, replan="pass").run(trials, seed, jobs=jobs, progress=bar)
    return ReplanComparison(label, open_loop, replanned)


def _paired(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """Mean of ``b - a``, its standard error, and the fraction of trials where they differ."""
    d = b - a
    return float(d.mean()), float(d.std(ddof=1) / np.sqrt(d.size)) if d.size > 1 else 0.0, float(np.mean(d != 0))


def comparison_table(c: ReplanComparison) -> list[str]:
    rows = ["| method | error open loop | error re-planned | Δ error (± s.e.) | perf open loop | perf re-planned "
            "| Δ perf (± s.e.) | trials changed | error reduction open → re-planned |",
            "|---|---|---|---|---|---|---|---|---|"]
    so, sr = c.open_loop.summary(), c.replanned.summary()
    for method in MODES[c.open_loop.mode]:
        de, se_e, changed_e = _paired(c.open_loop.error[method], c.replanned.error[method])
        dp, se_p, changed_p = _paired(c.open_loop.performance[method], c.replanned.performance[method])
        rows.append(f"| {method} | {so[method]['error_mean']:.4f} | {sr[method]['error_mean']:.4f} | "
                    f"{de:+.4f} ± {se_e:.4f} | {so[method]['perf_mean']:.3f} | {sr[method]['perf_mean']:.3f} | "
                    f"{dp:+.3f} ± {se_p:.3f} | {max(changed_e, changed_p):.1%} | "
                    f"{so[method]['error_reduction']:.1%} → {sr[method]['error_reduction']:.1%} |")
    return rows


def plot_comparisons(comparisons: list[ReplanComparison], path: Path) -> Path:
    """Mean error and mean actual performance per method, open loop vs re-planned, one panel pair per study."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(comparisons), figsize=(3.6 * len(comparisons), 5.2), squeeze=False)
    for col, c in enumerate(comparisons):
        methods = MODES[c.open_loop.mode]
        x = np.arange(len(methods))
        for row, (name, attr) in enumerate((("mean error", "error"), ("mean actual performance", "performance"))):
            ax = axes[row, col]
            for shift, result, colour, label in ((-0.2, c.open_loop, "0.6", "open loop"),
                                                 (0.2, c.replanned, "tab:blue", "re-planned each pass")):
                values = [getattr(result, attr)[m] for m in methods]
                means = [v.mean() for v in values]
                errs = [1.96 * v.std(ddof=1) / np.sqrt(v.size) if v.size > 1 else 0 for v in values]
                ax.bar(x + shift, means, 0.4, yerr=errs, color=colour, label=label, capsize=2)
            ax.set_xticks(x, methods, fontsize=7)
            ax.tick_params(labelsize=7)
            ax.set_title(f"{c.label}: {name}", fontsize=8)
            if row == 0 and col == 0:
                ax.legend(fontsize=6)
    fig.suptitle("Open loop vs re-planning after each pass (bars: means, whiskers: 95 % CI)", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def long_budget(scenario: Scenario) -> Scenario:
    """The scenario with a combined budget of ``LONG_BUDGET`` moves: room to re-visit rows."""
    missions = dict(scenario.missions)
    missions["combined"] = dataclasses.replace(missions["combined"], budget=LONG_BUDGET)
    return dataclasses.replace(scenario, name=f"{scenario.name}, combined budget {LONG_BUDGET}", missions=missions)
