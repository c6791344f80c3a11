# One hypothesis for one vehicle's next seconds.

uint8 MODE_PASS=1
uint8 MODE_STOP=2

uint32 vehicle_id
uint8 mode                # MODE_*
float64 probability       # of this mode, from the intention stage
float64 driver_lambda     # driver characteristic in [0, 1]: 1 efficiency, 0 smoothness
float64 time_step         # [s] between points
bool fallback             # true: optimiser failed, constant-velocity extrapolation
string status             # solver status or fallback reason
TrajectoryPoint[] points
