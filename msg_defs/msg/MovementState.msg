# State of one signal group, phase numbering as SAE J2735 MovementPhaseState.

uint8 UNAVAILABLE=0
uint8 DARK=1
uint8 STOP_THEN_PROCEED=2           # flashing red
uint8 STOP_AND_REMAIN=3             # red
uint8 PRE_MOVEMENT=4                # red+yellow (not used in the US)
uint8 PERMISSIVE_MOVEMENT_ALLOWED=5 # permissive green
uint8 PROTECTED_MOVEMENT_ALLOWED=6  # protected green
uint8 PERMISSIVE_CLEARANCE=7        # permissive yellow
uint8 PROTECTED_CLEARANCE=8         # protected yellow
uint8 CAUTION_CONFLICTING_TRAFFIC=9 # flashing yellow

uint8 signal_group            # signal group id; yieldpred's converter uses 10*direction + movement
uint8 phase_state             # one of the constants above
float64 time_since_phase_start  # [s] at header.stamp of the enclosing message
float64 min_time_to_end       # [s] from header.stamp until the phase ends at the earliest; NaN = unknown
float64 likely_time_to_end    # [s] from header.stamp until the phase most likely ends; NaN = unknown
