"""Test-run isolation for ROS 2: every run gets its own ROS_DOMAIN_ID (1..101) and discovery stays
on localhost, so parallel runs never see each other. Set before anything imports rclpy."""

import os
import random
from pathlib import Path

os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 101)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE",
                      str(Path(__file__).resolve().parents[1] / "config" / "fastdds_fast_discovery.xml"))

import pytest  # noqa: E402


@pytest.fixture
def ros():
    """The nodes of one test on a fresh rclpy context and a background executor."""
    from test.ros_helpers import RosHarness

    harness = RosHarness()
    yield harness
    harness.close()
