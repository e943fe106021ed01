"""Optional test dependencies: skipped where absent, except under ``make test`` (and so CI), which
sets SEARCH_PLANNER_REQUIRE_ROS=1 so that a missing ROS 2 or rosbags fails instead of hiding."""

import importlib
import os

import pytest


def need(module: str):
    if os.environ.get("SEARCH_PLANNER_REQUIRE_ROS") == "1":
        return importlib.import_module(module)
    return pytest.importorskip(module)
