"""ROS 2 layer: thin nodes over the core, and the one module that converts messages."""
