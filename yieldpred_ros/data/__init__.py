"""Data adapters: NGSIM files, the SUMO corridor, rosbag2 MCAP I/O. No rclpy here."""
