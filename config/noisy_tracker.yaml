# Overlay for a tracker whose reported accelerations are mostly noise (NGSIM-like, or a
# camera tracker), on top of config/yieldpred.yaml:
#   yieldpred run ... --ros-args --params-file config/noisy_tracker.yaml
#   yieldpred evaluate ... --params config/noisy_tracker.yaml
# Chosen on the development replay with the simulator's `ngsim` tracker-noise profile (seed 4,
# models trained on noisy seed 1, scored against the clean positions,
# `tools/dev_breakdown.py --truth`; every vehicle, ADE): the defaults 1.220 m, the speed trend
# everywhere 1.194 m, and with the STOP paths' constant-acceleration share off too 1.174 m
# (IDM 1.137 m: still better there). Test figures: README, "With a tracker's noise".
# launch_from_accel (on by default since 2026-12-24) reads a slow vehicle's reported
# acceleration as pulling away; with this noise it made the same replay worse (defaults 1.220 m
# -> 1.280 m: 45 % of standing vehicles report more than 0.2 m/s^2), so it is off here.
# align_below_mps at any speed: a heading derived from noisy positions (NGSIM files have none;
# the converter derives it) is noise for moving vehicles too. Same replay, first 10 minutes,
# with the settings above: every vehicle 1.165 -> 1.143 m (IDM 1.155 m), moving 1.359 ->
# 1.328 m, their cross-track error 0.40 m against IDM's 0.30 m before it; with align_past_bar
# as well 1.134 m (standing past the bar 1.164 -> 1.029 m). Not the default:
# on the real CommonRoad clips, whose orientations are measured, it was worse (every vehicle
# 1.010 -> 1.024 m, moving 1.635 -> 1.659 m); on the clean simulator it was better (0.533 ->
# 0.525 m), its headings also from motion.
# reference_smoothing_s: the PASS mode's observed reference is the highest recent speed, and
# with speed noise (sd 0.5 m/s) the highest noisy sample sat ~0.6 m/s high, so fast followers
# overshot. Its 1 s trailing mean instead (the speed trend's window): same replay 1.134 ->
# 1.121 m, moving 1.322 -> 1.301 m (IDM 1.317 m). Not the default: clean 0.533 -> 0.536 m.
/**/trajectory:
  ros__parameters:
    ca_blend_accel: speed_trend   # the last second's speed trend, not the reported acceleration
    ca_blend_stop: 0.0            # STOP paths: the optimiser's alone
    launch_from_accel: false      # a noisy acceleration is not a launch
    align_below_mps: 50.0         # every vehicle points along its approach (the parameter's maximum)
    align_past_bar: true          # past the stop bar too
    reference_smoothing_s: 1.0    # the highest recent speed of 1 s means, not of noisy samples
