"""Mission bags (rosbag2, MCAP or sqlite3) through the pure-Python ``rosbags`` library: what a
recording holds, and the offline replay that rebuilds the belief without a ROS graph (docs/cli.md
``replay``).

Bags use standard ROS 2 type names and message definitions (rosbags' ROS 2 type store), so
``ros2 bag info`` / ``ros2 bag play`` read them. The recorder stores the scenario's YAML text and
the mission mode in the bag's ``custom_data``, so a bag replays without ``--scenario``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from search_planner.model.belief import ENVIRONMENT, SEARCH, BeliefState, DetectionError
from search_planner.model.scenario import Scenario, ScenarioError, parse_scenario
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
)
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
    topic: str
    vehicle: str
    measured: list[tuple[int, int]]
    replanned: PlanResult

    @property
    def matches(self) -> bool:
        return self.measured == self.replanned.measured


@dataclass
class ReplayResult:
    scenario: Scenario
    state: BeliefState
    search_plan: PlanResult
    recorded_paths: list[RecordedPath] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        s = self.scenario
        return {
            "environment": self.state.environment().reshape(s.rows, s.cols, s.n_env).tolist(),
            "objects": self.state.objects().reshape(s.rows, s.cols, s.max_count + 1).tolist(),
            "applied": self.state.counters.applied,
            "dropped": self.state.counters.dropped,
            "search_plan": self.search_plan.to_json(),
        }


def _suffix(topic: str, suffixes: dict[str, str]) -> str | None:
    return next((kind for suffix, kind in suffixes.items() if topic.rstrip("/").endswith(suffix)), None)


def replay_bag(path: str | Path, scenario: Scenario | None = None, method: str = "proposed") -> ReplayResult:
    """Rebuild the belief from a bag's detections (in bag order) and re-plan.

    Every detection on a topic ending in ``detections/search`` or ``detections/environment`` is
    applied with the belief server's validation, starting from the scenario's prior. At every
    recorded path the path is re-planned on the belief at that point, to compare with what was
    flown. Raises :class:`BagError` for an unreadable bag or one without detection topics.
    """
    from rosbags.rosbag2 import Reader

    path = Path(path)
    scenario = scenario or scenario_of(path)
    if scenario is None:
        raise BagError(f"bag {path}: no scenario recorded in it; give one with --scenario")
    mode = custom_data(path).get(MODE_KEY, "separate")
    search_vehicle = "combined" if mode == "combined" else "search"
    mission_of = {"search": search_vehicle}
    store = typestore()
    state = BeliefState(scenario)
    flown: list[tuple[str, str, list[tuple[int, int]], np.ndarray]] = []  # paths and the belief then
    try:
        with Reader(path) as reader:
            kinds = {c.id: _suffix(c.topic, DETECTION_SUFFIXES) for c in reader.connections}
            if not any(kinds.values()):
                topics = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
                raise BagError(f"bag {path}: no detection topics (ending in detections/search or "
                               f"detections/environment); it has: {topics}")
            for connection, _stamp, raw in reader.messages():
                kind = kinds[connection.id]
                vehicle = _suffix(connection.topic, PATH_SUFFIXES)
                if kind is None and vehicle is None:
                    continue
                msg = store.deserialize_cdr(raw, connection.msgtype)
                if kind is not None:
                    try:
                        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                        state.receive(kind, stamp, msg.header.frame_id, msg.point.x, msg.point.y, msg.point.z)
                    except DetectionError:
                        pass  # counted as dropped (a resent one as a duplicate), like the live belief server
                else:
                    measured = _measured(scenario, mission_of.get(vehicle, vehicle), msg.poses)
                    flown.append((connection.topic, search_vehicle if vehicle == "search" else vehicle, measured,
                                  state.environment()))
    except BagError:
        raise
    except Exception as exc:  # rosbags raises many kinds for truncated or corrupt files
        raise BagError(f"bag {path}: cannot be read ({type(exc).__name__}: {exc})") from None
    planner = Planner(scenario)
    recorded = [RecordedPath(topic, vehicle, measured, planner.plan(vehicle, method, env_belief=belief))
                for topic, vehicle, measured, belief in flown]
    search_plan = planner.plan(search_vehicle, method, env_belief=state.environment())
    return ReplayResult(scenario, state, search_plan, recorded)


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
