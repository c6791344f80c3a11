"""Algorithm core: imports neither rclpy nor any message package (a test proves it)."""
