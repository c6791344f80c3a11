# One vehicle on one signalised approach, in the road frame of that approach.

uint32 vehicle_id
uint16 intersection_id
uint8 direction                  # Approach.DIRECTION_*
uint8 movement                   # Approach.MOVEMENT_*
uint8 lane                       # 1 = leftmost lane, 0 = unknown
geometry_msgs/Point position     # geometric centre, map frame [m]
float64 distance_to_stop_bar     # front bumper to stop bar along the road [m]; negative once past
float64 lateral_offset           # from the stop bar's midpoint, left positive [m]
float64 speed                    # [m/s]
float64 acceleration             # [m/s^2]
float64 heading_relative         # vehicle heading minus road direction [rad]
float32 length                   # [m]

bool has_leader
uint32 leader_id
float64 gap                      # leader's rear bumper to own front bumper [m]; NaN without leader
float64 leader_speed             # [m/s]; NaN without leader
float64 relative_speed           # leader speed minus own speed [m/s]; NaN without leader

uint8 signal_group
uint8 phase_state                # MovementState.* (J2735)
float64 phase_elapsed            # [s] since the current phase began
float64 phase_remaining          # [s] until it most likely ends; NaN = unknown
bool in_yellow
float64 yellow_elapsed           # [s]; NaN when not yellow
float64 yellow_remaining         # [s]; NaN when not yellow
float64 time_to_intersection     # distance_to_stop_bar / max(speed, floor), capped [s]
float64 speed_limit              # [m/s]
