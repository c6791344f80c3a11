"""Every yieldpred node's name and parameters, declared once (as ``topics`` and ``qos`` declare
the topics and their QoS).

A ``/**`` section of a params file reaches every node, so each node must know every other
node's parameter names to tell a typo from a neighbour's parameter (``all_node_parameters``),
and ``yieldpred run`` checks a params file's node sections against ``NODE_NAMES`` before any
node starts. Keeping the declarations here, apart from the nodes, lets both do so without
importing the nodes. Ranges and descriptions are what ``ros2 param describe`` shows.
"""

from __future__ import annotations

from yieldpred_ros.core.red_light import DEFAULT_WARNING_THRESHOLD
from yieldpred_ros.ros.params import ParamSpec, common_specs

PERCEPTION_NODE = "perception_input"
INTENTION_NODE = "intention"
TRAJECTORY_NODE = "trajectory"
RECORDER_NODE = "yieldpred_recorder"  # declares no parameters of its own

PERCEPTION_SPECS: list[ParamSpec] = [
    *common_specs(),
    ParamSpec(
        "map_file",
        "",
        "map YAML; empty = take the map from the latched intersection_map topic",
        read_only=True,
    ),
    ParamSpec(
        "input_best_effort",
        False,
        "subscribe tracked_objects best-effort (for trackers publishing qos_profile_sensor_data)",
        read_only=True,
    ),
    ParamSpec(
        "spat_best_effort",
        False,
        "subscribe spat best effort and volatile (for a SPaT source publishing sensor-data QoS); "
        "false: reliable and transient local, so a late-starting node still hears the latest SPaT",
        read_only=True,
    ),
    ParamSpec(
        "tracked_objects_format",
        "yieldpred",
        "tracked objects input: 'yieldpred' (TrackedObjectArray on tracked_objects) or 'autoware' "
        "(autoware_perception_msgs/TrackedObjects on autoware_objects_topic)",
        read_only=True,
    ),
    ParamSpec(
        "spat_format",
        "yieldpred",
        "signal input: 'yieldpred' (SignalPhaseAndTiming on spat) or 'autoware' "
        "(autoware_perception_msgs/TrafficLightGroupArray on autoware_traffic_lights_topic)",
        read_only=True,
    ),
    ParamSpec(
        "autoware_objects_topic",
        "/perception/object_recognition/tracking/objects",
        "topic of Autoware TrackedObjects (tracked_objects_format: autoware)",
        read_only=True,
    ),
    ParamSpec(
        "autoware_traffic_lights_topic",
        "/perception/traffic_light_recognition/traffic_signals",
        "topic of Autoware TrafficLightGroupArray (spat_format: autoware)",
        read_only=True,
    ),
    ParamSpec("stale_spat_s", 1.0, "SPaT older than this (data time) counts as unavailable [s]", 0.0, 30.0),
    ParamSpec(
        "spat_wait_s",
        0.2,
        "a frame waits at most this long (wall time) for the SPaT of its own instant [s]; 0 = never",
        0.0,
        2.0,
    ),
    ParamSpec(
        "map_wait_s",
        2.0,
        "frames that arrive before the first intersection map wait at most this long (wall "
        "time) for it, then are dropped and counted [s]; 0 = drop at once",
        0.0,
        30.0,
    ),
    ParamSpec("max_objects", 500, "objects per frame beyond this are dropped and reported", 1, 100000),
    ParamSpec("heading_tolerance_deg", 60.0, "largest heading difference to an approach [deg]", 1.0, 180.0),
    ParamSpec("lateral_margin_m", 1.0, "how far beside the stop bar a vehicle may be [m]", 0.0, 20.0),
    ParamSpec("max_leader_gap_m", 120.0, "farther ahead than this is not a leader [m]", 1.0, 1000.0),
    ParamSpec(
        "beside_overlap_m",
        1.0,
        "a vehicle ahead in the lane whose rear is more than this behind the follower's front "
        "drives beside it and is not its leader [m]",
        0.0,
        20.0,
    ),
    ParamSpec("tti_cap_s", 15.0, "upper bound of time to intersection [s]", 0.5, 120.0),
    ParamSpec("tti_speed_floor_mps", 0.5, "speed floor in the time-to-intersection ratio [m/s]", 0.01, 10.0),
    ParamSpec(
        "reset_backjump_s", 5.0, "a stamp this far back restarts the timeline (replay loop) [s]", 0.5, 3600.0
    ),
    # -- time discipline and plausibility (ros/input_guard.py, core/data_clock.py) --
    ParamSpec(
        "max_future_s",
        2.0,
        "inputs stamped further ahead of this node's clock, or SPaT further ahead of the newest "
        "tracked objects, are refused [s]",
        0.05,
        3600.0,
    ),
    ParamSpec(
        "max_jump_s",
        3.0,
        "a bigger forward jump of the tracked-objects stamps must be confirmed [s]",
        0.05,
        3600.0,
    ),
    ParamSpec(
        "confirm_frames",
        3,
        "frames in a row that confirm a time jump or a restart before it is believed",
        1,
        100,
    ),
    ParamSpec("max_speed_mps", 70.0, "faster objects are dropped as implausible [m/s]", 1.0, 1000.0),
    ParamSpec(
        "max_accel_mps2", 30.0, "objects with |acceleration| above this are dropped [m/s^2]", 1.0, 1000.0
    ),
    ParamSpec("max_length_m", 30.0, "longer objects are dropped as implausible [m]", 1.0, 1000.0),
    ParamSpec("max_width_m", 5.0, "wider objects are dropped as implausible [m]", 0.5, 100.0),
]

INTENTION_SPECS: list[ParamSpec] = [
    *common_specs(),
    ParamSpec("model_file", "", "intention model JSON; empty = config/models/intention.json", read_only=True),
]

TRAJECTORY_SPECS: list[ParamSpec] = [
    *common_specs(),
    ParamSpec(
        "weights_file", "", "trajectory weights JSON; empty = config/models/trajectory.json", read_only=True
    ),
    ParamSpec(
        "map_file",
        "",
        "map YAML; empty = take the map from the latched intersection_map topic",
        read_only=True,
    ),
    ParamSpec(
        "uncertainty_file",
        "",
        "per-point position uncertainty JSON (yieldpred calibrate); empty = "
        "trajectory_uncertainty.json beside the weights file, if there is one",
        read_only=True,
    ),
    ParamSpec("period_s", 0.5, "prediction cadence in data time [s]", 0.1, 10.0),
    ParamSpec(
        "max_slot_age_s",
        1.0,
        "a prediction slot whose data is older than this when it is due (node clock minus stamp) is "
        "skipped and counted, so a trajectory stage that fell behind predicts the newest data "
        "instead of working through a queue [s]; 0 = never skip; not applied when the node clock "
        "and the stamps differ by more than 600 s (a replay without /clock)",
        0.0,
        60.0,
    ),
    ParamSpec(
        "workers",
        0,
        "processes sharing each cycle's solves, split by lane (core.trajectory.pool): 1 = all in "
        "the node's process; 0 = one per CPU core (at most 8)",
        0,
        64,
        read_only=True,
    ),
    ParamSpec(
        "cycle_budget_s",
        0.45,
        "wall time one prediction cycle's vehicle loop may take, per worker [s]: vehicles not reached "
        "get a flagged constant-velocity prediction, and lambda updates wait; must be below period_s. "
        "With fit_cycle_to_period the node lowers it per cycle to period_s less 30 ms and the worst "
        "of its last 20 cycles' time outside the loop (publishing, merging), so a cycle fits its period",
        0.05,
        10.0,
    ),
    ParamSpec(
        "lambda_budget_s",
        0.25,
        "with lambda_after_publish false: per-driver lambda updates start only while a cycle has run "
        "less than this [s]; the rest wait for the next cycle, longest waiting first (counted on "
        "/diagnostics); after publishing only cycle_budget_s bounds them",
        0.0,
        10.0,
    ),
    ParamSpec(
        "fit_cycle_to_period",
        False,
        "give each cycle's vehicle loop only what the period leaves after the node's own work around "
        "it (worst of the last 20 cycles): a cycle does not overrun period_s and the node does not "
        "work through a backlog, at the price of flagged fallbacks when the machine is short and of "
        "fewer lambda updates; false (default) = cycle_budget_s alone",
    ),
    ParamSpec(
        "lambda_after_publish",
        True,
        "run the per-driver lambda updates after the cycle is published (they only change the next "
        "cycle's predictions); false = before publishing, as offline evaluation does",
    ),
    ParamSpec(
        "ca_blend",
        0.4,
        "weight of constant acceleration in each solved path, (1 - w) the optimiser's plus w "
        "constant acceleration's from the same state (0: the optimiser alone, the paper; lower it "
        "for a tracker whose accelerations are noise); the PASS mode's and a single mode's",
        0.0,
        1.0,
    ),
    ParamSpec(
        "ca_blend_accel",
        "speed_trend_pass",
        "the acceleration constant acceleration runs on in the combination: reported (the "
        "tracker's), speed_trend (slope of the vehicle's own speeds over the last second), blend "
        "(their mean) or speed_trend_pass (the trend for PASS paths, the reported one for STOP "
        "paths, where braking shows first)",
    ),
    ParamSpec(
        "ca_blend_stop",
        0.7,
        "the same weight for STOP-mode paths (a vehicle told to stop that does not is what "
        "constant acceleration catches; lower it with ca_blend for a noisy tracker)",
        0.0,
        1.0,
    ),
    ParamSpec(
        "launch_from_accel",
        True,
        "a vehicle under half the limit whose reported acceleration is above 0.3 m/s^2 is pulling "
        "away (a queue head at its launch): predicted to get up to speed, combined with constant "
        "acceleration at that acceleration (false: as before; for a tracker whose accelerations "
        "are noise)",
    ),
    ParamSpec(
        "align_below_mps",
        1.0,
        "before the bar, a vehicle slower than this is taken to point along its approach (a "
        "heading from the motion of a near-standing vehicle is noise); 0: the reported heading "
        "always [m/s]",
        0.0,
        50.0,
    ),
    ParamSpec(
        "reference_smoothing_s",
        0.0,
        "the observed reference speed (the highest recent speed) from the speeds' trailing mean "
        "over this window, not the highest noisy sample; 0: the speeds as reported [s]",
        0.0,
        5.0,
    ),
    ParamSpec(
        "align_past_bar",
        False,
        "align_below_mps applies past the stop bar too (for a tracker whose headings are noise; "
        "contradicts past_bar_heading)",
    ),
    ParamSpec(
        "past_bar_heading",
        False,
        "past the stop bar (inside the junction) a moving vehicle's path runs along its own "
        "heading, not the approach's axis (turning vehicles): for trackers that measure "
        "orientation; headings derived from the motion make it worse",
    ),
    ParamSpec(
        "past_bar_turns",
        True,
        "past the stop bar a moving vehicle heading 0.15 rad or more off its approach's axis is "
        "predicted to turn that way onto the departure road of the approach running that way, "
        "at a comfortable lateral acceleration (where the heading is used: not with "
        "align_past_bar below align_below_mps)",
    ),
    ParamSpec(
        "horizon_s",
        3.0,
        "prediction horizon [s], a multiple of the optimiser's 0.1 s step (the shipped weights and "
        "uncertainty were learned at 3 s)",
        0.5,
        10.0,
    ),
    ParamSpec(
        "max_vehicles",
        300,
        "vehicles predicted per cycle at most, nearest their stop bars first; the rest are left out "
        "and counted on /diagnostics",
        1,
        5000,
    ),
    ParamSpec("marker_line_width_m", 0.4, "width of the path markers [m]", 0.01, 5.0),
    # -- red-light-running warnings (issue 15) --
    ParamSpec(
        "red_light_file",
        "",
        "red-light risk parameters JSON; empty = red_light.json beside weights_file (prior if absent)",
        read_only=True,
    ),
    ParamSpec(
        "red_light_threshold",
        DEFAULT_WARNING_THRESHOLD,
        "publish a red-light warning at or above this probability",
        0.01,
        1.0,
    ),
    ParamSpec(
        "all_red_clearance_m",
        20.0,
        "distance past the bar after which a warned vehicle has cleared the conflict area [m]",
        0.0,
        200.0,
    ),
    ParamSpec("all_red_max_extension_s", 3.0, "cap on the advised all-red extension [s]", 0.0, 30.0),
    ParamSpec(
        "publish_predicted_objects",
        True,
        "also publish Autoware's autoware_perception_msgs/PredictedObjects on predicted_objects",
        read_only=True,
    ),
]

#: node name -> its parameters
SPECS_BY_NODE: dict[str, list[ParamSpec]] = {
    PERCEPTION_NODE: PERCEPTION_SPECS,
    INTENTION_NODE: INTENTION_SPECS,
    TRAJECTORY_NODE: TRAJECTORY_SPECS,
}
NODE_NAMES: frozenset[str] = frozenset(SPECS_BY_NODE)


def all_node_parameters() -> frozenset[str]:
    """Every parameter some yieldpred node declares."""
    return frozenset(s.name for specs in SPECS_BY_NODE.values() for s in specs)
