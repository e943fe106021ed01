"""Test-run isolation for ROS 2: every run gets its own ROS_DOMAIN_ID (1..101) and discovery stays
on localhost, so parallel runs never see each other. Set before anything imports rclpy. The run's
caches (validated scenarios, matplotlib's fonts) go to a folder of its own, never the user's."""

import atexit
import os
import random
import shutil
import tempfile
from pathlib import Path

os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 101)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE",
                      str(Path(__file__).resolve().parents[1] / "config" / "fastdds_fast_discovery.xml"))

_CACHE = tempfile.mkdtemp(prefix="search_planner_test_cache_")
atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)
os.environ["XDG_CACHE_HOME"] = _CACHE

import pytest  # noqa: E402


@pytest.fixture
def ros():
    """The nodes of one test on a fresh rclpy context and a background executor."""
    from test.ros_helpers import RosHarness

    harness = RosHarness()
    yield harness
    harness.close()


@pytest.fixture(autouse=True)
def _no_process_outlives_its_test():
    """Whatever a test started (test.processes) is stopped and waited for when it ends, failed or
    not; one it left running is an error of that test."""
    yield
    from test.processes import stop_leftovers

    leftovers = stop_leftovers()
    assert not leftovers, f"the test left these processes running (now stopped): {leftovers}"
