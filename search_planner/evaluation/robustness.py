"""How far the paper's orderings hold beyond one layout: the study over random region layouts
(docs/trade-studies.md "Random layouts").

Layout ``i`` is drawn from ``default_rng([seed, i])`` by :func:`random_layout` (a seeded
multi-source flood fill: every region is one 4-connected patch) and keeps everything else of the
base scenario (region distributions, sensors, budgets); its trials then run with the trial seed
drawn next from the same generator, both modes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from search_planner.evaluation.intervals import excludes_zero, wilson_ci
from search_planner.evaluation.monte_carlo import MODES, Evaluation
from search_planner.evaluation.sweep import set_key
from search_planner.model.scenario import parse_scenario

NEIGHBOURS = ((1, 0), (-1, 0), (0, 1), (0, -1))
# The orderings counted per mode: proposed errs less than every method listed.
RIVALS = {"separate": ("entropy",), "combined": ("entropy", "lawnmower")}


def random_layout(rng: np.random.Generator, rows: int, cols: int, regions: Sequence[str]) -> list[list[str]]:
    """``rows × cols`` region labels, every region present and 4-connected.

    One seed cell per region, distinct cells chosen uniformly; then, until the grid is full, a
    cell on the frontier (unassigned, 4-adjacent to an assigned cell) is chosen uniformly and joins
    the region of a uniformly chosen assigned neighbour. Each region grows only by adjacent cells,
    so it stays one patch; sizes and shapes vary from layout to layout.
    """
    if len(regions) > rows * cols:
        raise ValueError(f"{len(regions)} regions do not fit in a {rows}x{cols} grid")
    owner = np.full((rows, cols), -1)
    frontier: list[tuple[int, int]] = []  # unassigned cells next to an assigned one, in discovery order
    on_frontier: set[tuple[int, int]] = set()

    def neighbours(r: int, c: int) -> list[tuple[int, int]]:
        return [(r + dr, c + dc) for dr, dc in NEIGHBOURS if 0 <= r + dr < rows and 0 <= c + dc < cols]

    def assign(cell: tuple[int, int], region: int) -> None:
        owner[cell] = region
        for n in neighbours(*cell):
            if owner[n] < 0 and n not in on_frontier:
                frontier.append(n)
                on_frontier.add(n)

    seeds = [divmod(int(i), cols) for i in rng.choice(rows * cols, size=len(regions), replace=False)]
    for k, cell in enumerate(seeds):
        owner[cell] = k
    for k, cell in enumerate(seeds):
        assign(cell, k)
    while frontier:
        pick = int(rng.integers(len(frontier)))
        cell = frontier[pick]
        frontier[pick] = frontier[-1]
        frontier.pop()
        on_frontier.discard(cell)
        choices = [owner[n] for n in neighbours(*cell) if owner[n] >= 0]
        assign(cell, int(choices[int(rng.integers(len(choices)))]))
    return [[regions[k] for k in row] for row in owner]


def layout_document(document: dict[str, Any], layout: list[list[str]]) -> dict[str, Any]:
    """The base scenario document with its ``layout`` replaced."""
    return set_key(document, "layout", [" ".join(row) for row in layout])


@dataclass(frozen=True)
class LayoutTask:
    """One random layout to draw and evaluate in both modes (picklable)."""

    index: int
    document: dict[str, Any]
    name: str
    trials: int
    seed: int


def draw_layout(task: LayoutTask) -> tuple[list[list[str]], int]:
    """Layout ``task.index`` and its trial seed, from ``default_rng([seed, index])``."""
    rng = np.random.default_rng([task.seed, task.index])
    doc = task.document
    regions = list(doc["regions"])
    layout = random_layout(rng, int(doc["grid"]["rows"]), int(doc["grid"]["cols"]), regions)
    return layout, int(rng.integers(0, 2**31))


def run_layout(task: LayoutTask) -> dict[str, Any]:
    """One layout: per mode, each method's error reduction with its interval, and per rival the
    paired error difference ``err(proposed) − err(rival)`` with its interval."""
    out: dict[str, Any] = {"index": task.index}
    try:
        layout, trial_seed = draw_layout(task)
        out.update(layout=[" ".join(r) for r in layout], trial_seed=trial_seed)
        scenario = parse_scenario(layout_document(task.document, layout), f"{task.name} layout {task.index}")
        for mode in MODES:
            result = Evaluation(scenario, mode).run(task.trials, trial_seed)
            summary = result.summary()
            entry = {"error_reduction": {m: summary[m]["error_reduction"] for m in MODES[mode]},
                     "error_reduction_ci": {m: summary[m]["error_reduction_ci"] for m in MODES[mode]},
                     "difference": {}}
            for rival in RIVALS[mode]:
                mean, ci = result.error_difference("proposed", rival)
                tied = bool(np.array_equal(result.error["proposed"], result.error[rival]))
                entry["difference"][rival] = {"mean": mean, "ci": list(ci), "tied": tied}
            out[mode] = entry
    except Exception as exc:  # noqa: BLE001 -- one failing layout must not lose the others
        out["error"] = f"{type(exc).__name__}: {exc}"
    return out


def _share(flags: list[bool]) -> dict[str, Any]:
    """``{"share", "count", "ci"}`` of the true flags; share and interval ``None`` when there are none
    (no layout succeeded: 0/0 is no share)."""
    n, k = len(flags), int(sum(flags))
    return {"share": k / n if n else None, "count": k, "ci": list(wilson_ci(k, n)) if n else None}


def summarise(layouts: list[dict[str, Any]]) -> dict[str, Any]:
    """Shares of layouts where proposed errs less than its rivals, with Wilson intervals.

    ``proposed_beats_…`` counts a layout when proposed's mean error is below every rival's on that
    layout's trials (point estimates); ``significant`` when, for every rival, the interval of the
    paired difference lies below 0; ``significantly_worse`` when for some rival it lies above 0;
    ``tied`` when proposed's errors equal some rival's in every trial (the same path); with more
    than one rival, ``per_rival`` gives the share beating each one alone.
    """
    good = [entry for entry in layouts if "error" not in entry]
    out: dict[str, Any] = {"layouts": len(good), "failed": [{"index": e["index"], "error": e["error"]}
                                                            for e in layouts if "error" in e]}
    for mode, rivals in RIVALS.items():
        key = "proposed_beats_" + "_and_".join(rivals)
        wins = [all(e[mode]["difference"][r]["mean"] < 0 for r in rivals) for e in good]
        sig = [all(excludes_zero(e[mode]["difference"][r]["ci"]) < 0 for r in rivals) for e in good]
        worse = [any(excludes_zero(e[mode]["difference"][r]["ci"]) > 0 for r in rivals) for e in good]
        headline = _share(wins)
        section: dict[str, Any] = {key: headline["share"], "count": headline["count"], "ci": headline["ci"],
                                   "significant": _share(sig), "significantly_worse": _share(worse),
                                   "tied": _share([any(e[mode]["difference"][r].get("tied", False) for r in rivals)
                                                   for e in good])}
        if len(rivals) > 1:
            section["per_rival"] = {rival: _share([e[mode]["difference"][rival]["mean"] < 0 for e in good])
                                    for rival in rivals}
        reductions = {m: [e[mode]["error_reduction"][m] for e in good] for m in MODES[mode]}
        section["error_reduction_quantiles"] = {
            m: dict(zip(("q10", "q25", "median", "q75", "q90"),
                        np.quantile(v, (0.1, 0.25, 0.5, 0.75, 0.9)).tolist(), strict=True)) if v else {}
            for m, v in reductions.items()}
        out[mode] = section
    return out


def run_robustness(document: dict[str, Any], name: str, layouts: int, trials: int, seed: int,
                   mapper: Callable[..., list], progress: Callable[[int, int], None] | None = None
                   ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """(summary JSON, per-layout results in layout order) over ``layouts`` random layouts."""
    tasks = [LayoutTask(i, document, name, trials, seed) for i in range(layouts)]
    per_layout = mapper(run_layout, tasks, progress=progress)
    return summarise(per_layout), per_layout
