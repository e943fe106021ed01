"""Figures (PNG, headless matplotlib): paths over the prior (paper Fig. 3), histograms of error
and actual performance (Figs. 4, 5), belief maps. Imported only when figures are asked for."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from search_planner.evaluation.monte_carlo import MODES, EvaluationResult  # noqa: E402
from search_planner.io.bags import FlownAccuracy  # noqa: E402
from search_planner.model.scenario import Scenario  # noqa: E402
from search_planner.planning.path_decoding import measured_along  # noqa: E402
from search_planner.planning.plan_accuracy import MeanAccuracy  # noqa: E402
from search_planner.planning.planner import PlanResult  # noqa: E402

ENV_COLOURS = np.array([[0.85, 0.35, 0.25], [0.95, 0.8, 0.3], [0.25, 0.55, 0.85], [0.4, 0.75, 0.4],
                        [0.6, 0.45, 0.75]])


def environment_image(scenario: Scenario, belief: np.ndarray) -> np.ndarray:
    """RGB image ``[rows, cols, 3]``: each cell's environment belief as a mix of environment colours."""
    colours = ENV_COLOURS[np.arange(scenario.n_env) % len(ENV_COLOURS)]
    return (belief @ colours).reshape(scenario.rows, scenario.cols, 3)


VEHICLE_COLOURS = {"characterization": "white", "search": "black", "combined": "black"}  # plans and tracks
LABELLED_CELLS = 25  # per-cell labels (regions, visit counts) and a tick per cell up to this many rows and columns


def _labelled(scenario: Scenario) -> bool:
    return max(scenario.rows, scenario.cols) <= LABELLED_CELLS


def _line_width(scenario: Scenario, width: float = 1.2) -> float:
    """Thinner lines on bigger grids, so that neighbouring passes stay apart."""
    return max(0.25, min(width, width * 40.0 / max(scenario.rows, scenario.cols)))


def _draw_grid(ax, scenario: Scenario, image: np.ndarray, title: str) -> None:
    ax.imshow(image, origin="lower", extent=(-0.5, scenario.cols - 0.5, -0.5, scenario.rows - 0.5),
              interpolation="nearest")
    ax.set_xlim(-1.5, scenario.cols + 0.5)
    ax.set_ylim(-0.5, scenario.rows - 0.5)
    if _labelled(scenario):
        ax.set_xticks(range(scenario.cols))
        ax.set_yticks(range(scenario.rows))
    else:  # a few integer ticks, in cells
        ax.xaxis.set_major_locator(MaxNLocator(6, integer=True))
        ax.yaxis.set_major_locator(MaxNLocator(6, integer=True))
    ax.set_xlabel("column", fontsize=6)
    ax.set_ylabel("row", fontsize=6)
    ax.tick_params(labelsize=6)
    ax.set_title(title, fontsize=8)
    if _labelled(scenario):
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


def seabed_legend(fig, scenario: Scenario) -> None:
    """A key of the seabed types' colours (a cell's colour mixes them by its belief)."""
    colours = ENV_COLOURS[np.arange(scenario.n_env) % len(ENV_COLOURS)]
    handles = [Patch(facecolor=colour, edgecolor="black", label=name)
               for name, colour in zip(scenario.env_names, colours, strict=True)]
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 6), fontsize=7, frameon=False,
               title="seabed type (colours mix by probability)", title_fontsize=7)


def _draw_path(ax, result: PlanResult, colour: str = "black", offset: float = 0.0, style: str = "-",
               scenario: Scenario | None = None) -> None:
    lanes = result.lanes
    start = lanes.start_cell()  # the mission start, or where the vehicle is for a continuation
    _draw_cells(ax, [start, *result.positions], result.visit_counts(), colour, offset, style, scenario=scenario)


def _draw_cells(ax, cells: list[tuple[int, int]], counts: np.ndarray, colour: str = "black", offset: float = 0.0,
                style: str = "-", width: float = 1.2, scenario: Scenario | None = None) -> None:
    """A path through ``cells`` (the start first), with the visit count where a cell is visited twice
    or more (on grids small enough to label)."""
    if scenario is not None:
        width = _line_width(scenario, width)
    rows = np.array([r for r, _ in cells], dtype=float) + offset
    cols = np.array([c for _, c in cells], dtype=float) + offset
    ax.plot(cols, rows, style, color=colour, lw=width)
    ax.plot(cols[0], rows[0], "o", color=colour, ms=4)
    if len(cells) > 1:
        ax.annotate("", xy=(cols[-1], rows[-1]), xytext=(cols[-2], rows[-2]),
                    arrowprops={"arrowstyle": "->", "color": colour, "lw": max(width, 1.0)})
    if scenario is not None and not _labelled(scenario):
        return
    for (r, c), k in np.ndenumerate(counts):
        if k > 1:
            ax.text(c + 0.3, r + 0.3, str(k), fontsize=5, color=colour)


def plot_plan(scenario: Scenario, result: PlanResult, path: Path, accuracy: MeanAccuracy | None = None) -> Path:
    """``plan --figure``: one vehicle's path over the prior's seabed types."""
    from search_planner.model.units import moves_text

    path = Path(path)
    size = 4.0 if _labelled(scenario) else 6.5
    fig, ax = plt.subplots(figsize=(size, size * min(1.4, max(0.5, scenario.rows / scenario.cols)) + 0.9))
    _draw_grid(ax, scenario, environment_image(scenario, scenario.env_prior), "prior seabed types and the path")
    _draw_path(ax, result, "black", scenario=scenario)
    subtitle = f"cost {moves_text(scenario, result.cost)}"
    if accuracy is not None:
        searched = "-" if accuracy.searched is None else f"{accuracy.searched:.3f}"
        subtitle += f"\nmean cell accuracy {accuracy.area:.3f} over the area, {searched} over the searched cells"
    return _save_with_key(fig, scenario, f"{scenario.name}: {result.vehicle} / {result.method} plan\n{subtitle}",
                          path, 8, 150)


FLEET_COLOURS = ("black", "magenta", "cyan", "white", "darkorange", "lime")  # one per vehicle, in order


def plot_fleet(scenario: Scenario, result: PlanResult, path: Path, accuracy: MeanAccuracy | None = None) -> Path:
    """``plan --figure`` of a fleet (docs/fleets.md): each vehicle's band shaded and framed in its
    colour, and its path over the prior's seabed types."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(6.5, 6.5 * min(1.4, max(0.5, scenario.rows / scenario.cols)) + 0.9))
    _draw_grid(ax, scenario, environment_image(scenario, scenario.env_prior), "prior seabed types, bands and paths")
    handles = []
    colours = _draw_bands(ax, result.fleet)
    for v in result.fleet.vehicles:
        colour = colours[f"search/{v.name}"]
        lanes = v.lanes
        _draw_cells(ax, [lanes.start_cell(), *lanes.positions(v.plan)], lanes.visit_counts(v.plan), colour,
                    scenario=scenario)
        band = "no band" if v.band is None else f"rows {v.band[0]}-{v.band[1]}"
        handles.append(plt.Line2D([], [], color=colour, lw=2, label=f"{v.name}: {band}, cost {lanes.cost(v.plan)}"))
    ax.legend(handles=handles, fontsize=6, loc="upper right", framealpha=0.7)
    subtitle = f"fleet objective {result.objective:.3f}"
    if accuracy is not None:
        subtitle += f"\nmean cell accuracy {accuracy.area:.3f} over the area"
    return _save_with_key(fig, scenario, f"{scenario.name}: fleet of {len(result.fleet.vehicles)} / {result.method}"
                          f"\n{subtitle}", path, 8, 150)


def _draw_bands(ax, fleet) -> dict[str, str]:
    """Each vehicle's band of a fleet plan shaded and framed in its colour; the colours by vehicle
    (``search/<name>``, as the simulated sensor names the fleet's vehicles)."""
    colours = {}
    for index, v in enumerate(fleet.vehicles):
        colour = colours[f"search/{v.name}"] = FLEET_COLOURS[index % len(FLEET_COLOURS)]
        if v.band is not None:
            ax.axhspan(v.band[0] - 0.5, v.band[1] + 0.5, color=colour, alpha=0.18, lw=0)
            ax.axhline(v.band[0] - 0.5, color=colour, lw=1.0, ls="--")
            ax.axhline(v.band[1] + 0.5, color=colour, lw=1.0, ls="--")
    return colours


def _save_with_key(fig, scenario: Scenario, title: str, path: Path, size: int, dpi: int) -> Path:
    """Title, the seabed key below the panels, and the PNG."""
    fig.suptitle(title, fontsize=size)
    seabed_legend(fig, scenario)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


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
                 flown: dict[str, list[tuple[int, int]]] | None = None, title: str = "simulated mission",
                 accuracy: FlownAccuracy | None = None) -> Path:
    """One mission: the prior and the paths, the final environment belief, the ground truth (when
    known) and the final object certainty ``max_x P(x | z, y)``. With ``flown`` (each vehicle's
    trajectory, the start first), ``paths`` are drawn dotted beside the flown tracks. ``title``
    names what the mission is (a simulation, a replay of a bag); ``accuracy`` adds the anticipated
    and actual accuracy over the searched cells."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    height = 3.6 if _labelled(scenario) else 4.4
    fig, axes = plt.subplots(1, 4, figsize=(14, height + 0.8))
    _draw_grid(axes[0], scenario, environment_image(scenario, scenario.env_prior),
               "plans (dotted) and flown tracks over the prior" if flown else "prior and paths")
    for (name, result), offset, style in zip(paths.items(), (0.18, 0.0), ("--", "-"), strict=False):
        colour = VEHICLE_COLOURS.get(result.vehicle, "black")
        if flown:
            _draw_path(axes[0], result, colour, offset - 0.09, ":", scenario=scenario)
            axes[0].plot([], [], ":", color=colour, label=name)
        else:
            _draw_path(axes[0], result, colour, offset, style, scenario=scenario)
            axes[0].plot([], [], style, color=colour, label=name)
    fleet = getattr(paths.get("search"), "fleet", None)  # a fleet (docs/fleets.md): its bands
    fleet_colours = {} if fleet is None else _draw_bands(axes[0], fleet)
    for vehicle, cells in (flown or {}).items():
        colour = fleet_colours.get(vehicle) or VEHICLE_COLOURS.get(vehicle, "black")
        if cells:
            mission = scenario.missions.get(vehicle) or dict(scenario.fleet).get(vehicle.removeprefix("search/"))
            counts = visit_counts(scenario, cells, None if mission is None else mission.end)
            _draw_cells(axes[0], cells, counts, colour, 0.0, "-", 1.6, scenario=scenario)
            axes[0].plot([], [], "-", color=colour, lw=1.6, label=f"{vehicle}, flown")
    if flown:
        axes[0].legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, facecolor="grey")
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
    line = ""
    if accuracy is not None:
        a = accuracy.to_json()
        line = (f"\nover the {a['searched_cells']} searched cells: actual accuracy "
                f"{a['mean_actual_cell_accuracy']:.3f} a cell (true seabed), anticipated "
                f"{a['mean_anticipated_cell_accuracy']:.3f}")
    return _save_with_key(fig, scenario, f"{scenario.name}: {title}{line}", path, 9, 130)
