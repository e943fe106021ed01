"""Conversions between the core's numpy beliefs and plans and ROS 2 messages.

The only place that knows message layouts; every function is pure (no node, no spinning) and
round-trip tested. Sub-modules: ``arrays`` (Float64MultiArray), ``grids`` (OccupancyGrid),
``paths`` (nav_msgs/Path), ``detections`` (PointStamped), ``diagnostics`` (DiagnosticArray).
"""
