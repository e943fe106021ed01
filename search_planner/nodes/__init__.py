"""The ROS 2 nodes: thin shells that translate messages (``msg_adapters``) and call the core.

A stop signal while a node executable is still importing is handled by its entry point
(``search_planner/executables.py``): exit 0, no traceback (docs/reliability.md "Signals at start-up").
"""
