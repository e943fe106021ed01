"""The results page section "re-planning in flight": open loop against ``--replan pass`` on the same
trials (common random numbers, so the comparison is paired), with a figure (docs/replanning.md)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from search_planner.evaluation.intervals import paired_difference_ci
from search_planner.evaluation.monte_carlo import Evaluation, EvaluationResult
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


def paired_change(a: np.ndarray, b: np.ndarray) -> tuple[float, tuple[float, float], float]:
    """Mean of ``b - a``, its paired 95 % interval, and the fraction of trials where they differ."""
    return float(np.mean(b - a)), paired_difference_ci(b, a), float(np.mean(b != a))


def _ci(value: float, ci, digits: int = 4, pct: bool = False, sign: str = "") -> str:
    if pct:
        return f"{value:{sign}.1%} [{ci[0]:.1%}, {ci[1]:.1%}]"
    return f"{value:{sign}.{digits}f} [{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]"


def comparison_table(c: ReplanComparison) -> list[str]:
    """One row per method: means, paired changes and error reductions, each with its 95 % interval."""
    rows = ["| method | error open loop | error re-planned | Δ error | perf open loop | perf re-planned "
            "| Δ perf | trials changed | error reduction open loop | error reduction re-planned |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    so, sr = c.open_loop.summary(), c.replanned.summary()
    for method in c.open_loop.error:
        de, ci_e, changed_e = paired_change(c.open_loop.error[method], c.replanned.error[method])
        dp, ci_p, changed_p = paired_change(c.open_loop.performance[method], c.replanned.performance[method])
        o, r = so[method], sr[method]
        rows.append(f"| {method} | {_ci(o['error_mean'], o['error_mean_ci'])} | "
                    f"{_ci(r['error_mean'], r['error_mean_ci'])} | {_ci(de, ci_e, sign='+')} | "
                    f"{_ci(o['perf_mean'], o['perf_mean_ci'], 3)} | {_ci(r['perf_mean'], r['perf_mean_ci'], 3)} | "
                    f"{_ci(dp, ci_p, 3, sign='+')} | {max(changed_e, changed_p):.1%} | "
                    f"{_ci(o['error_reduction'], o['error_reduction_ci'], pct=True)} | "
                    f"{_ci(r['error_reduction'], r['error_reduction_ci'], pct=True)} |")
    return rows


def plot_comparisons(comparisons: list[ReplanComparison], path: Path) -> Path:
    """Mean error and mean actual performance per method, open loop vs re-planned, one panel pair per study."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(comparisons), figsize=(3.6 * len(comparisons), 5.2), squeeze=False)
    for col, c in enumerate(comparisons):
        methods = list(c.open_loop.error)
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
