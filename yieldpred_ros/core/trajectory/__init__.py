"""Trajectory stage: max-entropy IRL over a CasADi trajectory optimiser (paper section IV)."""

from yieldpred_ros.core.trajectory.baseline import constant_velocity
from yieldpred_ros.core.trajectory.driver_lambda import (
    DriverLambdaConfig,
    DriverLambdaTracker,
    euclidean_distance,
)
from yieldpred_ros.core.trajectory.features import FEATURE_NAMES, FeatureConfig, FeatureEvaluator
from yieldpred_ros.core.trajectory.irl import (
    Demonstration,
    IrlConfig,
    build_demonstrations,
    learn_mode,
    train_trajectory_weights,
    train_trajectory_weights_from,
)
from yieldpred_ros.core.trajectory.optimizer import (
    OptimizerConfig,
    ProblemInput,
    Solution,
    SolverSettings,
    TrajectoryOptimizer,
    WarmStart,
)
from yieldpred_ros.core.trajectory.predictor import (
    CA_BLEND_ACCELS,
    PredictorConfig,
    PredictorStats,
    TrajectoryPredictor,
)
from yieldpred_ros.core.trajectory.queue import QueueConfig, QueueSlot, launch_step, queue_slot, red_end_time
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights, lambda_scale

__all__ = [
    "CA_BLEND_ACCELS",
    "FEATURE_NAMES",
    "Demonstration",
    "DriverLambdaConfig",
    "DriverLambdaTracker",
    "FeatureConfig",
    "FeatureEvaluator",
    "IrlConfig",
    "OptimizerConfig",
    "PredictorConfig",
    "PredictorStats",
    "ProblemInput",
    "QueueConfig",
    "QueueSlot",
    "Solution",
    "SolverSettings",
    "TrajectoryOptimizer",
    "TrajectoryPredictor",
    "TrajectoryWeights",
    "WarmStart",
    "build_demonstrations",
    "constant_velocity",
    "euclidean_distance",
    "lambda_scale",
    "launch_step",
    "learn_mode",
    "queue_slot",
    "red_end_time",
    "train_trajectory_weights",
    "train_trajectory_weights_from",
]
