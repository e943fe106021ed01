"""Figures of the trade studies (PNG, headless matplotlib): error reduction against a swept value with
95 % intervals, and the distribution of error reductions over random layouts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from search_planner.evaluation.monte_carlo import BASELINE, MODES  # noqa: E402


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def plot_sweep(payload: dict[str, Any], keys: list[str], mode: str, path: Path, title: str = "") -> Path:
    """Error reduction (top) and actual search performance (bottom) of every method against the first
    swept key, one column per combination of the other keys; bars are the 95 % intervals."""
    points = payload["points"]
    others = sorted({tuple(p["set"][k] for k in keys[1:]) for p in points}, key=str)
    fig, axes = plt.subplots(2, len(others), figsize=(4.6 * len(others), 6.4), squeeze=False)
    xs_all = [p["set"][keys[0]] for p in points]
    numeric = all(_is_number(x) for x in xs_all)
    categories = list(dict.fromkeys(map(str, xs_all)))
    rows = ((("error_reduction", 100.0, f"error reduction vs {BASELINE[mode]} (%)"),
             [m for m in MODES[mode] if m != BASELINE[mode]]),
            (("perf_mean", 1.0, "actual search performance"), list(MODES[mode])))
    for row, ((field, scale, ylabel), methods) in enumerate(rows):
        for ax, rest in zip(axes[row], others, strict=True):
            chosen = [p for p in points if tuple(p["set"][k] for k in keys[1:]) == rest and p.get("result")]
            for offset, method in enumerate(methods):
                x = np.array([p["set"][keys[0]] if numeric else categories.index(str(p["set"][keys[0]]))
                              for p in chosen], dtype=float)
                if numeric and len(x) > 1:
                    x = x + (offset - (len(methods) - 1) / 2) * 0.006 * (np.ptp(x) or 1.0)
                y = np.array([p["result"]["methods"][method][field] for p in chosen]) * scale
                ci = np.array([p["result"]["methods"][method][f"{field}_ci"] for p in chosen]).reshape(-1, 2) * scale
                ax.errorbar(x, y, yerr=np.abs(ci.T - y), marker="o", ms=3, capsize=2, lw=1, label=method)
            if row == 0:
                ax.axhline(0, color="grey", lw=0.6)
            if not numeric:
                ax.set_xticks(range(len(categories)), categories)
            ax.set_xlabel(keys[0], fontsize=8)
            ax.set_ylabel(ylabel, fontsize=8)
            ax.tick_params(labelsize=7)
            ax.set_title(", ".join(f"{k}={v}" for k, v in zip(keys[1:], rest, strict=True)) or mode, fontsize=8)
            ax.legend(fontsize=7)
    fig.suptitle(title or f"sweep, {mode} mode (bars: 95 % intervals)", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_robustness(per_layout: list[dict[str, Any]], path: Path) -> Path:
    """Per mode: histograms of each method's error reduction over the layouts, and proposed's
    paired error difference to each rival (left of 0: proposed errs less)."""
    good = [e for e in per_layout if "error" not in e]
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.4))
    for row, mode in enumerate(MODES):
        ax = axes[row, 0]
        methods = [m for m in MODES[mode] if m != BASELINE[mode]]
        data = [np.array([e[mode]["error_reduction"][m] for e in good]) * 100 for m in methods]
        lo = min((d.min() for d in data if d.size), default=0.0)
        hi = max((d.max() for d in data if d.size), default=1.0)
        bins = np.linspace(lo, hi if hi > lo else lo + 1, 30)
        for method, d in zip(methods, data, strict=True):
            ax.hist(d, bins=bins, histtype="step", lw=1.4, label=f"{method} (median {np.median(d):.0f} %)")
        ax.set_xlabel(f"error reduction vs {BASELINE[mode]} (%)", fontsize=8)
        ax.set_ylabel("layouts", fontsize=8)
        ax.set_title(f"{mode}: error reduction over {len(good)} layouts", fontsize=9)
        ax.legend(fontsize=7)
        ax = axes[row, 1]
        rivals = list(good[0][mode]["difference"]) if good else []
        for rival in rivals:
            d = np.array([e[mode]["difference"][rival]["mean"] for e in good])
            ax.hist(d, bins=30, histtype="step", lw=1.4,
                    label=f"proposed − {rival}: < 0 in {np.mean(d < 0):.0%}")
        ax.axvline(0, color="black", lw=0.8)
        ax.set_xlabel("mean paired error difference per layout", fontsize=8)
        ax.set_title(f"{mode}: proposed against its rivals", fontsize=9)
        ax.legend(fontsize=7)
    for ax in axes.ravel():
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
