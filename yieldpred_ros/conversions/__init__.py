"""The one place that knows both messages (``yieldpred_msgs`` and Autoware's) and core types, in four parts:

* :mod:`.messages`: core types <-> message objects (rclpy classes for the nodes, or a rosbags
  typestore's for bags; no rclpy import either way);
* :mod:`.markers`: the predictions drawn for RViz / Foxglove (paths and 95 % ellipses);
* :mod:`.cdr_layouts`: the 10 Hz topics read and written in bulk as CDR bytes, with element
  layouts derived from the rosbags typestore;
* :mod:`.autoware`: Autoware's perception and prediction messages (tracked objects in,
  predicted objects out) beside our own; imported as a module (``conversions.autoware``), not
  re-exported.

Everything public is re-exported here: callers write ``conversions.tracked_frame_to_msg``.
"""

from yieldpred_ros.conversions.cdr_layouts import (
    APPROACH_STATE_FIELDS,
    TRACKED_OBJECT_FIELDS,
    approach_states_columns_from_cdr,
    approach_states_from_cdr,
    approach_states_to_cdr,
    header_frame_id_from_cdr,
    header_stamp_from_cdr,
    intentions_from_cdr,
    intentions_to_cdr,
    state_columns,
    tracked_frame_from_cdr,
    trajectories_to_cdr,
    trajectory_counts_from_cdr,
)
from yieldpred_ros.conversions.markers import (
    ELLIPSE_EVERY_S,
    ELLIPSE_LEVEL_CHI2,
    MODE_COLOURS,
    marker_keys,
    marker_specs,
    rclpy_marker_namespace,
    trajectory_markers_to_cdr,
    trajectory_markers_to_msg,
    trajectory_markers_update_cdr,
)
from yieldpred_ros.conversions.messages import (
    MessageTypes,
    approach_states_from_msg,
    approach_states_to_msg,
    header_to_msg,
    intentions_from_msg,
    intentions_to_msg,
    map_from_msg,
    map_to_msg,
    rclpy_namespace,
    red_light_warnings_to_msg,
    spat_from_msg,
    spat_to_msg,
    time_from_msg,
    time_to_msg,
    tracked_frame_from_msg,
    tracked_frame_to_msg,
    trajectories_from_msg,
    trajectories_to_msg,
    typestore_namespace,
)

__all__ = [
    "APPROACH_STATE_FIELDS",
    "ELLIPSE_EVERY_S",
    "ELLIPSE_LEVEL_CHI2",
    "MODE_COLOURS",
    "TRACKED_OBJECT_FIELDS",
    "MessageTypes",
    "approach_states_columns_from_cdr",
    "approach_states_from_cdr",
    "approach_states_from_msg",
    "approach_states_to_cdr",
    "approach_states_to_msg",
    "header_frame_id_from_cdr",
    "header_stamp_from_cdr",
    "header_to_msg",
    "intentions_from_cdr",
    "intentions_from_msg",
    "intentions_to_cdr",
    "intentions_to_msg",
    "map_from_msg",
    "map_to_msg",
    "marker_keys",
    "marker_specs",
    "rclpy_marker_namespace",
    "rclpy_namespace",
    "red_light_warnings_to_msg",
    "spat_from_msg",
    "spat_to_msg",
    "state_columns",
    "time_from_msg",
    "time_to_msg",
    "tracked_frame_from_cdr",
    "tracked_frame_from_msg",
    "tracked_frame_to_msg",
    "trajectories_from_msg",
    "trajectories_to_cdr",
    "trajectories_to_msg",
    "trajectory_counts_from_cdr",
    "trajectory_markers_to_cdr",
    "trajectory_markers_to_msg",
    "trajectory_markers_update_cdr",
    "typestore_namespace",
]
