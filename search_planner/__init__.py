"""search_planner: environment-aware search and characterization planning for AUVs.

The core (this package) is pure Python/numpy and imports no ROS; the nodes are thin shells.
"""

__version__ = "0.1.0"
