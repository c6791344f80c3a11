# All objects tracked at one instant. header.frame_id names the map frame.
std_msgs/Header header
TrackedObject[] objects
