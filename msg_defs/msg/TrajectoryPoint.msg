float64 t                 # [s] after the enclosing header.stamp
float64 x                 # map frame [m] (geometric centre)
float64 y                 # map frame [m]
float64 distance_to_stop_bar  # front bumper, along the road [m]
float64 speed             # [m/s]
float64 acceleration      # [m/s^2]
float64 heading           # map frame [rad]
