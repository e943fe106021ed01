"""Mission bags (rosbag2, MCAP or sqlite3) through the pure-Python ``rosbags`` library: what a
recording holds, and the offline replay that rebuilds the belief without a ROS graph (docs/cli.md
``replay``).

Bags use standard ROS 2 type names and message definitions (rosbags' ROS 2 type store), so
``ros2 bag info`` / ``ros2 bag play`` read them. The recorder stores the scenario's YAML text and
the mission mode in the bag's ``custom_data``, so a bag replays without ``--scenario``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from search_planner.io.evidence_array import evidence_from_statistics
from search_planner.model.belief import ENVIRONMENT, SEARCH, BeliefState, DetectionError
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import Scenario, ScenarioError, parse_scenario
from search_planner.planning.flight_state import mission_start, past_visits, state_from_track
from search_planner.planning.path_decoding import measured_along
from search_planner.planning.planner import Planner, PlanResult

# (relative topic, ROS 2 type, latched): what a mission recording holds
RECORDED_TOPICS = (
    ("detections/search", "geometry_msgs/msg/PointStamped", False),
    ("detections/environment", "geometry_msgs/msg/PointStamped", False),
    ("characterization/path", "nav_msgs/msg/Path", True),
    ("search/path", "nav_msgs/msg/Path", True),
    ("belief/environment", "std_msgs/msg/Float64MultiArray", True),
    ("belief/objects", "std_msgs/msg/Float64MultiArray", True),
    ("search/anticipated_accuracy", "std_msgs/msg/Float64", True),
    ("ground_truth/environment", "nav_msgs/msg/OccupancyGrid", True),
    ("characterization/pose", "geometry_msgs/msg/PoseStamped", False),
    ("search/pose", "geometry_msgs/msg/PoseStamped", False),
    ("belief/evidence", "std_msgs/msg/Float64MultiArray", True),
    ("search/anticipated_log_accuracy", "std_msgs/msg/Float64", True),
)
POSE_SUFFIXES = {"characterization/pose": "characterization", "search/pose": "search"}
DETECTION_SUFFIXES = {"detections/search": SEARCH, "detections/environment": ENVIRONMENT}
PATH_SUFFIXES = {"characterization/path": "characterization", "search/path": "search"}
SCENARIO_KEY, MODE_KEY = "search_planner.scenario", "search_planner.mode"  # docs/bags.md
# written by the releases between the package's split into subpackages and this fix; still read
_MISNAMED_SCENARIO_KEY = "search_planner.model.scenario"
STORAGE = ("mcap", "sqlite3")


class BagError(ValueError):
    """A bag that cannot be used; the message says which bag and why."""


@lru_cache(maxsize=1)
def typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_KILTED)


def bag_qos(latched: bool):
    """The QoS a recorded topic was offered with (written to the bag for ``ros2 bag play``)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    zero = QosTime(sec=0, nsec=0)
    return Qos(history=QosHistory.KEEP_LAST, depth=1 if latched else 1000, reliability=QosReliability.RELIABLE,
               durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               deadline=zero, lifespan=zero, liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
               avoid_ros_namespace_conventions=False)


def open_writer(path: str | Path, storage: str = "mcap", scenario_text: str | None = None, mode: str = "separate"):
    """A rosbags Writer for a new bag folder, with the scenario and mode in its custom data."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    if storage not in STORAGE:
        raise BagError(f"storage = {storage!r}: choose from {', '.join(STORAGE)}")
    if Path(path).exists():
        raise BagError(f"bag {path}: already exists")
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
    if scenario_text is not None:
        writer.set_custom_data(SCENARIO_KEY, scenario_text)
    writer.set_custom_data(MODE_KEY, mode)
    return writer


def custom_data(path: str | Path) -> dict[str, str]:
    """The bag's ``custom_data`` (rosbag2 metadata.yaml), empty if absent."""
    meta = Path(path) / "metadata.yaml"
    try:
        info = yaml.safe_load(meta.read_text()).get("rosbag2_bagfile_information", {})
    except (OSError, yaml.YAMLError, AttributeError):
        return {}
    return dict(info.get("custom_data") or {})


def scenario_of(path: str | Path) -> Scenario | None:
    """The scenario recorded in a bag's metadata, or None if it holds none."""
    data = custom_data(path)
    text = data.get(SCENARIO_KEY, data.get(_MISNAMED_SCENARIO_KEY))
    if text is None:
        return None
    try:
        return parse_scenario(yaml.safe_load(text), "bag")
    except (ScenarioError, yaml.YAMLError) as exc:
        raise BagError(f"bag {path}: its recorded scenario is invalid: {exc}") from None


@dataclass
class RecordedPath:
    """A recorded path and the plan made again from the vehicle's state and the evidence of that moment."""

    topic: str
    vehicle: str
    stamp: float  # the path's header stamp, seconds
    measured: list[tuple[int, int]]
    replanned: PlanResult

    @property
    def matches(self) -> bool:
        return self.measured == self.replanned.measured

    def to_json(self) -> dict[str, Any]:
        return {"topic": self.topic, "stamp": self.stamp, "measured": [list(c) for c in self.measured],
                "replanned_measured": [list(c) for c in self.replanned.measured], "same": self.matches}


@dataclass(frozen=True)
class FlownAccuracy:
    """Over the searched cells: anticipated ``max_x P(x | Z, Y)`` against actual ``max_x P(x | Z, e)``
    with the recorded ground truth (docs/evaluation.md definitions), as log sums and per-cell means."""

    searched_cells: int
    anticipated_log: float
    actual_log: float

    def to_json(self) -> dict[str, Any]:
        n = max(self.searched_cells, 1)
        return {"searched_cells": self.searched_cells, "anticipated_log": self.anticipated_log,
                "actual_log": self.actual_log, "error": abs(self.anticipated_log - self.actual_log),
                "mean_anticipated_cell_accuracy": float(np.exp(self.anticipated_log / n)),
                "mean_actual_cell_accuracy": float(np.exp(self.actual_log / n))}


def flown_accuracy(scenario: Scenario, state: BeliefState, truth: np.ndarray) -> FlownAccuracy:
    """Anticipated and actual accuracy of the final belief over its searched cells."""
    searched = np.asarray(state.evidence.search_visits) > 0
    post, _ = state.evidence.object_posteriors(scenario)
    actual = post[np.arange(scenario.n_cells), truth].max(axis=-1)
    anticipated = state.objects().max(axis=-1)
    floor = 1e-12  # as the Monte Carlo study (docs/evaluation.md)
    return FlownAccuracy(int(searched.sum()), float(np.log(np.maximum(anticipated[searched], floor)).sum()),
                         float(np.log(np.maximum(actual[searched], floor)).sum()))


@dataclass
class ReplayResult:
    scenario: Scenario
    state: BeliefState
    search_plan: PlanResult
    recorded_paths: list[RecordedPath] = field(default_factory=list)
    tracks: dict[str, list[tuple[int, int]]] = field(default_factory=dict)  # each vehicle's reported cells
    truth: np.ndarray | None = None  # ground_truth/environment, per cell
    accuracy: FlownAccuracy | None = None  # with a ground truth

    def to_json(self) -> dict[str, Any]:
        s = self.scenario
        return {
            "environment": self.state.environment().reshape(s.rows, s.cols, s.n_env).tolist(),
            "objects": self.state.objects().reshape(s.rows, s.cols, s.max_count + 1).tolist(),
            "applied": self.state.counters.applied,
            "dropped": self.state.counters.dropped,
            "search_plan": self.search_plan.to_json(),
            "recorded_paths": [p.to_json() for p in self.recorded_paths],
            "flown": {vehicle: [list(c) for c in cells] for vehicle, cells in self.tracks.items()},
            "ground_truth": None if self.accuracy is None else self.accuracy.to_json(),
        }


def _suffix(topic: str, suffixes: dict[str, str]) -> str | None:
    return next((kind for suffix, kind in suffixes.items() if topic.rstrip("/").endswith(suffix)), None)


@dataclass
class _Moment:
    """What a planner had when it published a recorded path: the vehicle's track and the evidence."""

    topic: str
    vehicle: str
    stamp: float
    measured: list[tuple[int, int]]
    track: list[tuple[int, int]]
    evidence: list[CellEvidence]  # what the planner may have taken in, the latest first


def _evidence_of(msg: Any, scenario: Scenario) -> CellEvidence:
    shape = [int(d.size) for d in msg.layout.dim]
    data = np.asarray(msg.data, dtype=np.float64)[msg.layout.data_offset:]
    if int(np.prod(shape)) != data.size:
        raise ValueError(f"layout {shape} does not fit {data.size} values")
    return evidence_from_statistics(data.reshape(shape), scenario)


def _truth_of(msg: Any, scenario: Scenario) -> np.ndarray | None:
    """Each cell's true environment index from ``ground_truth/environment``, None if it does not fit."""
    truth = np.asarray(msg.data, dtype=np.int64)
    if truth.size != scenario.n_cells or truth.min() < 0 or truth.max() >= scenario.n_env:
        return None
    return truth


def _track_to(track: list[tuple[int, int]], start: tuple[int, int] | None) -> list[tuple[int, int]]:
    """The track up to the latest report at a path's first waypoint: where the planner placed the
    vehicle (a pose recorded before the path may have reached the planner only after it planned)."""
    for index in range(len(track) - 1, -1, -1):
        if track[index] == start:
            return track[: index + 1]
    return list(track)


def _read(path: Path, scenario: Scenario, search_vehicle: str):
    """One pass over the bag: the final belief, each recorded path's moment, the tracks, the truth."""
    from rosbags.rosbag2 import Reader

    store = typestore()
    state = BeliefState(scenario)
    moments: list[_Moment] = []
    tracks: dict[str, list[tuple[int, int]]] = {"characterization": [], "search": []}
    recorded_evidence: list[CellEvidence] = []  # the latest EVIDENCE_CANDIDATES, the latest first
    truth = None
    with Reader(path) as reader:
        kinds = {c.id: _suffix(c.topic, DETECTION_SUFFIXES) for c in reader.connections}
        if not any(kinds.values()):
            topics = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
            raise BagError(f"bag {path}: no detection topics (ending in detections/search or "
                           f"detections/environment); it has: {topics}")
        for connection, _stamp, raw in reader.messages():
            topic = connection.topic.rstrip("/")
            kind, vehicle = kinds[connection.id], _suffix(topic, PATH_SUFFIXES)
            posed = _suffix(topic, POSE_SUFFIXES)
            wanted = (kind, vehicle, posed, topic.endswith("belief/evidence"),
                      topic.endswith("ground_truth/environment"))
            if not any(wanted):
                continue
            msg = store.deserialize_cdr(raw, connection.msgtype)
            if kind is not None:
                try:
                    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                    state.receive(kind, stamp, msg.header.frame_id, msg.point.x, msg.point.y, msg.point.z)
                except DetectionError:
                    pass  # counted as dropped (a resent one as a duplicate), like the live belief server
            elif posed is not None:
                tracks[posed].append(scenario.cell_of(msg.pose.position.x, msg.pose.position.y))
            elif vehicle is not None:
                measured = _measured(scenario, search_vehicle if vehicle == "search" else vehicle, msg.poses)
                evidence = list(recorded_evidence) or [state.evidence.copy()]
                start = scenario.cell_of(msg.poses[0].pose.position.x, msg.poses[0].pose.position.y) if msg.poses \
                    else None
                moments.append(_Moment(connection.topic, search_vehicle if vehicle == "search" else vehicle,
                                       msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, measured,
                                       _track_to(tracks[vehicle], start), evidence))
            elif wanted[3]:
                try:
                    recorded_evidence = [_evidence_of(msg, scenario), *recorded_evidence][:EVIDENCE_CANDIDATES]
                except ValueError:
                    pass  # a planner would have ignored it too (evidence_ignored)
            else:
                truth = _truth_of(msg, scenario)
    return state, moments, tracks, truth


def replay_bag(path: str | Path, scenario: Scenario | None = None, method: str = "proposed",
               progress: Callable[[int, int], None] | None = None) -> ReplayResult:
    """Rebuild the belief from a bag's detections (in bag order) and re-plan every recorded path.

    Every detection on a topic ending in ``detections/search`` or ``detections/environment`` is
    applied with the belief server's validation, starting from the scenario's prior. Each recorded
    path is planned again as the planner made it (docs/bags.md "Offline replay"): from the vehicle's state
    then (its reported poses so far: the moves made, where it is, its past visits) on the evidence
    then (the last ``belief/evidence`` recorded before the path, or without one the detections so
    far). ``progress(done, total)`` is called after each re-plan. Raises :class:`BagError` for an
    unreadable bag or one without detection topics.
    """
    path = Path(path)
    scenario = scenario or scenario_of(path)
    if scenario is None:
        raise BagError(f"bag {path}: no scenario recorded in it; give one with --scenario")
    mode = custom_data(path).get(MODE_KEY, "separate")
    search_vehicle = "combined" if mode == "combined" else "search"
    try:
        state, moments, tracks, truth = _read(path, scenario, search_vehicle)
    except BagError:
        raise
    except Exception as exc:  # rosbags raises many kinds for truncated or corrupt files
        raise BagError(f"bag {path}: cannot be read ({type(exc).__name__}: {exc})") from None
    planner = Planner(scenario)
    recorded = []
    for done, moment in enumerate(moments, 1):
        recorded.append(RecordedPath(moment.topic, moment.vehicle, moment.stamp, moment.measured,
                                     _replan(planner, moment, method)))
        if progress:
            progress(done, len(moments))
    search_plan = planner.plan(search_vehicle, method, env_belief=state.environment())
    flown = {vehicle: cells for vehicle, cells in tracks.items() if cells}
    accuracy = None if truth is None else flown_accuracy(scenario, state, truth)
    return ReplayResult(scenario, state, search_plan, recorded, flown, truth, accuracy)


# belief/evidence messages recorded just before a path that the planner may have planned on: one
# arriving while it planned reaches the recorder before the path, not the plan (docs/bags.md "Offline replay")
EVIDENCE_CANDIDATES = 3


def _replan(planner: Planner, moment: _Moment, method: str) -> PlanResult:
    """The plan a planner in flight makes at ``moment`` (nodes/planners.py ``plan_and_publish``): on
    the latest evidence recorded before the path, or, if that plan is not the recorded one, on the
    first of the two before it that gives it (the latest's plan if none does)."""
    lanes = planner.lanes(moment.vehicle)
    plans = []
    for evidence in moment.evidence:
        visits = past_visits(evidence, moment.vehicle, lanes)
        state = mission_start(lanes, visits) if not moment.track else state_from_track(lanes, moment.track, visits)
        plans.append(planner.plan(moment.vehicle, method, state=state, evidence=evidence))
        if plans[-1].measured == moment.measured:
            return plans[-1]
    return plans[0]


def _measured(scenario: Scenario, vehicle: str, poses) -> list[tuple[int, int]]:
    """What a recorded path measures: its poses decoded into passes (docs/planning.md "Which poses
    measure"); a path no reading of which follows the lanes, at its grid cells after the start."""
    points = [(p.pose.position.x, p.pose.position.y) for p in poses]
    mission = scenario.missions.get(vehicle)
    measured = measured_along(scenario.geometry, [scenario.cell_of(x, y) for x, y in points],
                              None if mission is None else mission.end)
    return scenario.measured_cells(points) if measured is None else measured


def detection_messages(path: str | Path) -> list[tuple[str, int, bytes]]:
    """(topic, recorded time in ns, CDR bytes) of every detection in a bag, in bag order."""
    from rosbags.rosbag2 import Reader

    out = []
    try:
        with Reader(Path(path)) as reader:
            for connection, stamp, raw in reader.messages():
                if _suffix(connection.topic, DETECTION_SUFFIXES):
                    out.append((connection.topic, stamp, bytes(raw)))
    except Exception as exc:
        raise BagError(f"bag {path}: cannot be read ({type(exc).__name__}: {exc})") from None
    if not out:
        raise BagError(f"bag {path}: no detections to play")
    return out


def belief_equal(a: BeliefState, b: BeliefState) -> bool:
    """Bit-for-bit equality of two beliefs' evidence."""
    return (np.array_equal(a.evidence.log_lik_z, b.evidence.log_lik_z)
            and np.array_equal(a.evidence.log_lik_y, b.evidence.log_lik_y))
