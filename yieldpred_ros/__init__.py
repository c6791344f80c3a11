"""yieldpred_ros: roadside stop/go-on-yellow and trajectory prediction.

Layout: ``core`` is the algorithm (no ROS imports), ``data`` the adapters for NGSIM files,
SUMO and bags (no rclpy), ``ros`` the thin nodes and the one conversions module.
"""

__version__ = "0.1.0"
