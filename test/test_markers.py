"""The planners' markers (docs/ros.md "Markers"): their geometry is the path's, worked out by hand
on the small grid, and a planner process publishes them with every path."""

import dataclasses
import json
import math
from pathlib import Path

import pytest
import yaml

from test.optional import need

need("rclpy")

from nav_msgs.msg import Path as PathMsg  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from msg_adapters.markers import CELLS, PASSES, PATH, pass_segments, path_markers  # noqa: E402
from msg_adapters.paths import waypoints_to_path  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from test.processes import BIN, start, stop  # noqa: E402
from test.ros_helpers import Probe, wait_for  # noqa: E402

SMALL = load_scenario("small")  # 3 x 4, resolution 5, origin (0, 0), frame map

# west outside cell of row 0, east along row 0, U-turn up the east outside column, west along row 1
# to (1, 1), then back east to (1, 2): cell (1, 2) is measured twice
CELLS_FLOWN = [(0, -1), (0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 4), (1, 3), (1, 2), (1, 1), (1, 2)]


def xy(points):
    return [(p.x, p.y, p.z) for p in points]


def test_markers_are_the_path_its_passes_and_its_cells():
    path = waypoints_to_path([(*SMALL.cell_centre(r, c), 0.0) for r, c in CELLS_FLOWN], "map")
    line, passes, cubes = path_markers(path, SMALL, "search").markers
    assert (line.id, line.type, passes.id, passes.type, cubes.id, cubes.type) == (
        PATH, Marker.LINE_STRIP, PASSES, Marker.LINE_LIST, CELLS, Marker.CUBE_LIST)
    assert {m.ns for m in (line, passes, cubes)} == {"search"}
    assert all(m.header.frame_id == "map" for m in (line, passes, cubes))
    # the strip: the cell centres (c + 0.5) * 5, (r + 0.5) * 5 of every pose, in order
    assert xy(line.points) == [((c + 0.5) * 5, (r + 0.5) * 5, 0.0) for r, c in CELLS_FLOWN]
    # three passes: poses 0..5 along row 0, 6..9 along row 1 (west), 9..10 (east again)
    assert pass_segments(CELLS_FLOWN) == [(0, 5), (6, 9), (9, 10)]
    assert xy(passes.points) == [(-2.5, 2.5, 0.0), (22.5, 2.5, 0.0), (22.5, 7.5, 0.0), (7.5, 7.5, 0.0),
                                 (7.5, 7.5, 0.0), (12.5, 7.5, 0.0)]
    # every measured grid cell once: row 0 all four, then (1, 3), (1, 2), (1, 1); grid frame = map here
    assert xy(cubes.points) == [(2.5, 2.5, 0.0), (7.5, 2.5, 0.0), (12.5, 2.5, 0.0), (17.5, 2.5, 0.0),
                                (17.5, 7.5, 0.0), (12.5, 7.5, 0.0), (7.5, 7.5, 0.0)]
    assert (cubes.scale.x, cubes.scale.y) == (5.0, 5.0)


def test_cubes_sit_on_the_cells_of_a_rotated_grid():
    rotated = dataclasses.replace(SMALL, rotation=30.0)
    cells = [(2, -1), (2, 0), (2, 1)]
    path = waypoints_to_path([(*rotated.cell_centre(r, c), 0.0) for r, c in cells], "map")
    cubes = path_markers(path, rotated, "characterization").markers[CELLS]
    t = math.radians(30.0)
    assert cubes.pose.orientation.z == pytest.approx(math.sin(t / 2)) and cubes.pose.orientation.w == pytest.approx(
        math.cos(t / 2))
    for point, (r, c) in zip(cubes.points, cells[1:], strict=True):  # cube frame -> map: rotate by 30 degrees
        x = math.cos(t) * point.x - math.sin(t) * point.y
        y = math.sin(t) * point.x + math.cos(t) * point.y
        assert (x, y) == pytest.approx(rotated.cell_centre(r, c))


def test_a_path_in_another_frame_is_refused():
    path = waypoints_to_path([(2.5, 2.5, 0.0), (7.5, 2.5, 0.0)], "odom")
    with pytest.raises(ValueError, match="odom"):
        path_markers(path, SMALL, "search")


def test_planner_process_publishes_markers_with_every_path(ros):
    process = start(BIN / "search_planner", "scenario:=small")
    try:
        probe = ros.add(Probe(ros.context))
        paths = probe.listen(PathMsg, "search/path")
        markers = probe.listen(MarkerArray, "search/markers")
        for _ in range(2):  # a re-plan replaces the markers with the new path's
            assert probe.call(Trigger, "search/plan", timeout=20).success
        wait_for(lambda: len(paths) == 2 and len(markers) == 2, what="two paths and their markers")
        for path, array in zip(paths, markers, strict=True):
            line = array.markers[PATH]
            assert line.header.frame_id == path.header.frame_id == SMALL.frame_id
            assert xy(line.points) == [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in path.poses]
    finally:
        assert stop([process]) == [0]


DISPLAY_TYPES = {"rviz_default_plugins/Map": "nav_msgs/msg/OccupancyGrid", "rviz_default_plugins/Path":
                 "nav_msgs/msg/Path", "rviz_default_plugins/MarkerArray": "visualization_msgs/msg/MarkerArray"}


def published_topics(ros) -> dict[str, str]:
    """Topic -> message type of everything the four nodes publish (in-process, root namespace)."""
    from rclpy.parameter import Parameter

    from search_planner.nodes.belief_server import BeliefServer
    from search_planner.nodes.planners import CharacterizationPlanner, SearchPlanner
    from search_planner.nodes.simulated_sensor import SimulatedSensor

    topics = {}
    for make in (BeliefServer, CharacterizationPlanner, SearchPlanner, SimulatedSensor):
        node = ros.add(make(context=ros.context, parameter_overrides=[Parameter("scenario", value="small")]))
        for pub in node.publishers:
            topics[pub.topic_name] = f"{pub.msg_type.__module__.split('.')[0]}/msg/{pub.msg_type.__name__}"
    return topics


def test_rviz_and_foxglove_configs_show_what_the_nodes_publish(ros):
    root = Path(__file__).resolve().parents[1] / "config"
    rviz = yaml.safe_load((root / "search_planner.rviz").read_text())
    displays = {d["Topic"]["Value"]: d["Class"] for d in rviz["Visualization Manager"]["Displays"] if "Topic" in d}
    foxglove = json.loads((root / "search_planner.foxglove.json").read_text())["configById"]["3D!mission"]["topics"]
    published = published_topics(ros)
    assert {"/search/markers", "/characterization/markers", "/search/path", "/belief/object_certainty"} <= set(
        displays)
    for topic, display in displays.items():
        assert published.get(topic) == DISPLAY_TYPES[display], topic
    assert set(foxglove) == set(displays)
