# Parameters of the yieldpred nodes (ROS 2 parameter file). `/**` applies to every node under any
# namespace; `/**/<node>` to one node under any namespace (so `yieldpred run --namespace /rsu1`
# still picks these up). Ranges and descriptions: yieldpred_ros/ros/node_specs.py. In `yieldpred run`
# a `--ros-args -p NAME:=VALUE` (and --models, --map) outranks this file.
/**:
  ros__parameters:
    frame_id: map
    hardware_id: ""           # /diagnostics hardware_id; empty: the namespace (e.g. rsu1)
    input_age_warn_s: 1.0     # /diagnostics WARN when inputs arrive this long after their stamp [s]
    input_age_error_s: 5.0    # ... ERROR above this [s] (not judged when the clocks differ by > 600 s)

/**/perception_input:
  ros__parameters:
    map_file: ""              # empty: take the map from the latched intersection_map topic
                              # (with a file, the node publishes it there, latched)
    input_best_effort: false  # true for trackers publishing with qos_profile_sensor_data
    spat_best_effort: false   # true for a SPaT source publishing best effort / volatile
    tracked_objects_format: yieldpred  # or autoware: autoware_perception_msgs/TrackedObjects
    spat_format: yieldpred             # or autoware: TrafficLightGroupArray (map: traffic_light_group_id)
    autoware_objects_topic: /perception/object_recognition/tracking/objects
    autoware_traffic_lights_topic: /perception/traffic_light_recognition/traffic_signals
    stale_spat_s: 1.0         # SPaT older than this (data time) is unavailable [s]
    spat_wait_s: 0.2          # a frame waits at most this long (wall) for its instant's SPaT [s]
    map_wait_s: 2.0           # frames before the first map wait this long (wall) for it [s]
    max_objects: 500          # objects per frame beyond this are dropped and reported
    heading_tolerance_deg: 60.0
    lateral_margin_m: 1.0
    max_leader_gap_m: 120.0
    beside_overlap_m: 1.0     # a vehicle ahead overlapping the follower by more than this drives beside it, not ahead [m]
    tti_cap_s: 15.0
    tti_speed_floor_mps: 0.5
    reset_backjump_s: 5.0     # a stamp this far back restarts the timeline (replay --loop) [s]
    max_future_s: 2.0         # inputs this far ahead of the node clock (SPaT: of the data) are refused [s]
    max_jump_s: 3.0           # a bigger forward jump of the stamps must be confirmed [s]
    confirm_frames: 3         # frames in a row that confirm a jump or a restart
    max_speed_mps: 70.0       # objects beyond these limits are dropped as implausible
    max_accel_mps2: 30.0
    max_length_m: 30.0
    max_width_m: 5.0

/**/intention:
  ros__parameters:
    model_file: ""            # empty: config/models/intention.json

/**/trajectory:
  ros__parameters:
    weights_file: ""          # empty: config/models/trajectory.json
    uncertainty_file: ""      # empty: trajectory_uncertainty.json beside the weights, if any
    map_file: ""
    period_s: 0.5             # prediction cadence in data time [s]
    max_slot_age_s: 1.0       # a slot whose data is older than this when due is skipped (0: never) [s]
    workers: 0                # processes sharing the solves, by lane (0: one per core, at most 8; 1: none)
    lambda_budget_s: 0.25     # with lambda_after_publish false: lambda updates start only this far into a cycle [s]
    cycle_budget_s: 0.45      # wall time a cycle may take per worker; vehicles not reached get flagged CV [s]
    lambda_after_publish: true  # lambda updates after the cycle is published (they change only the next one)
    fit_cycle_to_period: false  # true: each loop fits what period_s leaves after publishing (no backlog; more fallbacks)
    ca_blend: 0.4             # constant acceleration's weight in each solved PASS (or single-mode) path (0: the optimiser alone)
    ca_blend_stop: 0.7        # the same for STOP paths (config/noisy_tracker.yaml: the overlay for a tracker whose accelerations are noise)
    ca_blend_accel: speed_trend_pass  # reported | speed_trend | blend | speed_trend_pass (trend for PASS, reported for STOP)
    launch_from_accel: true   # a slow vehicle accelerating above 0.3 m/s^2 is pulling away: predicted to get up to speed
    align_below_mps: 1.0      # before the bar a vehicle slower than this points along its approach (its heading from motion is noise)
    reference_smoothing_s: 0.0  # > 0: the reference speed from the speeds' trailing mean over this window (noisy trackers) [s]
    align_past_bar: false     # true: align_below_mps past the stop bar too (a tracker whose headings are noise)
    past_bar_heading: false   # true: past the stop bar a moving vehicle's path runs along its heading (turns); for trackers that measure orientation
    past_bar_turns: true      # past the bar a vehicle heading 0.15 rad or more off the axis turns onto the crossing road (false: as past_bar_heading says)
    horizon_s: 3.0            # multiple of 0.1 s; the shipped models were learned at 3 s
    max_vehicles: 300         # nearest the bar first; the rest counted on /diagnostics
    marker_line_width_m: 0.4
    publish_predicted_objects: true  # Autoware PredictedObjects on predicted_objects
    # red-light-running warnings on red_light_warnings (issue 15)
    red_light_file: ""        # empty: red_light.json beside the models (prior parameters if absent)
    red_light_threshold: 0.7  # publish a warning at or above this probability (chosen on development runs: core/red_light.py)
    all_red_clearance_m: 20.0 # a warned vehicle has cleared this far past the bar (plus its length) [m]
    all_red_max_extension_s: 3.0  # cap on the advised all-red extension [s]
