"""The scenario file's typed models (pydantic v2): the one definition of its keys, types,
defaults and ranges (docs/scenario-file.md), and of its published JSON Schema.

Checks that relate keys to each other (lengths against the environment count, layout against
regions, start rows against the grid, raster priors) are made when the validated file becomes a
:class:`search_planner.model.scenario.Scenario`.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    WithJsonSchema,
    model_validator,
)
from pydantic_core import PydanticCustomError

ROW_SUM_TOLERANCE = 1e-9


def _sums_to_one(p: list[float]) -> list[float]:
    total = sum(p)
    if abs(total - 1.0) > ROW_SUM_TOLERANCE:
        raise PydanticCustomError("sum", "must sum to 1 (sums to {total})", {"total": f"{total:.12g}"})
    return p


def _epsg(value: Any) -> Any:
    """An EPSG integer (>= 1, as the schema's ``minimum``) becomes ``EPSG:<n>``; a string is kept;
    anything else is refused, the error showing the value as written."""
    if isinstance(value, str):
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        if value < 1:
            raise PydanticCustomError("epsg", "an EPSG code is an integer >= 1")
        return f"EPSG:{value}"
    raise PydanticCustomError("epsg", "expected a CRS string (EPSG:32619, WKT, PROJ) or an EPSG integer "
                                      "code (32619, not 32619.0)")


Probability = Annotated[float, Field(ge=0.0, le=1.0)]
Distribution = Annotated[list[Probability], Field(min_length=1), AfterValidator(_sums_to_one)]
Crs = Annotated[
    str, BeforeValidator(_epsg),
    WithJsonSchema({"anyOf": [{"type": "string"}, {"type": "integer", "minimum": 1}],
                    "description": "a projected CRS: any string pyproj accepts (EPSG:32619, WKT, PROJ) "
                                   "or an EPSG code"}),
]


class _Model(BaseModel):
    """Strict types (no silent float -> int, no bool as number), finite floats, unknown keys refused."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            allowed = set(cls.model_fields)
            for key, value in data.items():
                if key not in allowed:
                    raise PydanticCustomError("unknown_key", "unknown key (allowed: {allowed})",
                                              {"key": str(key), "value": value, "allowed": ", ".join(sorted(allowed))})
        return data


class Grid(_Model):
    """The cell grid; with a raster prior rows, cols, resolution, origin and crs come from the raster."""

    rows: int | None = Field(None, ge=1, description="cells north-south (required without a raster prior)")
    cols: int | None = Field(None, ge=1, description="cells east-west (required without a raster prior)")
    resolution: float | None = Field(None, gt=0, description="cell side in metres (default 1)")
    origin: list[float] | None = Field(None, min_length=2, max_length=2,
                                       description="[x, y] of the grid's south-west corner (default [0, 0])")
    frame_id: str = Field("map", min_length=1, description="ROS frame of paths, grids and detections")
    crs: Crs | None = Field(None, description="projected CRS the origin is given in (enables GeoJSON/GeoTIFF)")
    rotation: float = Field(0.0, ge=-360.0, le=360.0, description="degrees counter-clockwise from the map's x "
                            "axis to the grid's column axis (the lanes' direction), about the origin")


class Objects(_Model):
    max_count: int = Field(ge=1, description="L: at most this many objects per cell")
    prior: Distribution | None = Field(None, description="P(X = x), x = 0..L (default uniform)")


class Environment(_Model):
    name: str | None = Field(None, min_length=1, description="label (default w<j>)")
    detection: float = Field(gt=0.0, le=1.0, description="D_j, detection probability")
    false_alarm: float = Field(ge=0.0, lt=1.0, description="F_j, probability of one or more false alarms")


class EnvironmentSensor(_Model):
    """Exactly one of ``accuracy`` (diagonal, errors spread evenly) or ``matrix``."""

    accuracy: list[Probability] | None = Field(None, description="a_jj, one per environment")
    matrix: list[list[Probability]] | None = Field(None, description="a[i][j] = P(Y = w_i | E = w_j)")


class GeoTiffPrior(_Model):
    geotiff: str = Field(min_length=1, description="GeoTIFF, band j = P(E = w_j); relative to the scenario file")
    normalise: bool = Field(False, description="divide each cell by its band sum instead of requiring 1")


class ClassesPrior(_Model):
    classes: str = Field(min_length=1, description="single-band raster of class indices 0..C-1")
    confusion: list[list[Probability]] = Field(min_length=1, description="confusion[c][j] = P(class c | E = w_j)")
    base_rate: Distribution | None = Field(None, description="P(E = w_j) before the classifier (default uniform)")


class NpyPrior(_Model):
    npy: str = Field(min_length=1, description="numpy .npy array [rows, cols, m], row 0 at the grid origin")
    normalise: bool = Field(False, description="divide each cell by its sum instead of requiring 1")


PRIOR_FORMS = ("geotiff", "classes", "npy")
BUDGET_FORMS = ("moves", "distance")


def _prior_form(value: Any) -> str | None:
    if isinstance(value, dict):
        forms = [form for form in PRIOR_FORMS if form in value]
        return forms[0] if len(forms) == 1 else None
    return None


EnvironmentPrior = Annotated[
    Annotated[GeoTiffPrior, Tag("geotiff")] | Annotated[ClassesPrior, Tag("classes")]
    | Annotated[NpyPrior, Tag("npy")],
    Discriminator(_prior_form, custom_error_type="prior_form",
                  custom_error_message="must be a mapping with exactly one of 'geotiff', 'classes' or 'npy'"),
]


MapPoint = Annotated[list[float], Field(min_length=2, max_length=2)]
Ring = Annotated[list[MapPoint], Field(min_length=3)]


class InlinePolygon(_Model):
    exterior: Ring = Field(description="[[x, y], ...] in map coordinates (closing the ring is optional)")
    holes: list[Ring] = Field(default_factory=list, description="rings cut out of the polygon")


class GeoJsonPolygon(_Model):
    geojson: str = Field(min_length=1, description="GeoJSON Feature (a Polygon or a one-polygon MultiPolygon) "
                         "in longitude/latitude, converted with grid.crs; relative to the scenario file")


POLYGON_TAGS = {"exterior": "inline polygon", "geojson": "geojson polygon"}  # tags, never keys


def _polygon_form(value: Any) -> str | None:
    if isinstance(value, dict):
        forms = [tag for key, tag in POLYGON_TAGS.items() if key in value]
        return forms[0] if len(forms) == 1 else None
    return None


SurveyPolygon = Annotated[
    Annotated[InlinePolygon, Tag("inline polygon")] | Annotated[GeoJsonPolygon, Tag("geojson polygon")],
    Discriminator(_polygon_form, custom_error_type="polygon_form",
                  custom_error_message="must be a mapping with exactly one of 'exterior' (and 'holes') or 'geojson'"),
]


class Loss(_Model):
    over: float = Field(3.0, gt=0.0, description="loss of over-estimating an object count")
    under: float = Field(1.0, gt=0.0, description="loss of under-estimating an object count")
    unsearched_weight: float = Field(0.0, ge=0.0, lt=1.0, description="c': weight of unsearched cells")


class Start(_Model):
    row: int = Field(0, ge=0, description="row of the start edge cell (a row with survey cells)")
    side: Literal["west", "east"] = Field("west", description="side of the row's run the vehicle starts on")


class End(_Model):
    row: int = Field(ge=0, description="row of the recovery cell")
    col: int = Field(ge=-1, description="column of the recovery cell, -1 .. cols (the outside columns included)")


class Distance(_Model):
    """A budget as a distance or an endurance; converted to whole moves, rounded down (docs/scenario-file.md)."""

    km: float | None = Field(None, gt=0.0, description="kilometres the vehicle may fly")
    hours: float | None = Field(None, gt=0.0, description="hours the vehicle may fly (needs vehicle.speed)")


def _budget_form(value: Any) -> str:
    return "distance" if isinstance(value, dict) else "moves"


Budget = Annotated[
    Annotated[Annotated[int, Field(ge=0, le=100_000)], Tag("moves")] | Annotated[Distance, Tag("distance")],
    Discriminator(_budget_form),
]


class MissionSpec(_Model):
    budget: Budget = Field(description="moves the vehicle may make, or {km: ...} or {hours: ...}")
    start: Start = Field(default_factory=Start)
    end: End | None = Field(None, description="recovery cell: after its last measured cell the vehicle flies a "
                            "shortest route over unblocked cells to it (default: none)")
    max_visits: int | None = Field(None, ge=1, le=100, description="visit cap per cell (default 3; "
                                   "characterization 1); a cap above the budget is the budget")


class FleetVehicleSpec(_Model):
    name: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$", description="unique: a letter, then letters, digits, _")
    budget: Budget = Field(description="moves the vehicle may make, or {km: ...} or {hours: ...}")
    start: Start = Field(default_factory=Start)
    end: End | None = Field(None, description="recovery cell (default: none)")


class SearchMissionSpec(MissionSpec):
    budget: Budget | None = Field(None, description="moves the vehicle may make, or {km: ...} or {hours: ...}; "
                                  "required without vehicles, refused with them")
    vehicles: list[FleetVehicleSpec] | None = Field(None, min_length=1, description="a fleet (docs/fleets.md): "
                                                    "each vehicle flies its own band of rows")


class Missions(_Model):
    search: SearchMissionSpec
    characterization: MissionSpec
    combined: MissionSpec


class Vehicle(_Model):
    speed: float | None = Field(None, gt=0.0, description="speed over ground in m/s (durations, budgets in hours)")


class ScenarioFile(_Model):
    """A search_planner scenario (docs/scenario-file.md). Give the environment prior either as
    ``regions`` + ``layout`` or as ``environment_prior``, not both."""

    model_config = ConfigDict(title="search_planner scenario")

    name: str | None = Field(None, min_length=1, description="default: the file's name")
    grid: Grid
    objects: Objects
    environments: list[Environment] = Field(min_length=1, description="order = index 1..m")
    environment_sensor: EnvironmentSensor
    regions: dict[str, Distribution] | None = Field(None, min_length=1,
                                                    description="name -> P(E) of the region's cells")
    layout: list[str] | None = Field(None, description="one string of region names per row, row 0 first")
    environment_prior: EnvironmentPrior | None = Field(None, description="per-cell prior from a raster or array")
    area: SurveyPolygon | None = Field(None, description="the survey area (default: the whole grid): cells whose "
                                       "centre lies inside it are surveyed")
    no_go: list[SurveyPolygon] = Field(default_factory=list, description="zones the vehicle must not enter: a cell "
                                       "whose square shares interior with one is blocked")
    loss: Loss = Field(default_factory=Loss)
    missions: Missions
    vehicle: Vehicle = Field(default_factory=Vehicle)
    characterization_trials: int = Field(20, ge=0, le=1_000_000, description="N-bar samples; 0 = exact "
                                         "enumeration")
    entropy_beta: float = Field(0.5, gt=0.0, description="beta of the entropy objective")
    calibration_weight: float = Field(1.0, ge=0.0, description="mu of the calibrated objective: the price of one "
                                      "unit of expected forecast error in log accuracy")
    seed: int = Field(0, ge=0, le=2**63 - 1, description="seed of sampled values and simulations (a ROS 2 "
                      "integer parameter: at most 2^63 - 1)")


# ----------------------------------------------------------------------------- error messages

_REASONS = {
    "int_type": "must be an integer", "int_from_float": "must be an integer", "float_type": "must be a number",
    "finite_number": "must be a finite number", "string_type": "must be a string", "bool_type": "must be true or false",
    "list_type": "must be a list", "dict_type": "must be a mapping", "model_type": "must be a mapping",
    "model_attributes_type": "must be a mapping", "greater_than": "must be > {gt:g}",
    "greater_than_equal": "must be >= {ge:g}", "less_than": "must be < {lt:g}", "less_than_equal": "must be <= {le:g}",
    "literal_error": "must be one of {expected}", "too_short": "must have at least {min_length} entries",
    "too_long": "must have at most {max_length} entries", "string_too_short": "must be a non-empty string",
}


def key_path(loc: tuple[Any, ...]) -> str:
    """``('environments', 0, 'detection')`` -> ``environments[0].detection`` (discriminator tags dropped)."""
    text = ""
    for i, part in enumerate(loc):
        if (i and loc[i - 1] == "environment_prior" and part in PRIOR_FORMS) or part in POLYGON_TAGS.values():
            continue  # the tag of the tagged union, not a key
        if i and loc[i - 1] == "budget" and part in BUDGET_FORMS:
            continue
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def _schema_node(model: type[BaseModel], loc: tuple[Any, ...]) -> dict[str, Any] | None:
    """The JSON-Schema node of the value at ``loc`` (None where it is not one plain node)."""
    schema = model.model_json_schema()

    def plain(node: dict[str, Any]) -> dict[str, Any] | None:
        if "$ref" in node:
            node = schema["$defs"][node["$ref"].rsplit("/", 1)[-1]]
        options = [n for n in node.get("anyOf", [node]) if n.get("type") != "null"]
        if len(options) != 1:
            return None
        return plain(options[0]) if "$ref" in options[0] or "anyOf" in options[0] else options[0]

    node: dict[str, Any] | None = schema
    for previous, part in zip((None, *loc), loc, strict=False):
        if previous == "budget" and node is not None:  # an optional budget (a fleet's search mission)
            node = next((n for n in node.get("anyOf", []) if "oneOf" in n), node)
        if previous == "budget" and part in BUDGET_FORMS and node is not None and "oneOf" in node:
            node = node["oneOf"][BUDGET_FORMS.index(part)]  # the tagged union's branch
            continue
        node = plain(node) if node is not None else None
        if node is None:
            return None
        if isinstance(part, int):
            node = node.get("items")
        elif part in node.get("properties", {}):
            node = node["properties"][part]
        elif isinstance(node.get("additionalProperties"), dict):
            node = node["additionalProperties"]
        else:
            return None
    return plain(node) if node is not None else None


def _range(model: type[BaseModel], loc: tuple[Any, ...]) -> str | None:
    """``must be in (0, 1]`` for a value with two bounds in the schema, else None."""
    node = _schema_node(model, loc)
    if node is None:
        return None
    low = ("(", node["exclusiveMinimum"]) if "exclusiveMinimum" in node else ("[", node.get("minimum"))
    high = (")", node["exclusiveMaximum"]) if "exclusiveMaximum" in node else ("]", node.get("maximum"))
    if low[1] is None or high[1] is None:
        return None
    def shown(bound: float) -> str:  # integers in full (100000, not 1e+05)
        return str(int(bound)) if float(bound).is_integer() and abs(bound) < 2**63 else f"{bound:g}"

    return f"must be in {low[0]}{shown(low[1])}, {shown(high[1])}{high[0]}"


_BOUNDS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}


def error_message(error: ValidationError, root: str = "scenario") -> str:
    """pydantic's first error as ``key = value: reason`` (or ``key: required key is missing``)."""
    first = error.errors(include_url=False)[0]
    key, kind, ctx = key_path(first["loc"]), first["type"], first.get("ctx", {})
    if kind == "missing":
        return f"{key}: required key is missing"
    value = first.get("input")
    if kind == "unknown_key":
        key, value = (f"{key}.{ctx['key']}" if key else ctx["key"]), ctx["value"]
    reason = _REASONS[kind].format(**ctx) if kind in _REASONS else first["msg"]
    if kind in _BOUNDS:
        reason = _range(ScenarioFile, first["loc"]) or reason
    return f"{key or root} = {value!r}: {reason}"
