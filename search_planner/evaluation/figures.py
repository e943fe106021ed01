"""Figures (PNG, headless matplotlib): paths over the prior (paper Fig. 3), histograms of error
and actual performance (Figs. 4, 5), belief maps. Imported only when figures are asked for."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from search_planner.evaluation.monte_carlo import MODES, EvaluationResult  # noqa: E402
from search_planner.model.scenario import Scenario  # noqa: E402
from search_planner.planning.path_decoding import measured_along  # noqa: E402
from search_planner.planning.planner import PlanResult  # noqa: E402

ENV_COLOURS = np.array([[0.85, 0.35, 0.25], [0.95, 0.8, 0.3], [0.25, 0.55, 0.85], [0.4, 0.75, 0.4],
                        [0.6, 0.45, 0.75]])


def environment_image(scenario: Scenario, belief: np.ndarray) -> np.ndarray:
    """RGB image ``[rows, cols, 3]``: each cell's environment belief as a mix of environment colours."""
    colours = ENV_COLOURS[np.arange(scenario.n_env) % len(ENV_COLOURS)]
    return (belief @ colours).reshape(scenario.rows, scenario.cols, 3)


def _draw_grid(ax, scenario: Scenario, image: np.ndarray, title: str) -> None:
    ax.imshow(image, origin="lower", extent=(-0.5, scenario.cols - 0.5, -0.5, scenario.rows - 0.5))
    ax.set_xlim(-1.5, scenario.cols + 0.5)
    ax.set_ylim(-0.5, scenario.rows - 0.5)
    ax.set_xticks(range(scenario.cols))
    ax.set_yticks(range(scenario.rows))
    ax.tick_params(labelsize=6)
    ax.set_title(title, fontsize=8)
    for i, label in enumerate(scenario.region_names):
        r, c = divmod(i, scenario.cols)
        ax.text(c, r, label, ha="center", va="center", fontsize=5, color="black", alpha=0.6)
    draw_survey_area(ax, scenario)


def draw_survey_area(ax, scenario: Scenario) -> None:
    """The survey area's outline (holes dashed) and its no-go zones (hatched) over a grid drawing whose
    cell ``(r, c)`` is centred at ``x = c, y = r`` (docs/survey-areas.md); nothing without an area."""
    from matplotlib.patches import Polygon as Patch

    from search_planner.model.survey_area import grid_units

    if scenario.survey_area is None:
        return

    def drawn(ring: np.ndarray) -> np.ndarray:  # map frame -> grid units -> the drawing's cell axes
        return grid_units(ring, scenario.origin, scenario.resolution, scenario.rotation) - 0.5

    area = scenario.survey_area.area
    if area is not None:
        for k, ring in enumerate(area.rings):
            ax.add_patch(Patch(drawn(ring), closed=True, fill=False, edgecolor="black", lw=1.0,
                               ls="-" if k == 0 else "--", label="survey area" if k == 0 else None))
    for k, zone in enumerate(scenario.survey_area.no_go):
        ax.add_patch(Patch(drawn(zone.exterior), closed=True, facecolor="none", edgecolor="red", hatch="////",
                           lw=1.0, label="no-go" if k == 0 else None))


def _draw_path(ax, result: PlanResult, colour: str = "black", offset: float = 0.0, style: str = "-") -> None:
    lanes = result.lanes
    start = (lanes.start_row, lanes.edge_col(lanes.start_row, lanes.start_side))
    _draw_cells(ax, [start, *result.positions], result.visit_counts(), colour, offset, style)


def _draw_cells(ax, cells: list[tuple[int, int]], counts: np.ndarray, colour: str = "black", offset: float = 0.0,
                style: str = "-", width: float = 1.2) -> None:
    """A path through ``cells`` (the start first), with the visit count where a cell is visited twice or more."""
    rows = np.array([r for r, _ in cells], dtype=float) + offset
    cols = np.array([c for _, c in cells], dtype=float) + offset
    ax.plot(cols, rows, style, color=colour, lw=width)
    ax.plot(cols[0], rows[0], "o", color=colour, ms=4)
    if len(cells) > 1:
        ax.annotate("", xy=(cols[-1], rows[-1]), xytext=(cols[-2], rows[-2]),
                    arrowprops={"arrowstyle": "->", "color": colour, "lw": width})
    for (r, c), k in np.ndenumerate(counts):
        if k > 1:
            ax.text(c + 0.3, r + 0.3, str(k), fontsize=5, color=colour)


def visit_counts(scenario: Scenario, cells: list[tuple[int, int]], end: tuple[int, int] | None = None) -> np.ndarray:
    """``[rows, cols]`` how often a flown trajectory (the start first; ``end`` its recovery cell)
    measured each grid cell: only along passes (docs/planning.md "Which poses measure"); a
    trajectory that is no lanes path, on the whole rectangle, at every grid cell after the start."""
    counts = np.zeros((scenario.rows, scenario.cols), dtype=int)
    measured = measured_along(scenario.geometry, cells, end, after_pass=False)
    if measured is None:
        measured = scenario.measured_cells([scenario.cell_centre(r, c) for r, c in cells])
    for r, c in measured:
        counts[r, c] += 1
    return counts


def plot_paths(scenario: Scenario, paths: dict[str, PlanResult], path: Path, title: str) -> Path:
    """The prior environment map with each method's path (paper Fig. 3)."""
    n = len(paths)
    fig, axes = plt.subplots(1, n, figsize=(3.0 * n, 3.3), squeeze=False)
    image = environment_image(scenario, scenario.env_prior)
    for ax, (name, result) in zip(axes[0], paths.items(), strict=True):
        _draw_grid(ax, scenario, image, f"{name} ({result.vehicle}), cost {result.cost}")
        _draw_path(ax, result)
    legend = ", ".join(f"{name}" for name in scenario.env_names)
    fig.suptitle(f"{title}\nprior environment belief, colours mix {legend}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_histograms(result: EvaluationResult, path: Path) -> Path:
    """Histograms of error in search performance and actual search performance (Figs. 4, 5)."""
    methods = MODES[result.mode]
    fig, axes = plt.subplots(len(methods), 2, figsize=(8, 1.8 * len(methods)), squeeze=False, sharex="col")
    summary = result.summary()
    err_bins = np.linspace(0, max(np.quantile(result.error[m], 0.995) for m in methods), 40)
    perf_all = np.concatenate([result.performance[m] for m in methods])
    perf_bins = np.linspace(np.quantile(perf_all, 0.002), np.quantile(perf_all, 0.998), 40)
    for row, method in enumerate(methods):
        for col, (data, bins, key, label) in enumerate((
                (result.error[method], err_bins, "error_mean", "error in search performance"),
                (result.performance[method], perf_bins, "perf_mean", "actual search performance"))):
            ax = axes[row, col]
            weights = np.full(data.size, 100.0 / max(data.size, 1))
            ax.hist(np.clip(data, bins[0], bins[-1]), bins=bins, weights=weights, color="C0" if col == 0 else "C2")
            ax.axvline(summary[method][key], color="black", lw=1)
            ax.set_ylabel(f"{method}\n% of trials", fontsize=7)
            ax.tick_params(labelsize=6)
            ax.text(0.98, 0.85, f"mean {summary[method][key]:.3f}", transform=ax.transAxes, ha="right", fontsize=7)
            if row == len(methods) - 1:
                ax.set_xlabel(label, fontsize=8)
    fig.suptitle(f"{result.mode} mode, {result.trials} trials", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_beliefs(scenario: Scenario, result: EvaluationResult, path: Path) -> Path:
    """Final environment belief and object certainty ``max_x P(x|z,y)`` of trial 0, per method."""
    methods = list(result.records)
    fig, axes = plt.subplots(2, len(methods), figsize=(3.0 * len(methods), 6.2), squeeze=False)
    for col, method in enumerate(methods):
        record = result.records[method]
        _draw_grid(axes[0, col], scenario, environment_image(scenario, record.environment_belief),
                   f"{method}: environment belief")
        certainty = record.object_belief.max(axis=-1).reshape(scenario.rows, scenario.cols)
        ax = axes[1, col]
        shown = ax.imshow(certainty, origin="lower", vmin=0, vmax=1, cmap="viridis")
        ax.set_title(f"{method}: object certainty", fontsize=8)
        ax.tick_params(labelsize=6)
        searched = record.search_counts.reshape(scenario.rows, scenario.cols)
        for (r, c), k in np.ndenumerate(searched):
            if k:
                ax.text(c, r, str(k), ha="center", va="center", fontsize=5, color="white")
    fig.colorbar(shown, ax=axes[1].tolist(), shrink=0.7, label="max_x P(x | z, y)")
    fig.suptitle(f"final beliefs of trial 0 ({result.mode} mode); numbers: search visits", fontsize=9)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def evaluation_figures(scenario: Scenario, paths: dict[str, PlanResult], result: EvaluationResult,
                       folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{scenario.name}_{result.mode}"
    return [
        plot_paths(scenario, paths, folder / f"{stem}_paths.png", f"{scenario.name}: {result.mode} mode paths"),
        plot_histograms(result, folder / f"{stem}_histograms.png"),
        plot_beliefs(scenario, result, folder / f"{stem}_beliefs.png"),
    ]


def plot_mission(scenario: Scenario, environment_belief: np.ndarray, object_belief: np.ndarray,
                 true_environment: np.ndarray | None, paths: dict[str, PlanResult], path: Path,
                 flown: dict[str, list[tuple[int, int]]] | None = None) -> Path:
    """One mission: the prior and the paths, the final environment belief, the ground truth (when
    known) and the final object certainty ``max_x P(x | z, y)``. With ``flown`` (each vehicle's
    trajectory, the start first), ``paths`` are the open-loop plans, drawn dotted beside the flown paths."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 4, figsize=(13, 3.6))
    _draw_grid(axes[0], scenario, environment_image(scenario, scenario.env_prior),
               "open-loop plans (dotted), flown paths" if flown else "prior and paths")
    for (name, result), colour, offset, style in zip(paths.items(), ("white", "black"), (0.18, 0.0), ("--", "-"),
                                                      strict=False):
        if flown:
            _draw_path(axes[0], result, colour, offset - 0.09, ":")
            axes[0].plot([], [], ":", color=colour, label=f"{name}, open loop")
            cells = flown.get(name)
            if cells:
                mission = scenario.missions.get(name)
                counts = visit_counts(scenario, cells, None if mission is None else mission.end)
                _draw_cells(axes[0], cells, counts, colour, offset, "-", 1.6)
                axes[0].plot([], [], "-", color=colour, label=f"{name}, flown")
        else:
            _draw_path(axes[0], result, colour, offset, style)
            axes[0].plot([], [], style, color=colour, label=name)
    if flown:
        axes[0].legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, facecolor="grey")
    else:
        axes[0].legend(fontsize=6, loc="upper right", facecolor="grey")
    _draw_grid(axes[1], scenario, environment_image(scenario, environment_belief), "final environment belief")
    if true_environment is None:
        axes[2].axis("off")
        axes[2].text(0.5, 0.5, "ground truth\nnot known", ha="center", va="center", transform=axes[2].transAxes)
    else:
        truth = np.eye(scenario.n_env)[true_environment]
        _draw_grid(axes[2], scenario, environment_image(scenario, truth), "true environment")
    certainty = object_belief.max(axis=-1).reshape(scenario.rows, scenario.cols)
    shown = axes[3].imshow(certainty, origin="lower", vmin=0, vmax=1, cmap="viridis")
    axes[3].set_title("object certainty max_x P(x | z, y)", fontsize=8)
    axes[3].tick_params(labelsize=6)
    fig.colorbar(shown, ax=axes[3], shrink=0.8)
    fig.suptitle(f"{scenario.name}: simulated mission (colours mix {', '.join(scenario.env_names)})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
