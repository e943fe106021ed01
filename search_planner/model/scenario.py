"""Scenario files (docs/scenario-file.md): loading, validation and the packaged scenarios.

Every rejection raises :class:`ScenarioError` whose message names the offending key path
and value, so command-line tools and nodes can report it without a traceback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from search_planner.io.rasters import PriorRaster, RasterError, read_classes_prior, read_geotiff_prior, read_npy_prior
from search_planner.model.lane_geometry import EAST, WEST, GeometryError, LaneGeometry
from search_planner.model.likelihood import environment_sensor_from_accuracy
from search_planner.model.scenario_references import References
from search_planner.model.survey_area import (
    Polygon,
    SurveyArea,
    blocked_mask,
    cell_centres,
    centres_inside,
    grid_centres,
    grid_units,
    polygon_problem,
)

if TYPE_CHECKING:  # pydantic and yaml are imported where a file is validated, not by a cached one's reader
    from search_planner.model.scenario_file import Distance, EnvironmentSensor, Grid, ScenarioFile

SIDES = ("west", "east")
VEHICLES = ("search", "characterization", "combined")
DEFAULT_MAX_VISITS = {"search": 3, "characterization": 1, "combined": 3}


class ScenarioError(ValueError):
    """A scenario file that does not meet docs/scenario-file.md; the message names key and value."""


@dataclass(frozen=True)
class Mission:
    """One vehicle's mission: budget (moves), start edge cell, visit cap per cell, and the recovery
    cell ``end`` (``(row, col)``, col in -1..cols; None: the path ends at its last measured cell)."""

    budget: int
    start_row: int = 0
    start_side: str = "west"
    max_visits: int = 3
    end: tuple[int, int] | None = None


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
    calibration_weight: float = 1.0
    seed: int = 0
    crs: str | None = None  # projected CRS of the survey (docs/survey-data.md); None: a local map frame
    crs_origin: tuple[float, float] | None = None  # the grid origin in that CRS; map (0, 0) is there
    rotation: float = 0.0  # degrees, counter-clockwise from the map's x axis to the grid's column axis
    lanes: LaneGeometry | None = None  # the survey area's runs and blocked cells; None: the whole grid
    survey_area: SurveyArea | None = None  # the area and no-go polygons (map frame) the lanes came from
    vehicle_speed: float | None = None  # m/s (scenario key vehicle.speed); None: durations unknown
    fleet: tuple[tuple[str, Mission], ...] = ()  # missions.search.vehicles (docs/fleets.md); () = one vehicle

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

    @property
    def geometry(self) -> LaneGeometry:
        """Where the lanes run (docs/survey-areas.md); the whole rectangle without an area."""
        return LaneGeometry.full(self.rows, self.cols) if self.lanes is None else self.lanes

    def _grid_xy(self, x: float, y: float) -> tuple[float, float]:
        """Map-frame point in grid coordinates (metres along the columns and rows from the origin)."""
        dx, dy = x - self.origin[0], y - self.origin[1]
        if self.rotation == 0.0:
            return dx, dy
        t = math.radians(self.rotation)
        return math.cos(t) * dx + math.sin(t) * dy, -math.sin(t) * dx + math.cos(t) * dy

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """``(row, col)`` of the cell holding map-frame point ``(x, y)`` (may lie outside the grid)."""
        u, v = self._grid_xy(x, y)
        return math.floor(v / self.resolution), math.floor(u / self.resolution)

    def contains(self, row: int, col: int) -> bool:
        """Whether ``(row, col)`` is a grid cell (outside lane cells are not)."""
        return 0 <= row < self.rows and 0 <= col < self.cols

    def on_lanes(self, row: int, col: int) -> bool:
        """Whether a vehicle can be at ``(row, col)``: a grid cell or an outside lane cell (column -1 or ``cols``)."""
        return 0 <= row < self.rows and -1 <= col <= self.cols

    def measured_cells(self, points: list[tuple[float, float]]) -> list[tuple[int, int]]:
        """The grid cells of a path's poses after the start, in order: what the path measures (docs/ros.md)."""
        return [cell for cell in (self.cell_of(x, y) for x, y in points[1:]) if self.contains(*cell)]

    def cell_centre(self, row: int, col: int) -> tuple[float, float]:
        """Map-frame position of the centre of cell (row, col) (docs/model.md §World), rotated with the
        grid (docs/survey-areas.md); col may be -1 or cols."""
        u, v = (col + 0.5) * self.resolution, (row + 0.5) * self.resolution
        if self.rotation == 0.0:
            return self.origin[0] + u, self.origin[1] + v
        t = math.radians(self.rotation)
        return (self.origin[0] + math.cos(t) * u - math.sin(t) * v,
                self.origin[1] + math.sin(t) * u + math.cos(t) * v)


# ----------------------------------------------------------------------------- building


def _fail(key: str, value: Any, why: str) -> NoReturn:
    raise ScenarioError(f"{key} = {value!r}: {why}")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


def parse_scenario(data: Any, default_name: str = "scenario", base_dir: str | Path | None = None) -> Scenario:
    """Validate a parsed YAML document against docs/scenario-file.md and build a :class:`Scenario`.

    ``base_dir`` is where relative ``environment_prior`` paths are found (default: the working
    directory; :func:`load_scenario` passes the scenario file's folder).
    """
    from pydantic import ValidationError

    from search_planner.model.scenario_file import ScenarioFile, error_message

    try:
        doc = ScenarioFile.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(error_message(exc)) from None
    m = len(doc.environments)
    names = [env.name or f"w{j + 1}" for j, env in enumerate(doc.environments)]
    for j, env_name in enumerate(names):
        if env_name in names[:j]:
            _fail(f"environments[{j}].name", env_name, "duplicate environment name")
    env_sensor = _env_sensor(doc.environment_sensor, m)

    base = Path(base_dir) if base_dir is not None else Path.cwd()
    raster = _raster_prior(doc, m, base)
    rotated = doc.grid.rotation != 0.0 and raster is not None and raster.resolution is not None
    grid = _grid(doc.grid, raster, rotated)
    if rotated:
        raster = _sampled_raster(raster, grid, doc.grid.rotation)
    if raster is None:
        env_prior, labels = _layout_prior(doc, grid.rows, grid.cols, m)
    else:
        env_prior, labels = raster.prior.reshape(-1, m), raster.labels

    max_count = doc.objects.max_count
    if doc.objects.prior is None:
        object_prior = np.full(max_count + 1, 1.0 / (max_count + 1))
    elif len(doc.objects.prior) != max_count + 1:
        _fail("objects.prior", doc.objects.prior, f"must have max_count + 1 = {max_count + 1} entries")
    else:
        object_prior = np.array(doc.objects.prior)

    area = _survey_area(doc, grid, base)
    lanes = _lanes(doc, grid, area, None if raster is None else raster.valid)
    geometry = LaneGeometry.full(grid.rows, grid.cols) if lanes is None else lanes
    missions = {}
    fleet = _fleet(doc.missions.search, grid, geometry, doc.vehicle.speed)
    for vehicle in VEHICLES:
        spec = getattr(doc.missions, vehicle)
        if fleet and vehicle == "search":
            missions[vehicle] = fleet[0][1]  # the first vehicle stands for the fleet where one is needed
            continue
        if spec.budget is None:
            _fail(f"missions.{vehicle}.budget", None, "required (or, for search, a list of vehicles)")
        if spec.start.row >= grid.rows:
            _fail(f"missions.{vehicle}.start.row", spec.start.row, f"must be < grid.rows = {grid.rows}")
        end = _mission_end(vehicle, spec, geometry)
        budget = _budget_moves(spec.budget, f"missions.{vehicle}.budget", grid.resolution, doc.vehicle.speed)
        missions[vehicle] = Mission(budget=budget, start_row=spec.start.row, start_side=spec.start.side,
                                    max_visits=spec.max_visits or DEFAULT_MAX_VISITS[vehicle], end=end)

    return Scenario(
        name=doc.name or default_name, rows=grid.rows, cols=grid.cols, resolution=grid.resolution,
        origin=grid.origin, frame_id=doc.grid.frame_id,
        object_prior=_readonly(object_prior), env_names=tuple(names),
        detection=_readonly(np.array([e.detection for e in doc.environments])),
        false_alarm=_readonly(np.array([e.false_alarm for e in doc.environments])),
        env_sensor=_readonly(env_sensor), env_prior=_readonly(env_prior), region_names=tuple(labels),
        over=doc.loss.over, under=doc.loss.under, unsearched_weight=doc.loss.unsearched_weight, missions=missions,
        characterization_trials=doc.characterization_trials, entropy_beta=doc.entropy_beta, seed=doc.seed,
        calibration_weight=doc.calibration_weight,
        crs=grid.crs, crs_origin=grid.crs_origin, rotation=float(doc.grid.rotation), lanes=lanes,
        survey_area=area, vehicle_speed=doc.vehicle.speed, fleet=fleet,
    )


def _fleet(spec: Any, grid: Any, geometry: LaneGeometry, speed: float | None) -> tuple[tuple[str, Mission], ...]:
    """``missions.search.vehicles`` as (name, mission) pairs, ``max_visits`` shared (docs/fleets.md)."""
    if spec.vehicles is None:
        return ()
    for key in ("budget", "start"):
        if key in spec.model_fields_set:
            _fail(f"missions.search.{key}", getattr(spec, key).model_dump() if key == "start" else spec.budget,
                  "give it per vehicle in missions.search.vehicles, not for the whole fleet")
    fleet, names = [], set()
    for i, vehicle in enumerate(spec.vehicles):
        key = f"search.vehicles[{i}]"
        if vehicle.name in names:
            _fail(f"missions.{key}.name", vehicle.name, "a duplicate: every vehicle needs its own name")
        names.add(vehicle.name)
        if vehicle.start.row >= grid.rows:
            _fail(f"missions.{key}.start.row", vehicle.start.row, f"must be < grid.rows = {grid.rows}")
        end = _mission_end(key, vehicle, geometry)
        budget = _budget_moves(vehicle.budget, f"missions.{key}.budget", grid.resolution, speed)
        fleet.append((vehicle.name, Mission(budget=budget, start_row=vehicle.start.row, start_side=vehicle.start.side,
                                            max_visits=spec.max_visits or DEFAULT_MAX_VISITS["search"], end=end)))
    return tuple(fleet)


MAX_BUDGET = 100_000  # moves (scenario_file.MissionSpec)


def _budget_moves(budget: int | Distance, key: str, resolution: float, speed: float | None) -> int:
    """A budget in whole moves: ``{km}`` and ``{hours}`` (at ``vehicle.speed``) are converted and
    rounded down, so the mission never flies farther or longer than given (docs/scenario-file.md)."""
    if isinstance(budget, int):
        return budget
    given = budget.model_dump(exclude_none=True)
    if len(given) != 1:
        _fail(key, given, "give exactly one of 'km' or 'hours' (or a number of moves)")
    if budget.hours is not None and speed is None:
        _fail(key, given, "a budget in hours needs vehicle.speed (m/s)")
    metres = budget.km * 1000.0 if budget.km is not None else budget.hours * 3600.0 * speed
    moves = math.floor(metres / resolution + 1e-9)  # 1e-9: 0.3 km of 0.1 m cells is 3000 moves, not 2999
    if moves > MAX_BUDGET:
        _fail(key, given, f"is {moves} moves of {resolution:g} m: must be at most {MAX_BUDGET}")
    return moves


def _env_sensor(sensor: EnvironmentSensor, m: int) -> np.ndarray:
    if (sensor.accuracy is None) == (sensor.matrix is None):
        _fail("environment_sensor", sensor.model_dump(exclude_none=True), "give exactly one of 'accuracy' or 'matrix'")
    if sensor.accuracy is not None:
        if len(sensor.accuracy) != m:
            _fail("environment_sensor.accuracy", sensor.accuracy, f"must be a list of {m} probabilities")
        if m == 1 and sensor.accuracy[0] != 1.0:
            _fail("environment_sensor.accuracy[0]", sensor.accuracy[0], "must be 1 with a single environment")
        return environment_sensor_from_accuracy(np.array(sensor.accuracy))
    if len(sensor.matrix) != m or any(len(row) != m for row in sensor.matrix):
        _fail("environment_sensor.matrix", sensor.matrix, f"must be a {m}x{m} list of lists")
    return _columns_sum_to_one(np.array(sensor.matrix), "environment_sensor.matrix")


def _columns_sum_to_one(a: np.ndarray, key: str) -> np.ndarray:
    from search_planner.model.scenario_file import ROW_SUM_TOLERANCE

    for j in range(a.shape[1]):
        if abs(a[:, j].sum() - 1.0) > ROW_SUM_TOLERANCE:
            _fail(f"{key}[*][{j}]", a[:, j].tolist(), f"column must sum to 1 (sums to {a[:, j].sum():.12g})")
    return a


def _layout_prior(doc: ScenarioFile, rows: int, cols: int, m: int) -> tuple[np.ndarray, list[str]]:
    """The prior from ``regions`` + ``layout`` (docs/scenario-file.md "Keys": regions, layout)."""
    for key in ("regions", "layout"):
        if getattr(doc, key) is None:
            raise ScenarioError(f"{key}: required key is missing (or give environment_prior)")
    for name, p in doc.regions.items():
        if len(p) != m:
            _fail(f"regions.{name}", p, f"must have {m} entries (one per environment)")
    if len(doc.layout) != rows:
        _fail("layout", f"<{len(doc.layout)} rows>", f"must have grid.rows = {rows} rows")
    labels: list[str] = []
    for r, line in enumerate(doc.layout):
        cells = line.split()
        if len(cells) != cols:
            _fail(f"layout[{r}]", line, f"ragged layout: has {len(cells)} cells, grid.cols = {cols}")
        for c, label in enumerate(cells):
            if label not in doc.regions:
                _fail(f"layout[{r}][{c}]", label, f"unknown region (defined: {', '.join(sorted(doc.regions))})")
        labels.extend(cells)
    return np.array([doc.regions[label] for label in labels]), labels


def _raster_prior(doc: ScenarioFile, m: int, base_dir: Path) -> PriorRaster | None:
    """The prior of ``environment_prior`` (docs/survey-data.md), or None without one."""
    prior = doc.environment_prior
    if prior is None:
        return None
    from search_planner.model.scenario_file import ClassesPrior, GeoTiffPrior

    for key in ("regions", "layout"):
        if getattr(doc, key) is not None:
            raise ScenarioError(f"{key}: give either environment_prior or regions + layout, not both")
    if isinstance(prior, ClassesPrior):
        key, file = "environment_prior.classes", prior.classes
        confusion = np.array(prior.confusion)
        if any(len(row) != m for row in prior.confusion):
            _fail("environment_prior.confusion", prior.confusion, f"every row must have {m} entries (one per env)")
        _columns_sum_to_one(confusion, "environment_prior.confusion")
        if prior.base_rate is not None and len(prior.base_rate) != m:
            _fail("environment_prior.base_rate", prior.base_rate, f"must have {m} entries (one per environment)")
        base_rate = np.full(m, 1.0 / m) if prior.base_rate is None else np.array(prior.base_rate)
    elif isinstance(prior, GeoTiffPrior):
        key, file = "environment_prior.geotiff", prior.geotiff
    else:
        key, file = "environment_prior.npy", prior.npy
    path = Path(file) if Path(file).is_absolute() else base_dir / file
    try:
        if isinstance(prior, ClassesPrior):
            return read_classes_prior(path, confusion, base_rate)
        if isinstance(prior, GeoTiffPrior):
            return read_geotiff_prior(path, m, prior.normalise)
        return read_npy_prior(path, m, prior.normalise)
    except RasterError as exc:
        _fail(key, file, str(exc))


@dataclass(frozen=True)
class _GridGeometry:
    rows: int
    cols: int
    resolution: float
    origin: tuple[float, float]
    crs: str | None
    crs_origin: tuple[float, float] | None


def _grid(grid: Grid, raster: PriorRaster | None, rotated: bool = False) -> _GridGeometry:
    """Rows, cols, resolution, origin and CRS: from the scenario, from the raster, agreeing where both give them
    (a rotated grid over a georeferenced raster is given in full and samples the raster, docs/survey-areas.md)."""
    given = {"rows": grid.rows, "cols": grid.cols, "resolution": grid.resolution,
             "origin": None if grid.origin is None else tuple(grid.origin)}
    if rotated:
        for key, value in given.items():
            if value is None:
                raise ScenarioError(f"grid.{key}: required key is missing (a rotated grid over a raster prior is "
                                    "given in full: rows, cols, resolution, origin, rotation)")
    if raster is not None:
        source = f"the environment_prior raster {raster.path.name!r}"
        found = {} if rotated else {"rows": raster.prior.shape[0], "cols": raster.prior.shape[1],
                                    "resolution": raster.resolution, "origin": raster.origin}
        for key, value in found.items():
            if value is None:
                continue
            if given[key] is not None and not np.allclose(given[key], value, rtol=0.0, atol=1e-6):
                _fail(f"grid.{key}", grid.origin if key == "origin" else given[key],
                      f"disagrees with {source}, which has {key} {value}")
            given[key] = value
    for key in ("rows", "cols"):
        if given[key] is None:
            raise ScenarioError(f"grid.{key}: required key is missing")
    crs = grid.crs
    if crs is None and (raster is None or raster.crs is None):
        return _GridGeometry(given["rows"], given["cols"], *_resolution_origin(given), None, None)
    from search_planner.io.geo import crs_name, projected_crs, same_crs  # pyproj: only for a CRS

    if crs is not None:
        try:
            projected_crs(crs)
        except ValueError as exc:
            _fail("grid.crs", grid.crs, str(exc))
    if raster is not None and raster.crs is not None:
        if crs is not None and not same_crs(crs, raster.crs):
            _fail("grid.crs", grid.crs, f"disagrees with the CRS of {source} ({crs_name(raster.crs)})")
        if crs is None:
            try:
                projected_crs(raster.crs)
            except ValueError as exc:
                _fail("environment_prior", raster.path.name, f"the raster's CRS: {exc}")
        crs = raster.crs
    resolution, origin = _resolution_origin(given)
    # docs/survey-data.md "The CRS and the map frame": the map frame is the CRS translated to the grid origin.
    return _GridGeometry(given["rows"], given["cols"], resolution, (0.0, 0.0), crs, origin)


def _resolution_origin(given: dict[str, Any]) -> tuple[float, tuple[float, float]]:
    resolution = 1.0 if given["resolution"] is None else float(given["resolution"])
    origin = (0.0, 0.0) if given["origin"] is None else (float(given["origin"][0]), float(given["origin"][1]))
    return resolution, origin


def _sampled_raster(raster: PriorRaster, grid: _GridGeometry, rotation: float) -> PriorRaster:
    """The raster sampled at the rotated grid's cell centres (docs/survey-areas.md "Raster priors")."""
    origin = grid.origin if grid.crs_origin is None else grid.crs_origin  # the raster's coordinates
    centres = cell_centres(grid.rows, grid.cols, origin, grid.resolution, rotation)
    return raster.sampled(centres[:, 0], centres[:, 1], (grid.rows, grid.cols))


def _geojson_polygon(key: str, file: str, grid: _GridGeometry, base_dir: Path) -> Polygon:
    """A GeoJSON polygon (longitude/latitude) in map coordinates: to grid.crs, less the grid origin."""
    from search_planner.io.geo import from_lonlat
    from search_planner.io.geojson_area import AreaFileError, read_polygon_lonlat

    if grid.crs is None:
        _fail(key, file, "a GeoJSON polygon is in longitude/latitude: it needs grid.crs to reach the map frame")
    try:
        exterior, holes = read_polygon_lonlat(Path(file) if Path(file).is_absolute() else base_dir / file)
    except AreaFileError as exc:
        _fail(key, file, str(exc))

    def to_map(ring: np.ndarray) -> np.ndarray:
        x, y = from_lonlat(grid.crs, ring[:, 0], ring[:, 1])
        return np.column_stack([x - grid.crs_origin[0], y - grid.crs_origin[1]])

    polygon = Polygon.from_points(to_map(exterior), [to_map(h) for h in holes])
    if not all(np.isfinite(ring).all() for ring in polygon.rings):
        _fail(key, file, f"its points cannot be converted to grid.crs ({grid.crs})")
    return polygon


def _polygon(key: str, spec: Any, grid: _GridGeometry, base_dir: Path) -> Polygon:
    """One ``area`` / ``no_go`` polygon in map coordinates, checked (docs/survey-areas.md)."""
    from search_planner.model.scenario_file import GeoJsonPolygon

    if isinstance(spec, GeoJsonPolygon):
        polygon = _geojson_polygon(f"{key}.geojson", spec.geojson, grid, base_dir)
        problem = polygon_problem(polygon)
        if problem is not None:
            _fail(f"{key}.geojson", spec.geojson, f"{problem[0]} {problem[1]}")
        return polygon
    polygon = Polygon.from_points(spec.exterior, spec.holes)
    problem = polygon_problem(polygon)
    if problem is not None:
        ring = spec.exterior if problem[0] == "exterior" else spec.holes[int(problem[0][6:-1])]
        _fail(f"{key}.{problem[0]}", ring if len(ring) <= 6 else f"<{len(ring)} points>", problem[1])
    return polygon


def _survey_area(doc: ScenarioFile, grid: _GridGeometry, base_dir: Path) -> SurveyArea | None:
    """The ``area`` and ``no_go`` polygons, None without either."""
    if doc.area is None and not doc.no_go:
        return None
    area = None if doc.area is None else _polygon("area", doc.area, grid, base_dir)
    return SurveyArea(area, tuple(_polygon(f"no_go[{k}]", z, grid, base_dir) for k, z in enumerate(doc.no_go)))


def _lanes(doc: ScenarioFile, grid: _GridGeometry, area: SurveyArea | None,
           valid: np.ndarray | None) -> LaneGeometry | None:
    """The survey area's runs (docs/survey-areas.md "Lanes"), None for the whole grid. The inputs are
    applied in turn (area, raster data, each no-go zone); an error names the first that breaks the lanes."""
    if area is None and valid is None:
        return None
    rows, cols = grid.rows, grid.cols

    def units(polygon: Polygon) -> Polygon:
        return polygon.mapped(lambda p: grid_units(p, grid.origin, grid.resolution, doc.grid.rotation))

    steps: list[tuple[str, Any]] = []
    if area is not None and area.area is not None:
        steps.append(("area", lambda s, b: (s & centres_inside(units(area.area), grid_centres(rows, cols))
                                            .reshape(rows, cols), b)))
    if valid is not None:
        steps.append(("environment_prior", lambda s, b: (s & valid, b)))
    for k, zone in enumerate(() if area is None else area.no_go):
        steps.append((f"no_go[{k}]", lambda s, b, zone=zone: (s, b | blocked_mask(units(zone), rows, cols))))
    survey, blocked = np.ones((rows, cols), dtype=bool), np.zeros((rows, cols + 2), dtype=bool)
    geometry = LaneGeometry.full(rows, cols)
    for key, step in steps:
        survey, blocked = step(survey, blocked)
        try:
            geometry = LaneGeometry.from_masks(survey, blocked)
        except GeometryError as exc:
            raise ScenarioError(f"{key}: {exc}") from None
    return None if geometry.is_full else geometry


def _mission_end(vehicle: str, spec: Any, geometry: LaneGeometry) -> tuple[int, int] | None:
    """Check the start row has a run and ``end`` is a reachable unblocked cell; the end cell or None."""
    key = f"missions.{vehicle}"
    if not geometry.has_run(spec.start.row):
        first, last = geometry.run_rows
        _fail(f"{key}.start.row", spec.start.row, f"row {spec.start.row} has no survey cell (the rows with "
              f"survey cells are {first}..{last})")
    if spec.end is None:
        return None
    end = (spec.end.row, spec.end.col)
    if end[0] >= geometry.rows:
        _fail(f"{key}.end.row", end[0], f"must be < grid.rows = {geometry.rows}")
    if end[1] > geometry.cols:
        _fail(f"{key}.end.col", end[1], f"must be <= grid.cols = {geometry.cols} (the east outside column)")
    shown = spec.end.model_dump()
    if geometry.is_blocked(*end):
        _fail(f"{key}.end", shown, "the recovery cell is blocked (it shares interior with a no_go zone)")
    side = WEST if spec.start.side == "west" else EAST
    start = (spec.start.row, geometry.edge_col(spec.start.row, side))
    if geometry.recovery_cost(start, end) < 0:
        _fail(f"{key}.end", shown, f"unreachable from the start edge cell {start} over unblocked cells")
    return end


# ----------------------------------------------------------------------------- loading


def packaged_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    folder = resources.files("search_planner") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def scenario_text(source: str | Path) -> str:
    """The YAML text of a scenario file or of a packaged scenario's name."""
    path = Path(source)
    if path.is_file():
        try:
            return path.read_text()
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"scenario = {str(source)!r}: not UTF-8 text (byte {exc.object[exc.start]:#04x} "
                                f"at offset {exc.start})") from None
        except OSError as exc:
            raise ScenarioError(f"scenario = {str(source)!r}: cannot be read ({exc.strerror})") from None
    if path.is_dir():
        raise ScenarioError(f"scenario = {str(source)!r}: is a directory, not a scenario file")
    if str(source) in packaged_scenarios():
        return (resources.files("search_planner") / "scenarios" / f"{source}.yaml").read_text()
    raise ScenarioError(
        f"scenario = {str(source)!r}: no such file and no packaged scenario of that name "
        f"(packaged: {', '.join(packaged_scenarios())})"
    )


def _base_dir(source: str | Path) -> Path:
    """The folder a scenario's relative file names are read from: its file's, or the packaged scenarios'."""
    if Path(source).is_file():
        return Path(source).resolve().parent
    return Path(str(resources.files("search_planner") / "scenarios")).resolve()


def _default_name(source: str | Path) -> str:
    """The name a scenario without a ``name`` key gets: its file's stem, or the packaged name."""
    return Path(source).stem if Path(source).is_file() else str(source)


def _yaml(text: str, source: str | Path) -> Any:
    import yaml

    try:
        return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))  # libyaml's: 15x faster
    except yaml.YAMLError as exc:
        raise ScenarioError(f"scenario = {str(source)!r}: not valid YAML: {exc}") from None


def scenario_document(source: str | Path) -> tuple[Any, str, Path]:
    """A scenario file's (or packaged scenario's) parsed YAML, its default name, and the folder its
    relative ``environment_prior`` paths are read from (the file's own)."""
    return _yaml(scenario_text(source), source), _default_name(source), _base_dir(source)


def validated_text(source: str | Path, text: str) -> tuple[Scenario, str, References | None]:
    """The scenario validated from ``text`` (read from ``source``), its default name, and what it read
    besides (:mod:`.scenario_references`; None when that cannot be recorded or when the file, or a
    file it refers to, changed while it was validated: then it is not to be cached)."""
    data, default_name, base_dir = _yaml(text, source), _default_name(source), _base_dir(source)
    before = References.of(data, base_dir)
    scenario = parse_scenario(data, default_name, base_dir)
    unchanged = before is not None and scenario_text(source) == text and References.of(data, base_dir) == before
    return scenario, default_name, before if unchanged else None


def load_scenario(source: str | Path) -> Scenario:
    """Load a scenario from a YAML path or a packaged scenario's name (e.g. ``paper``); a file
    validated before, whose referred files are unchanged, comes from the cache of validated
    scenarios (``scenario_cache``)."""
    from search_planner.model.scenario_cache import cached_scenario, store_scenario

    text = scenario_text(source)
    scenario = cached_scenario(text, _default_name(source), _base_dir(source), Scenario)
    if scenario is None:
        scenario, default_name, references = validated_text(source, text)
        if references is not None:
            store_scenario(text, default_name, scenario, references)
    return scenario
