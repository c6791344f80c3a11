# Parameters of the yieldpred nodes (ROS 2 parameter file). Every node reads its own section;
# `/**` applies to the node under any namespace.
/**:
  ros__parameters:
    frame_id: map
