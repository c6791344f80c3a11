# Overlay for a tracker that measures each vehicle's orientation (a lidar or fused tracker; the
# CommonRoad NGSIM clips, whose orientations are given), on top of config/yieldpred.yaml:
#   yieldpred run ... --ros-args --params-file config/oriented_tracker.yaml
#   yieldpred evaluate ... --params config/oriented_tracker.yaml
#   PARAMS=config/oriented_tracker.yaml tools/real_check.sh DIR
# Past the stop bar the approach's axis is not the road for a turning vehicle. With a measured
# heading, a moving vehicle there is laid along it (past_bar_heading), and one heading 0.15 rad
# or more off the axis is predicted to turn that way onto the crossing road, held to a
# comfortable lateral acceleration on the curve (past_bar_turns). Chosen on the real CommonRoad
# development clips (tools/real_check.sh's bags): moving vehicles 1.635 m with the defaults,
# 1.597 m with past_bar_heading, 1.516 m with both (constant velocity 1.860 m); the 22 moving
# predictions past the bar that turn more than 0.3 rad in 3 s 3.68 -> 3.16 -> 2.21 m
# (constant velocity 2.56 m). Not the default: the simulator's headings come from the motion
# (NGSIM files have none) and lag the turn; there past_bar_heading is worse (development
# replay seed 4, first 10 minutes, tools/dev_breakdown.py: every vehicle 0.533 -> 0.538 m) and
# past_bar_turns changed none of the figures (the simulated corridor's traffic goes straight).
/**/trajectory:
  ros__parameters:
    past_bar_heading: true        # past the bar a moving vehicle runs along its measured heading
    past_bar_turns: true          # ... and turns onto the crossing road when it heads 0.15 rad off the axis
