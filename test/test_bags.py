"""Mission bags: a bag recorded from the end-to-end mission replays offline bit for bit, a bag
written with rosbags' own Writer is read, both storage formats, clear errors for bad bags, live
replay into a running graph, the record command."""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from test.optional import need

need("rclpy")
need("rosbags")

from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosbags.rosbag2 import Reader, StoragePlugin, Writer  # noqa: E402

from msg_adapters.detections import detection_msg  # noqa: E402
from search_planner.io.bags import BagError, belief_equal, replay_bag, typestore  # noqa: E402
from search_planner.model.belief import BeliefState  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.bag_tools import sleep_until  # noqa: E402
from search_planner.nodes.belief_server import BeliefServer  # noqa: E402
from test.processes import popen  # noqa: E402
from test.ros_helpers import Probe, wait_for  # noqa: E402

BIN = Path(sys.executable).parent
SMALL = load_scenario("small")


def cli(*argv, check=True):
    run = subprocess.run([sys.executable, "-m", "search_planner", *argv], capture_output=True, text=True, timeout=120)
    if check:
        assert run.returncode == 0, run.stderr
    return run


def last_message(bag: Path, suffix: str):
    store = typestore()
    last = None
    with Reader(bag) as reader:
        for connection, _stamp, raw in reader.messages():
            if connection.topic.endswith(suffix):
                last = store.deserialize_cdr(raw, connection.msgtype)
    return last


@pytest.fixture(scope="module", params=["mcap", "sqlite3"])
def mission_bag(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(f"mission_{request.param}")
    bag = folder / "bag"
    run = subprocess.run([str(BIN / "bringup"), "--ros-args", "-p", "scenario:=small", "-p", f"record:={bag}",
                          "-p", f"storage:={request.param}", "-p", f"figure:={folder / 'm.png'}",
                          "-p", "replan:=never"],  # replay re-plans open loop: an open-loop mission
                         capture_output=True, text=True, timeout=180)
    assert run.returncode == 0, run.stdout + run.stderr
    return bag, request.param


def test_recorded_mission_replays_bit_for_bit(mission_bag):
    bag, storage = mission_bag
    assert any(p.suffix == (".mcap" if storage == "mcap" else ".db3") for p in bag.iterdir())
    with Reader(bag) as reader:  # standard type names, definitions and offered QoS for ros2 bag
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types["/detections/search"] == "geometry_msgs/msg/PointStamped"
        assert types["/search/path"] == "nav_msgs/msg/Path"
        assert all(c.digest for c in reader.connections)
    result = replay_bag(bag)  # the scenario comes from the bag
    live = last_message(bag, "belief/objects")
    live_objects = np.asarray(live.data).reshape(SMALL.rows, SMALL.cols, -1)
    replayed = result.state.objects().reshape(SMALL.rows, SMALL.cols, -1)
    assert np.array_equal(replayed, live_objects)  # bit for bit
    live_env = np.asarray(last_message(bag, "belief/environment").data).reshape(SMALL.n_cells, -1)
    assert np.array_equal(result.state.environment(), live_env)
    assert [p.topic for p in result.recorded_paths] == ["/characterization/path", "/search/path"]
    assert all(p.matches for p in result.recorded_paths)  # identical plans
    out = json.loads(cli("replay", str(bag), "--json").stdout)
    assert set(out) == {"environment", "objects", "applied", "dropped", "search_plan", "recorded_paths", "flown",
                        "ground_truth"}
    assert np.array_equal(np.array(out["objects"]), live_objects)
    assert out["applied"] == sum(len(p.measured) for p in result.recorded_paths) and out["dropped"] == 0


def write_foreign_bag(path: Path, storage: str, detections) -> None:
    """A bag written with rosbags' own Writer and message classes, on a namespaced topic."""
    store = typestore()
    point, header = store.types["geometry_msgs/msg/PointStamped"], store.types["std_msgs/msg/Header"]
    time_, xyz = store.types["builtin_interfaces/msg/Time"], store.types["geometry_msgs/msg/Point"]
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conns = {k: writer.add_connection(f"/auv1/detections/{k}", "geometry_msgs/msg/PointStamped", typestore=store)
                 for k in ("search", "environment")}
        other = writer.add_connection("/auv1/chatter", "std_msgs/msg/String", typestore=store)
        hello = store.types["std_msgs/msg/String"](data="hi")
        writer.write(other, 1, store.serialize_cdr(hello, "std_msgs/msg/String"))
        for i, (kind, frame, x, y, z) in enumerate(detections):
            msg = point(header=header(stamp=time_(sec=i, nanosec=0), frame_id=frame), point=xyz(x=x, y=y, z=z))
            writer.write(conns[kind], 10 + i, store.serialize_cdr(msg, "geometry_msgs/msg/PointStamped"))


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_bag_written_with_rosbags_writer_is_read(tmp_path, storage):
    detections = [("search", "map", 2.5, 2.5, 1.0), ("environment", "map", 2.5, 2.5, 0.0),
                  ("search", "map", 12.5, 7.5, 0.0), ("search", "odom", 2.5, 2.5, 1.0),  # another frame: dropped
                  ("environment", "map", 17.5, 12.5, 1.0), ("search", "map", -2.5, 2.5, 1.0)]  # lane cell: dropped
    bag = tmp_path / "foreign"
    write_foreign_bag(bag, storage, detections)
    result = replay_bag(bag, SMALL)
    core = BeliefState(SMALL)
    for kind, r, c, v in [("search", 0, 0, 1), ("environment", 0, 0, 0), ("search", 1, 2, 0),
                          ("environment", 2, 3, 1)]:
        core.apply(kind, r * SMALL.cols + c, v)
    assert belief_equal(result.state, core)
    assert (result.state.counters.applied, result.state.counters.dropped) == (4, 2)
    out = json.loads(cli("replay", str(bag), "--scenario", "small", "--json").stdout)
    assert out["applied"] == 4 and out["dropped"] == 2


@pytest.mark.parametrize("key", ["search_planner.scenario", "search_planner.model.scenario"])
def test_the_scenario_is_found_under_its_documented_metadata_key(tmp_path, key):
    """docs/bags.md: the scenario's text is in the bag's custom_data under ``search_planner.scenario``
    (what ``record`` writes, checked in the metadata file itself); bags written by releases that
    used ``search_planner.model.scenario`` are still read."""
    from search_planner.io.bags import open_writer
    from search_planner.model.scenario import scenario_text

    ours = tmp_path / "ours"
    with open_writer(ours, "mcap", scenario_text("small")):
        pass
    assert "search_planner.scenario:" in (ours / "metadata.yaml").read_text()
    bag = tmp_path / "foreign"
    with Writer(bag, version=9) as writer:
        writer.set_custom_data(key, scenario_text("small"))
        store = typestore()
        conn = writer.add_connection("/detections/search", "geometry_msgs/msg/PointStamped", typestore=store)
        stamp = store.types["builtin_interfaces/msg/Time"](sec=1, nanosec=0)
        msg = store.types["geometry_msgs/msg/PointStamped"](
            header=store.types["std_msgs/msg/Header"](stamp=stamp, frame_id="map"),
            point=store.types["geometry_msgs/msg/Point"](x=2.5, y=2.5, z=1.0))
        writer.write(conn, 1, store.serialize_cdr(msg, "geometry_msgs/msg/PointStamped"))
    out = json.loads(cli("replay", str(bag), "--json").stdout)  # no --scenario: the recorded one
    assert out["applied"] == 1 and len(out["environment"]) == SMALL.rows


def test_bad_bags_give_clear_errors(tmp_path):
    bag = tmp_path / "foreign"
    write_foreign_bag(bag, "mcap", [("search", "map", 2.5, 2.5, 1.0)] * 50)
    mcap = next(bag.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])  # truncated
    run = cli("replay", str(bag), "--scenario", "small", "--json", check=False)
    assert run.returncode == 2 and "cannot be read" in run.stderr and "Traceback" not in run.stderr
    assert run.stdout == ""
    sqlite_bag = tmp_path / "sq"
    write_foreign_bag(sqlite_bag, "sqlite3", [("search", "map", 2.5, 2.5, 1.0)] * 5)
    db = next(sqlite_bag.glob("*.db3"))
    db.write_bytes(b"this is not an sqlite database" * 10)  # corrupt
    run = cli("replay", str(sqlite_bag), "--scenario", "small", check=False)
    assert run.returncode == 2 and "cannot be read" in run.stderr and "Traceback" not in run.stderr
    for extra in (["--scenario", "small"], []):  # with or without a scenario: the bag itself is missing
        run = cli("replay", str(tmp_path / "missing"), *extra, check=False)
        assert run.returncode == 2 and "missing: does not exist" in run.stderr
    run = cli("replay", str(bag), check=False)  # no scenario recorded, none given
    assert run.returncode == 2 and "--scenario" in run.stderr


def test_bag_without_detection_topics(tmp_path):
    store = typestore()
    bag = tmp_path / "chatter"
    with Writer(bag, version=9) as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        writer.write(conn, 1, store.serialize_cdr(store.types["std_msgs/msg/String"](data="x"), "std_msgs/msg/String"))
    with pytest.raises(BagError, match="no detection topics.*/chatter"):
        replay_bag(bag, SMALL)
    run = cli("replay", str(bag), "--scenario", "small", check=False)
    assert run.returncode == 2 and "no detection topics" in run.stderr


def test_live_replay_into_a_running_belief_server(ros, mission_bag):
    bag, _ = mission_bag
    server = ros.add(BeliefServer(context=ros.context, parameter_overrides=[Parameter("scenario", value="small")]))
    offline = replay_bag(bag)
    run = popen([sys.executable, "-m", "search_planner", "play", str(bag), "--rate", "4"],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = run.communicate(timeout=60)
    assert run.returncode == 0, err
    wait_for(lambda: server.state.counters.applied == offline.state.counters.applied, what="the played detections")
    assert belief_equal(server.state, offline.state)
    assert "published" in out


def test_record_command(ros, tmp_path):
    bag = tmp_path / "recorded"
    recorder = popen([sys.executable, "-m", "search_planner", "record", str(bag), "--scenario", "small",
                      "--duration", "6", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    probe = ros.add(Probe(ros.context))
    probe.publish(PointStamped, "detections/search", detection_msg(SMALL, 0, 0, 1))
    wait_for(lambda: probe.count_subscribers("detections/search") > 0, timeout=15, what="the recorder")
    time.sleep(0.5)
    sent = [(0, 1, 2), (2, 2, 0), (1, 3, 1)]
    for r, c, v in sent:
        probe.publish(PointStamped, "detections/search", detection_msg(SMALL, r, c, v))
    out, err = recorder.communicate(timeout=60)
    assert recorder.returncode == 0, err
    summary = json.loads(out)
    assert summary["messages"]["/detections/search"] >= len(sent)
    result = replay_bag(bag)  # the scenario was stored in the bag
    assert result.state.counters.applied >= len(sent)


def test_play_never_sleeps_a_negative_time_when_a_message_falls_due_between_clock_reads():
    """The CI failure of a submission: ``due`` passed between the loop's check and the sleep's own
    clock read, and ``time.sleep`` got a negative length. A clock that moves past ``due`` between
    reads must end the wait, with every sleep in (0, 5 ms]."""
    reads = iter([0.0, 0.999, 1.001])
    slept: list[float] = []
    sleep_until(1.0, clock=lambda: next(reads), sleep=slept.append)
    assert slept == pytest.approx([0.005, 0.001])
    assert all(0 < s <= 0.005 for s in slept)
