"""belief_server never overwrites a belief it could not read: it refuses to start (exit 2, the
reason and the path, the file untouched) unless told to start over with reset_state, which keeps
the old file as a backup; one server per state file."""

from __future__ import annotations

import copy
import subprocess

import pytest
import yaml

from test.optional import need

need("rclpy")

from search_planner.io.belief_file import read_state  # noqa: E402
from search_planner.model.belief import BeliefState  # noqa: E402
from search_planner.model.fingerprint import model_fingerprint  # noqa: E402
from search_planner.model.scenario import load_scenario, parse_scenario, scenario_text  # noqa: E402
from search_planner.nodes.common import wait_until  # noqa: E402
from test.processes import BIN, start, stop  # noqa: E402
from test.ros_helpers import unique_namespace  # noqa: E402
from test.test_reliability_state import unlockable_state_file, write_earlier_release_file  # noqa: E402

SMALL = load_scenario("small")


def other_scenario():
    doc = copy.deepcopy(yaml.safe_load(scenario_text("small")))
    doc["objects"]["prior"] = [0.5, 0.5]  # same grid and shapes, another model
    return parse_scenario(doc)


def run_server(*params: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "belief_server"), "--ros-args", "-p", "scenario:=small",
                           *[a for p in params for a in ("-p", p)]], capture_output=True, text=True, timeout=60)


def one_line_error(done: subprocess.CompletedProcess) -> str:
    """The refusal: exit 2, one line on stderr, no traceback."""
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: state file ") and "Traceback" not in done.stderr, lines
    return lines[0]


REASONS = {"truncated": "unreadable or truncated", "garbage": "unreadable or truncated",
           "other scenario": "another scenario model",
           "earlier release": "format version 1 (the unversioned file of an earlier release)"}


@pytest.mark.parametrize("case", list(REASONS))
def test_unusable_state_file_stops_the_node_and_stays_untouched(tmp_path, case):
    path = tmp_path / "belief.npz"
    if case == "other scenario":
        BeliefState(other_scenario()).save(path)
    elif case == "earlier release":
        write_earlier_release_file(path)
    else:
        BeliefState(SMALL).save(path)
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2] if case == "truncated" else b"\x00garbage" * 50)
    before = path.read_bytes()
    line = one_line_error(run_server(f"state_file:={path}"))
    assert str(path) in line and REASONS[case] in line and "reset_state:=true" in line
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["belief.npz", "belief.npz.lock"]


@pytest.mark.parametrize("where", ["parent is a file", "procfs"])
def test_a_lock_that_cannot_be_created_stops_the_node(tmp_path, where):
    path = unlockable_state_file(tmp_path, where)
    line = one_line_error(run_server(f"state_file:={path}"))
    assert f"state file {path}: cannot create its lock {path}.lock" in line
    if where == "parent is a file":
        assert (tmp_path / "plain.npz").read_bytes() == b"not a directory"


def test_reset_state_starts_over_and_keeps_the_old_file(tmp_path):
    path = tmp_path / "belief.npz"
    BeliefState(other_scenario()).save(path)
    old = path.read_bytes()
    server = start(BIN / "belief_server", "scenario:=small", f"state_file:={path}", "reset_state:=true",
                   namespace=unique_namespace("startup"))
    try:
        assert wait_until(lambda: path.exists() and path.read_bytes() != old, 30)
    finally:
        assert stop([server]) == [0], server.stdout.read()
    backups = list(tmp_path.glob("belief.npz.*.bak"))
    assert len(backups) == 1 and backups[0].read_bytes() == old
    fresh = read_state(path, model_fingerprint(SMALL))
    assert int(fresh["counter.applied"]) == 0 and not fresh["evidence.log_lik_z"].any()


def test_a_second_server_on_the_same_state_file_refuses(tmp_path):
    path = tmp_path / "belief.npz"
    first = start(BIN / "belief_server", "scenario:=small", f"state_file:={path}",
                  namespace=unique_namespace("startup"))
    try:
        assert wait_until(path.exists, 30)
        second = run_server(f"state_file:={path}")
        assert second.returncode == 2 and "in use by another process" in second.stderr, second.stderr
    finally:
        assert stop([first]) == [0]
    read_state(path, model_fingerprint(SMALL))  # still a good file


def test_a_signal_while_a_node_is_starting_is_a_clean_stop():
    """SIGINT during a node's constructor makes rclpy shut the context down under it; the node's next
    publisher then fails. ``run`` treats that as a stop (code 0), while the same failure with the
    context still up is a real error and propagates."""
    import rclpy

    from search_planner.nodes.common import run

    def interrupted():
        rclpy.shutdown()  # what rclpy's signal handler does on SIGINT
        raise RuntimeError("Failed to create publisher: rcl node's context is invalid")

    def broken():
        raise RuntimeError("a bug in the constructor")

    assert run(interrupted, args=[]) == 0
    with pytest.raises(RuntimeError, match="a bug"):
        run(broken, args=[])
    assert not rclpy.ok()  # run shut its context down either way
