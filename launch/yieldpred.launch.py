"""Launch the three yieldpred nodes in a full ROS 2 Jazzy install.

`ros2 launch yieldpred_ros yieldpred.launch.py namespace:=/rsu1`

UNTESTED here: `launch`/`launch_ros` are not installable from PyPI, so this file is never run by
the test suite. `yieldpred run` (yieldpred_ros/ros/runner.py) is the tested one-process
equivalent. Arguments: namespace, params_file, map_file, models_dir, use_sim_time.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description():
    share = get_package_share_directory("yieldpred_ros")
    ns = LaunchConfiguration("namespace")
    params = LaunchConfiguration("params_file")
    models = LaunchConfiguration("models_dir")
    map_file = LaunchConfiguration("map_file")
    sim = {"use_sim_time": LaunchConfiguration("use_sim_time")}
    return LaunchDescription(
        [
            DeclareLaunchArgument("namespace", default_value=""),
            DeclareLaunchArgument(
                "params_file", default_value=os.path.join(share, "config", "yieldpred.yaml")
            ),
            DeclareLaunchArgument("models_dir", default_value=os.path.join(share, "config", "models")),
            DeclareLaunchArgument("map_file", default_value=""),
            DeclareLaunchArgument("use_sim_time", default_value="false"),
            Node(
                package="yieldpred_ros", executable="perception_input_node", name="perception_input",
                namespace=ns, parameters=[params, sim, {"map_file": map_file}],
            ),
            Node(
                package="yieldpred_ros", executable="intention_node", name="intention", namespace=ns,
                parameters=[params, sim, {"model_file": PathJoinSubstitution([models, "intention.json"])}],
            ),
            Node(
                package="yieldpred_ros", executable="trajectory_node", name="trajectory", namespace=ns,
                parameters=[
                    params, sim,
                    {"map_file": map_file, "weights_file": PathJoinSubstitution([models, "trajectory.json"])},
                ],
            ),
        ]
    )
