"""Conversions between the core's numpy beliefs/plans and ROS 2 messages (the only place that
knows message layouts). Filled in with the ROS 2 node work."""
