# One vehicle as roadside perception tracks it, in the intersection's map frame.

uint8 CLASS_UNKNOWN=0
uint8 CLASS_MOTORCYCLE=1
uint8 CLASS_CAR=2
uint8 CLASS_TRUCK=3

uint32 id                      # track id, stable while the object is tracked
uint8 object_class             # one of CLASS_*
geometry_msgs/Point position   # geometric centre of the vehicle, map frame [m]
float64 heading                # direction of travel, map frame, counter-clockwise from +x [rad]
float64 speed                  # [m/s], >= 0
float64 acceleration           # longitudinal [m/s^2]
float32 length                 # [m]
float32 width                  # [m]
uint8 lane_hint                # lane number if the tracker knows it (1 = leftmost), 0 = unknown
