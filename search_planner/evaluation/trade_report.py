"""Readable output and files of ``search-planner sweep`` and ``search-planner robustness``."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from search_planner.evaluation.monte_carlo import MODES
from search_planner.evaluation.robustness import RIVALS

CSV_FIELDS = ("error_mean", "error_mean_ci", "perf_mean", "perf_mean_ci", "error_reduction", "error_reduction_ci")


def _pct(value: float, ci: list[float]) -> str:
    return f"{value:6.1%} [{ci[0]:6.1%}, {ci[1]:6.1%}]"


def _value(value: float, ci: list[float]) -> str:
    return f"{value:7.3f} [{ci[0]:7.3f}, {ci[1]:7.3f}]"


def format_sweep(payload: dict[str, Any], mode: str, written: list[Path]) -> str:
    """One line per point: the assignments, then each method's error reduction and actual search
    performance, each with its 95 % interval."""
    methods = MODES[mode]
    names = [", ".join(f"{k}={v}" for k, v in point["set"].items()) for point in payload["points"]]
    width = max(len("point"), *map(len, names))
    columns = [f"{m}: {what}" for m in methods for what in ("error reduction", "performance")]
    lines = [f"sweep, {mode} mode: per method the error reduction and the actual search performance "
             "(mean), each [95 % interval]", "",
             "  ".join(["point".ljust(width), *(c.ljust(26) for c in columns)]).rstrip()]
    for name, point in zip(names, payload["points"], strict=True):
        if point.get("result") is None:
            lines.append(f"{name.ljust(width)}  FAILED: {point.get('error', '')}")
            continue
        rows = point["result"]["methods"]
        cells = []
        for m in methods:
            cells += [_pct(rows[m]["error_reduction"], rows[m]["error_reduction_ci"]).ljust(26),
                      _value(rows[m]["perf_mean"], rows[m]["perf_mean_ci"]).ljust(26)]
        lines.append("  ".join([name.ljust(width), *cells]).rstrip())
    if written:
        lines += ["", "written:", *[f"  {p}" for p in written]]
    return "\n".join(lines)


def write_sweep(payload: dict[str, Any], keys: list[str], mode: str, folder: Path, stem: str = "sweep"
                ) -> list[Path]:
    """``<stem>.json`` (the ``--json`` object), ``<stem>.csv`` (one row per point and method) and the plot."""
    from search_planner.evaluation.trade_figures import plot_sweep

    folder.mkdir(parents=True, exist_ok=True)
    json_path, csv_path = folder / f"{stem}.json", folder / f"{stem}.csv"
    json_path.write_text(json.dumps(payload, indent=1, allow_nan=False) + "\n")
    with csv_path.open("w", newline="") as stream:
        writer = csv.writer(stream)
        header = [*keys, "method"]
        for field in CSV_FIELDS:
            header += [f"{field[:-3]}_low", f"{field[:-3]}_high"] if field.endswith("_ci") else [field]
        writer.writerow([*header, "error"])
        for point in payload["points"]:
            values = [point["set"][k] for k in keys]
            if point.get("result") is None:
                writer.writerow([*values, "", *[""] * (len(header) - len(keys) - 1), point.get("error", "")])
                continue
            for method, row in point["result"]["methods"].items():
                cells = []
                for field in CSV_FIELDS:
                    cells += row[field] if field.endswith("_ci") else [row[field]]
                writer.writerow([*values, method, *cells, ""])
    plot = plot_sweep(payload, keys, mode, folder / f"{stem}.png")
    return [json_path, csv_path, plot]


def _share(entry: dict[str, Any]) -> str:
    return f"{entry['share']:.1%} ({entry['ci'][0]:.1%}–{entry['ci'][1]:.1%})"


def format_robustness(summary: dict[str, Any], trials: int, written: list[Path]) -> str:
    lines = [f"robustness: {summary['layouts']} random layouts, {trials} trials per layout and mode", ""]
    shown = RIVALS if summary["layouts"] else {}  # no layout succeeded: no share to give
    for mode, rivals in shown.items():
        section = summary[mode]
        key = "proposed_beats_" + "_and_".join(rivals)
        ci = section["ci"]
        lines.append(f"{mode}: proposed errs less than {' and '.join(rivals)} on {section[key]:.1%} of layouts "
                     f"(95 % Wilson interval {ci[0]:.1%}–{ci[1]:.1%}); significantly on "
                     f"{_share(section['significant'])}, significantly worse on "
                     f"{_share(section['significantly_worse'])}")
        for rival, share in section.get("per_rival", {}).items():
            lines.append(f"  less than {rival} alone on {_share(share)}")
        for method, q in section["error_reduction_quantiles"].items():
            if q:
                lines.append(f"  {method:<10s} error reduction median {q['median']:6.1%}, "
                             f"q10..q90 {q['q10']:6.1%}..{q['q90']:6.1%}")
        lines.append("")
    if not summary["layouts"]:
        lines.append("no layout succeeded: no shares")
    for failure in summary["failed"]:
        lines.append(f"layout {failure['index']} FAILED: {failure['error']}")
    if written:
        lines += ["written:", *[f"  {p}" for p in written]]
    return "\n".join(lines).rstrip()


def write_robustness(summary: dict[str, Any], per_layout: list[dict[str, Any]], folder: Path,
                     stem: str = "robustness") -> list[Path]:
    """``<stem>.json`` (summary and every layout) and the distribution plot."""
    from search_planner.evaluation.trade_figures import plot_robustness

    folder.mkdir(parents=True, exist_ok=True)
    json_path = folder / f"{stem}.json"
    json_path.write_text(json.dumps({**summary, "per_layout": per_layout}, indent=1, allow_nan=False) + "\n")
    return [json_path, plot_robustness(per_layout, folder / f"{stem}.png")]
