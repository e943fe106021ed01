"""Files in and out of the package beyond the scenario file: rosbag2 bags (docs/bags.md)."""
