# Both hypotheses (pass and stop) for every predicted vehicle.
std_msgs/Header header
PredictedTrajectory[] trajectories
