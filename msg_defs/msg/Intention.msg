# Pass/stop intention of one vehicle.

uint8 UNKNOWN=0
uint8 PASS=1
uint8 STOP=2

uint8 SOURCE_NONE=0      # no prediction; `reason` says why
uint8 SOURCE_LEARNED=1   # Bayesian network posterior (yellow)
uint8 SOURCE_RULE=2      # rule by signal state (green/red)

uint32 vehicle_id
uint8 most_likely        # UNKNOWN, PASS or STOP
float64 p_pass           # P(pass | evidence); p_pass + p_stop = 1 unless SOURCE_NONE (both NaN)
float64 p_stop
uint8 source             # SOURCE_*
string reason            # which rule answered ("green", "red", "past stop bar"), or why there is no prediction; empty for SOURCE_LEARNED
# evidence the posterior used (SI units, as observed before discretisation)
float64 yellow_elapsed        # [s]
float64 time_to_intersection  # [s]
float64 relative_speed        # [m/s]; NaN = no front vehicle
float64 speed                 # [m/s]
float64 acceleration          # [m/s^2]
