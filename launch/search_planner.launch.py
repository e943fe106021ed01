"""Launch the four nodes (for installs that have launch_ros; this machine's ROS wheels do not).

    ros2 launch search_planner search_planner.launch.py scenario:=paper mode:=separate
    ros2 launch search_planner search_planner.launch.py params_file:=/path/to/params.yaml
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NODES = ("belief_server", "characterization_planner", "search_planner", "simulated_sensor")


def generate_launch_description() -> LaunchDescription:
    default_params = os.path.join(get_package_share_directory("search_planner"), "config", "paper.yaml")
    arguments = [
        DeclareLaunchArgument("params_file", default_value=default_params, description="ROS parameters file"),
        DeclareLaunchArgument("scenario", default_value="paper", description="scenario file or packaged name"),
        DeclareLaunchArgument("mode", default_value="separate", description="separate or combined"),
        DeclareLaunchArgument("namespace", default_value="", description="namespace of every node and topic"),
    ]
    overrides = {"scenario": LaunchConfiguration("scenario")}
    with_mode = {**overrides, "mode": LaunchConfiguration("mode")}
    nodes = [
        Node(package="search_planner", executable=name, name=name, namespace=LaunchConfiguration("namespace"),
             parameters=[LaunchConfiguration("params_file"),
                         with_mode if name in ("search_planner", "simulated_sensor") else overrides],
             output="screen")
        for name in NODES
    ]
    return LaunchDescription([*arguments, *nodes])
