"""Scenario files (docs/scenario-file.md): loading, validation and the packaged scenarios.

Every rejection raises :class:`ScenarioError` whose message names the offending key path
and value, so command-line tools and nodes can report it without a traceback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from search_planner.model.likelihood import environment_sensor_from_accuracy

ROW_SUM_TOLERANCE = 1e-9
SIDES = ("west", "east")
VEHICLES = ("search", "characterization", "combined")
DEFAULT_MAX_VISITS = {"search": 3, "characterization": 1, "combined": 3}


class ScenarioError(ValueError):
    """A scenario file that does not meet docs/scenario-file.md; the message names key and value."""


@dataclass(frozen=True)
class Mission:
    """One vehicle's mission: budget (moves), start outside cell, visit cap per cell."""

    budget: int
    start_row: int = 0
    start_side: str = "west"
    max_visits: int = 3


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; arrays are read-only numpy arrays indexed as named."""

    name: str
    rows: int
    cols: int
    resolution: float
    origin: tuple[float, float]
    frame_id: str
    object_prior: np.ndarray  # [L+1]   P(X = x)
    env_names: tuple[str, ...]
    detection: np.ndarray  # [m]     D_j
    false_alarm: np.ndarray  # [m]     F_j
    env_sensor: np.ndarray  # [m, m]  a[i][j] = P(Y = w_i | E = w_j)
    env_prior: np.ndarray  # [K, m]  p_j(i), row-major cells
    region_names: tuple[str, ...]  # [K] region label of each cell
    over: float = 3.0
    under: float = 1.0
    unsearched_weight: float = 0.0
    missions: dict[str, Mission] = field(default_factory=dict)
    characterization_trials: int = 20
    entropy_beta: float = 0.5
    seed: int = 0

    @property
    def max_count(self) -> int:
        return self.object_prior.size - 1

    @property
    def n_env(self) -> int:
        return self.detection.size

    @property
    def n_cells(self) -> int:
        return self.rows * self.cols

    def mission(self, vehicle: str) -> Mission:
        return self.missions[vehicle]

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """``(row, col)`` of the cell holding map-frame point ``(x, y)`` (may lie outside the grid)."""
        return (math.floor((y - self.origin[1]) / self.resolution), math.floor((x - self.origin[0]) / self.resolution))

    def contains(self, row: int, col: int) -> bool:
        """Whether ``(row, col)`` is a grid cell (outside lane cells are not)."""
        return 0 <= row < self.rows and 0 <= col < self.cols

    def measured_cells(self, points: list[tuple[float, float]]) -> list[tuple[int, int]]:
        """The grid cells of a path's poses after the start, in order: what the path measures (docs/ros.md)."""
        return [cell for cell in (self.cell_of(x, y) for x, y in points[1:]) if self.contains(*cell)]

    def cell_centre(self, row: int, col: int) -> tuple[float, float]:
        """Map-frame position of the centre of cell (row, col) (docs/model.md §World); col may be -1 or cols."""
        return (
            self.origin[0] + (col + 0.5) * self.resolution,
            self.origin[1] + (row + 0.5) * self.resolution,
        )


# ----------------------------------------------------------------------------- helpers


def _fail(key: str, value: Any, why: str) -> None:
    raise ScenarioError(f"{key} = {value!r}: {why}")


def _mapping(value: Any, key: str, allowed: set[str], required: set[str] = frozenset()) -> dict:
    if not isinstance(value, dict):
        _fail(key, value, "must be a mapping")
    for k in value:
        if k not in allowed:
            _fail(f"{key}.{k}" if key else str(k), value[k], f"unknown key (allowed: {', '.join(sorted(allowed))})")
    for k in sorted(required):
        if k not in value:
            raise ScenarioError(f"{key + '.' if key else ''}{k}: required key is missing")
    return value


def _int(value: Any, key: str, minimum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        _fail(key, value, "must be an integer")
    if minimum is not None and value < minimum:
        _fail(key, value, f"must be >= {minimum}")
    return value


def _real(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(key, value, "must be a number")
    if not math.isfinite(value):
        _fail(key, value, "must be a finite number")
    return float(value)


def _probability(value: Any, key: str) -> float:
    p = _real(value, key)
    if not 0.0 <= p <= 1.0:
        _fail(key, value, "must be a probability in [0, 1]")
    return p


def _distribution(value: Any, key: str, length: int | None = None) -> np.ndarray:
    if not isinstance(value, list) or not value:
        _fail(key, value, "must be a non-empty list of probabilities")
    if length is not None and len(value) != length:
        _fail(key, value, f"must have {length} entries (one per environment)")
    p = np.array([_probability(v, f"{key}[{i}]") for i, v in enumerate(value)])
    if abs(p.sum() - 1.0) > ROW_SUM_TOLERANCE:
        _fail(key, value, f"must sum to 1 (sums to {p.sum():.12g})")
    return p


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


# ----------------------------------------------------------------------------- parsing

_TOP_KEYS = {
    "name", "grid", "objects", "environments", "environment_sensor", "regions", "layout",
    "loss", "missions", "characterization_trials", "entropy_beta", "seed",
}
_TOP_REQUIRED = {"grid", "objects", "environments", "environment_sensor", "regions", "layout", "missions"}


def parse_scenario(data: Any, default_name: str = "scenario") -> Scenario:
    """Validate a parsed YAML document against docs/scenario-file.md and build a :class:`Scenario`."""
    doc = _mapping(data, "", _TOP_KEYS, _TOP_REQUIRED)
    name = doc.get("name", default_name)
    if not isinstance(name, str) or not name:
        _fail("name", name, "must be a non-empty string")

    grid = _mapping(doc["grid"], "grid", {"rows", "cols", "resolution", "origin", "frame_id"}, {"rows", "cols"})
    rows = _int(grid["rows"], "grid.rows", 1)
    cols = _int(grid["cols"], "grid.cols", 1)
    resolution = _real(grid.get("resolution", 1.0), "grid.resolution")
    if resolution <= 0:
        _fail("grid.resolution", grid["resolution"], "must be > 0")
    origin = grid.get("origin", [0.0, 0.0])
    if not isinstance(origin, list) or len(origin) != 2:
        _fail("grid.origin", origin, "must be a list [x, y]")
    origin_xy = (_real(origin[0], "grid.origin[0]"), _real(origin[1], "grid.origin[1]"))
    frame_id = grid.get("frame_id", "map")
    if not isinstance(frame_id, str) or not frame_id:
        _fail("grid.frame_id", frame_id, "must be a non-empty string")

    objects = _mapping(doc["objects"], "objects", {"max_count", "prior"}, {"max_count"})
    max_count = _int(objects["max_count"], "objects.max_count", 1)
    if "prior" in objects:
        object_prior = _distribution(objects["prior"], "objects.prior")
        if object_prior.size != max_count + 1:
            _fail("objects.prior", objects["prior"], f"must have max_count + 1 = {max_count + 1} entries")
    else:
        object_prior = np.full(max_count + 1, 1.0 / (max_count + 1))

    envs = doc["environments"]
    if not isinstance(envs, list) or not envs:
        _fail("environments", envs, "must be a non-empty list")
    names, detection, false_alarm = [], [], []
    for j, env in enumerate(envs):
        key = f"environments[{j}]"
        env = _mapping(env, key, {"name", "detection", "false_alarm"}, {"detection", "false_alarm"})
        env_name = env.get("name", f"w{j + 1}")
        if not isinstance(env_name, str) or not env_name:
            _fail(f"{key}.name", env_name, "must be a non-empty string")
        if env_name in names:
            _fail(f"{key}.name", env_name, "duplicate environment name")
        d = _real(env["detection"], f"{key}.detection")
        if not 0.0 < d <= 1.0:
            _fail(f"{key}.detection", env["detection"], "must be in (0, 1]")
        f = _real(env["false_alarm"], f"{key}.false_alarm")
        if not 0.0 <= f < 1.0:
            _fail(f"{key}.false_alarm", env["false_alarm"], "must be in [0, 1)")
        names.append(env_name)
        detection.append(d)
        false_alarm.append(f)
    m = len(names)

    env_sensor = _parse_env_sensor(doc["environment_sensor"], m)

    regions_doc = doc["regions"]
    if not isinstance(regions_doc, dict) or not regions_doc:
        _fail("regions", regions_doc, "must be a non-empty mapping of name to distribution")
    regions = {str(k): _distribution(v, f"regions.{k}", m) for k, v in regions_doc.items()}

    layout = doc["layout"]
    if not isinstance(layout, list):
        _fail("layout", layout, "must be a list of strings, one per row")
    if len(layout) != rows:
        _fail("layout", f"<{len(layout)} rows>", f"must have grid.rows = {rows} rows")
    labels: list[str] = []
    for r, line in enumerate(layout):
        if not isinstance(line, str):
            _fail(f"layout[{r}]", line, "must be a string of region names")
        cells = line.split()
        if len(cells) != cols:
            _fail(f"layout[{r}]", line, f"ragged layout: has {len(cells)} cells, grid.cols = {cols}")
        for c, label in enumerate(cells):
            if label not in regions:
                _fail(f"layout[{r}][{c}]", label, f"unknown region (defined: {', '.join(sorted(regions))})")
        labels.extend(cells)
    env_prior = np.array([regions[label] for label in labels])

    loss = _mapping(doc.get("loss", {}), "loss", {"over", "under", "unsearched_weight"})
    over = _real(loss.get("over", 3.0), "loss.over")
    under = _real(loss.get("under", 1.0), "loss.under")
    if over <= 0:
        _fail("loss.over", loss["over"], "must be > 0")
    if under <= 0:
        _fail("loss.under", loss["under"], "must be > 0")
    c_prime = _real(loss.get("unsearched_weight", 0.0), "loss.unsearched_weight")
    if not 0.0 <= c_prime < 1.0:
        _fail("loss.unsearched_weight", loss["unsearched_weight"], "must be in [0, 1)")

    missions_doc = _mapping(doc["missions"], "missions", set(VEHICLES), set(VEHICLES))
    missions = {v: _parse_mission(missions_doc[v], f"missions.{v}", v, rows) for v in VEHICLES}

    trials = _int(doc.get("characterization_trials", 20), "characterization_trials", 0)
    beta = _real(doc.get("entropy_beta", 0.5), "entropy_beta")
    if beta <= 0:
        _fail("entropy_beta", doc["entropy_beta"], "must be > 0")
    seed = _int(doc.get("seed", 0), "seed", 0)

    return Scenario(
        name=name, rows=rows, cols=cols, resolution=resolution, origin=origin_xy, frame_id=frame_id,
        object_prior=_readonly(object_prior), env_names=tuple(names),
        detection=_readonly(np.array(detection)), false_alarm=_readonly(np.array(false_alarm)),
        env_sensor=_readonly(env_sensor), env_prior=_readonly(env_prior), region_names=tuple(labels),
        over=over, under=under, unsearched_weight=c_prime, missions=missions,
        characterization_trials=trials, entropy_beta=beta, seed=seed,
    )


def _parse_env_sensor(value: Any, m: int) -> np.ndarray:
    sensor = _mapping(value, "environment_sensor", {"accuracy", "matrix"})
    if ("accuracy" in sensor) == ("matrix" in sensor):
        _fail("environment_sensor", value, "give exactly one of 'accuracy' or 'matrix'")
    if "accuracy" in sensor:
        acc = sensor["accuracy"]
        if not isinstance(acc, list) or len(acc) != m:
            _fail("environment_sensor.accuracy", acc, f"must be a list of {m} probabilities")
        diag = [_probability(v, f"environment_sensor.accuracy[{j}]") for j, v in enumerate(acc)]
        if m == 1 and diag[0] != 1.0:
            _fail("environment_sensor.accuracy[0]", acc[0], "must be 1 with a single environment")
        return environment_sensor_from_accuracy(np.array(diag))
    mat = sensor["matrix"]
    if not isinstance(mat, list) or len(mat) != m or any(not isinstance(r, list) or len(r) != m for r in mat):
        _fail("environment_sensor.matrix", mat, f"must be a {m}x{m} list of lists")
    a = np.array([[_probability(v, f"environment_sensor.matrix[{i}][{j}]") for j, v in enumerate(r)]
                  for i, r in enumerate(mat)])
    for j in range(m):
        if abs(a[:, j].sum() - 1.0) > ROW_SUM_TOLERANCE:
            _fail(f"environment_sensor.matrix[*][{j}]", a[:, j].tolist(),
                  f"column must sum to 1 (sums to {a[:, j].sum():.12g})")
    return a


def _parse_mission(value: Any, key: str, vehicle: str, rows: int) -> Mission:
    doc = _mapping(value, key, {"budget", "start", "max_visits"}, {"budget"})
    budget = _int(doc["budget"], f"{key}.budget", 0)
    start = _mapping(doc.get("start", {}), f"{key}.start", {"row", "side"})
    row = _int(start.get("row", 0), f"{key}.start.row", 0)
    if row >= rows:
        _fail(f"{key}.start.row", row, f"must be < grid.rows = {rows}")
    side = start.get("side", "west")
    if side not in SIDES:
        _fail(f"{key}.start.side", side, "must be 'west' or 'east'")
    max_visits = _int(doc.get("max_visits", DEFAULT_MAX_VISITS[vehicle]), f"{key}.max_visits", 1)
    return Mission(budget=budget, start_row=row, start_side=side, max_visits=max_visits)


# ----------------------------------------------------------------------------- loading


def packaged_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    folder = resources.files("search_planner") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def scenario_text(source: str | Path) -> str:
    """The YAML text of a scenario file or of a packaged scenario's name."""
    path = Path(source)
    if path.is_file():
        return path.read_text()
    if str(source) in packaged_scenarios():
        return (resources.files("search_planner") / "scenarios" / f"{source}.yaml").read_text()
    raise ScenarioError(
        f"scenario = {str(source)!r}: no such file and no packaged scenario of that name "
        f"(packaged: {', '.join(packaged_scenarios())})"
    )


def load_scenario(source: str | Path) -> Scenario:
    """Load a scenario from a YAML path or a packaged scenario's name (e.g. ``paper``)."""
    text = scenario_text(source)
    default_name = Path(source).stem if Path(source).is_file() else str(source)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"scenario = {str(source)!r}: not valid YAML: {exc}") from None
    return parse_scenario(data, default_name)
