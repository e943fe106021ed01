"""Parameter sweeps: the Monte Carlo study over a grid of scenario-file edits (docs/trade-studies.md).

A sweep point is a set of assignments ``KEY = VALUE``, ``KEY`` a dotted path into the scenario
document (``environment_sensor.accuracy``, ``missions.characterization.budget``, ``loss.over``;
a list entry by its index, ``environments.0.detection``). A single value for a key whose value is
a list sets every entry. Every point is validated by :func:`parse_scenario` before any trial runs,
and each point's numbers are exactly ``evaluate``'s on the modified scenario with the same seed.
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from search_planner.evaluation.monte_carlo import FLOWN, Evaluation, check_flown_missions
from search_planner.model.likelihood import environment_sensor_from_accuracy
from search_planner.model.scenario import Scenario, ScenarioError, parse_scenario


class SweepError(ValueError):
    """A ``--set`` that names no scenario key or gives a value the scenario file rejects."""


@dataclass(frozen=True)
class Axis:
    """One swept key and its values, in the order given."""

    key: str
    values: tuple[Any, ...]


def parse_axis(text: str) -> Axis:
    """``KEY=V1,V2,…`` → :class:`Axis`; each value read as YAML (``0.9`` a number, ``west`` a string)."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise SweepError(f"--set {text!r}: expected KEY=V1,V2,...")
    parsed = []
    for token in values.split(","):
        token = token.strip()
        if not token:
            raise SweepError(f"--set {text!r}: empty value")
        try:
            parsed.append(yaml.safe_load(token))
        except yaml.YAMLError:
            raise SweepError(f"--set {key}={token}: not a value") from None
    return Axis(key, tuple(parsed))


def grid(axes: Sequence[Axis]) -> list[dict[str, Any]]:
    """Every combination of the axes' values, the last axis varying fastest."""
    keys = [axis.key for axis in axes]
    if len(set(keys)) != len(keys):
        raise SweepError(f"--set: key given twice in {', '.join(keys)}")
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(a.values for a in axes))]


def _step(node: Any, part: str, key: str) -> tuple[Any, Any]:
    """The container and index of ``part`` in ``node``; a missing mapping entry is created later."""
    if isinstance(node, list):
        if not part.isdigit() or not int(part) < len(node):
            raise SweepError(f"--set {key}: {part!r} is not an index of a {len(node)}-entry list")
        return node, int(part)
    if isinstance(node, dict):
        return node, part
    raise SweepError(f"--set {key}: {part!r} is below a value that is neither a mapping nor a list")


def set_key(document: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    """A copy of ``document`` with ``key`` set to ``value`` (a scalar for a list key sets every entry)."""
    doc = copy.deepcopy(document)
    parts = key.split(".")
    if any(not p for p in parts):
        raise SweepError(f"--set {key}: empty component in the key")
    node: Any = doc
    for part in parts[:-1]:
        container, index = _step(node, part, key)
        if isinstance(container, dict) and index not in container:
            container[index] = {}
        node = container[index]
    container, index = _step(node, parts[-1], key)
    old = container.get(index) if isinstance(container, dict) else container[index]
    if isinstance(old, list) and not isinstance(value, list):
        value = [value] * len(old)
    container[index] = value
    return doc


CLASSIFIER_ACCURACY = "environment_prior.accuracy"  # a sweep key, not a scenario key (docs/trade-studies.md)


def classifier_confusion(document: dict[str, Any], value: Any) -> list[list[float]]:
    """The confusion matrix of a ``classes`` prior with diagonal ``value`` (one number, or one per
    environment) and the rest of each column split equally over the other classes, as
    ``environment_sensor.accuracy`` builds its matrix; a :class:`SweepError` if the scenario has no
    square ``classes`` prior or the value is not a probability."""
    prior = document.get("environment_prior")
    if not isinstance(prior, dict) or not isinstance(prior.get("confusion"), list):
        raise SweepError(f"--set {CLASSIFIER_ACCURACY}: the scenario has no environment_prior with classes and "
                         "confusion (docs/survey-data.md)")
    m = len(document.get("environments") or [])
    classes = len(prior["confusion"])
    if classes != m:
        raise SweepError(f"--set {CLASSIFIER_ACCURACY}: needs as many classes as environments (the confusion "
                         f"matrix has {classes} rows, there are {m} environments)")
    diagonal = value if isinstance(value, list) else [value] * m
    if len(diagonal) != m or not all(isinstance(a, (int, float)) and not isinstance(a, bool) and 0 <= a <= 1
                                     for a in diagonal):
        raise SweepError(f"--set {CLASSIFIER_ACCURACY}={value}: must be a probability or {m} of them")
    return environment_sensor_from_accuracy(np.array(diagonal, dtype=float)).tolist()


def point_document(document: dict[str, Any], assignments: dict[str, Any]) -> dict[str, Any]:
    """``document`` with every assignment of one sweep point applied (``environment_prior.accuracy``
    rebuilds ``environment_prior.confusion``)."""
    for key, value in assignments.items():
        if key == CLASSIFIER_ACCURACY:
            key, value = "environment_prior.confusion", classifier_confusion(document, value)
        document = set_key(document, key, value)
    return document


def label(assignments: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in assignments.items())


def validate_points(document: dict[str, Any], points: Sequence[dict[str, Any]], name: str,
                    base_dir: str | Path | None = None, mode: str | None = None) -> list[Scenario]:
    """Every point's scenario, or a :class:`SweepError` naming the first point the file rejects, or
    (given ``mode``) whose missions that mode flies cannot measure a cell (relative raster paths
    are read from ``base_dir``, the scenario file's folder)."""
    scenarios = []
    for assignments in points:
        try:
            scenarios.append(parse_scenario(point_document(document, assignments), name, base_dir))
            if mode is not None:
                check_flown_missions(scenarios[-1], mode)
        except ScenarioError as exc:
            raise SweepError(f"--set {label(assignments)}: {exc}") from None
    return scenarios


def unflown_keys(axes: Sequence[Axis], mode: str) -> list[str]:
    """Keys of ``axes`` under a mission ``mode`` does not fly: sweeping them changes nothing
    (``max_visits`` of every mission sets how many measurements per cell are pre-drawn, so it is
    the one key of another mission that still counts)."""
    out = []
    for axis in axes:
        parts = axis.key.split(".")
        if len(parts) > 2 and parts[0] == "missions" and parts[1] not in FLOWN[mode] and parts[2] != "max_visits":
            out.append(axis.key)
    return out


@dataclass(frozen=True)
class PointTask:
    """One sweep point to evaluate (picklable: it travels to worker processes)."""

    index: int
    document: dict[str, Any]
    name: str
    mode: str
    trials: int
    seed: int
    base_dir: str | None = None  # absolute, so that a worker on another machine reads the same path


def run_point(task: PointTask) -> tuple[int, dict[str, Any] | None, str | None]:
    """``(index, evaluate JSON, None)``, or ``(index, None, message)`` if the point failed."""
    try:
        scenario = parse_scenario(task.document, task.name, task.base_dir)
        return task.index, Evaluation(scenario, task.mode).run(task.trials, task.seed).to_json(), None
    except Exception as exc:  # noqa: BLE001 -- one failing point must not lose the others
        return task.index, None, f"{type(exc).__name__}: {exc}"


MapFunction = Callable[..., list]


def run_sweep(document: dict[str, Any], name: str, axes: Sequence[Axis], mode: str, trials: int, seed: int,
              mapper: MapFunction, progress: Callable[[int, int], None] | None = None,
              base_dir: str | Path | None = None) -> dict[str, Any]:
    """``{"points": [{"set", "result"[, "error"]}, …]}`` in grid order; ``mapper(func, chunks, progress=)``
    runs the points (in-process, on processes or on a cluster); relative raster paths are read from
    ``base_dir`` (default: the working directory, as :func:`parse_scenario`)."""
    points = grid(axes)
    validate_points(document, points, name, base_dir, mode)
    where = str(Path(base_dir).resolve()) if base_dir is not None else None
    tasks = [PointTask(i, point_document(document, p), name, mode, trials, seed, where) for i, p in enumerate(points)]
    outcomes = mapper(run_point, tasks, progress=progress)
    out = []
    for assignments, (_, result, error) in zip(points, outcomes, strict=True):
        entry: dict[str, Any] = {"set": assignments, "result": result}
        if error is not None:
            entry["error"] = error
        out.append(entry)
    return {"points": out}
