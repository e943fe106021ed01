"""The ROS 2 nodes: thin shells that translate messages (``msg_adapters``) and call the core."""
