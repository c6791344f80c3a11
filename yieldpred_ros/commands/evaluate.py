"""`yieldpred evaluate`: paper-style figures on a test bag, every baseline on the same points."""

from __future__ import annotations

import argparse
from pathlib import Path

from yieldpred_ros.commands import add_quiet


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = (
        "The bag is replayed through the node chain (association -> intention -> trajectory)\n"
        "offline, without a wall-clock budget: the same bag gives the same report on any\n"
        "machine. Every prediction with 3 s of the vehicle's own recorded future is scored in\n"
        "the map frame (across intersections); constant velocity, constant acceleration and IDM\n"
        "(fitted by `train`) are scored on the same predictions. A bag without yellow-light\n"
        "episodes gives the every-vehicle figures and an empty intention section.\n\n"
        "example:\n"
        "  yieldpred evaluate --bag out/paper/bag2 --models out/paper/models --report r.json --plots p/"
    )
    parser.add_argument(
        "--bag",
        type=Path,
        required=True,
        metavar="TEST_BAG",
        help="rosbag2 replay to evaluate on (not the one trained on)",
    )
    parser.add_argument(
        "--models",
        type=Path,
        required=True,
        metavar="MODELDIR",
        help="directory written by `yieldpred train`",
    )
    parser.add_argument("--report", type=Path, required=True, metavar="OUT.json", help="JSON report to write")
    parser.add_argument("--plots", type=Path, default=None, metavar="DIR", help="write PNG figures here")
    parser.add_argument(
        "--trajectory-episodes",
        type=int,
        default=60,
        metavar="N",
        help="test trajectories for the rolling 3 s evaluation, half pass half stop as the paper's 60",
    )
    parser.add_argument(
        "--all-episodes", action="store_true", help="evaluate trajectories on every test episode (slow)"
    )
    parser.add_argument(
        "--ablations",
        action="store_true",
        help="also replay the chain with the true mode and with lambda fixed (3x the time)",
    )
    parser.add_argument(
        "--truth",
        type=Path,
        default=None,
        metavar="TRUTH_BAG",
        help="the same scene's clean replay (e.g. `simulate --tracker-noise` writes "
        "trajectories_truth.csv; convert it with the same signals and map): trajectories are "
        "scored against its positions and episodes",
    )
    parser.add_argument(
        "--intention-only", action="store_true", help="score the intention stage only (seconds, not minutes)"
    )
    parser.add_argument(
        "--red-light-only",
        action="store_true",
        help="score the red-light-running warnings only: the stages run just for vehicles facing "
        "yellow or red (minutes for hours of data)",
    )
    parser.add_argument(
        "--no-red-light", action="store_true", help="skip the red-light-running warnings' evaluation"
    )
    parser.add_argument(
        "--params",
        type=Path,
        default=None,
        metavar="PARAMS.yaml",
        help="a ROS params file (as `yieldpred run` takes, e.g. config/yieldpred.yaml): the "
        "trajectory node's parameters in it (ca_blend, ca_blend_stop, ...) set the offline "
        "predictor as they would the live one, checked as the node checks them; its wall-clock "
        "budgets do not apply offline, and horizon_s must be the scored 3 s",
    )
    add_quiet(parser, "no progress bars")


def predictor_config_from_params(path: Path) -> object:
    """The offline predictor's settings from a params file's trajectory-node parameters
    (``trajectory_node.predictor_config``, as the live node builds them)."""
    from yieldpred_ros.core.errors import ConfigError
    from yieldpred_ros.ros import node_specs
    from yieldpred_ros.ros.params import node_values_from_file
    from yieldpred_ros.ros.trajectory_node import predictor_config

    values = node_values_from_file(
        str(path),
        node_specs.TRAJECTORY_NODE,
        node_specs.TRAJECTORY_SPECS,
        node_specs.NODE_NAMES,
        node_specs.all_node_parameters(),
    )
    if float(values["horizon_s"]) != 3.0:
        raise ConfigError(
            f"params file {path}: horizon_s = {values['horizon_s']!r}; evaluate scores 3 s predictions "
            "(leave horizon_s at 3.0 here)"
        )
    return predictor_config(values)


def run(args: argparse.Namespace) -> int:
    from yieldpred_ros.report import format_table
    from yieldpred_ros.workflow import evaluate_models

    n = None if args.all_episodes else args.trajectory_episodes
    predictor = predictor_config_from_params(args.params) if args.params is not None else None
    result = evaluate_models(
        args.bag,
        args.models,
        args.report,
        args.plots,
        trajectory_episodes=n,
        ablations=args.ablations,
        trajectory=not args.intention_only,
        truth_bag=args.truth,
        progress=not args.quiet,
        red_light=not (args.no_red_light or args.intention_only),
        red_light_only=args.red_light_only,
        predictor_config=predictor,
    )
    print(format_table(result))
    print(f"report: {args.report}")
    return 0
