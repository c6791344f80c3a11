# Every associated vehicle at one instant. unassociated_ids lists tracked objects on no approach.
std_msgs/Header header
ApproachState[] states
uint32[] unassociated_ids
