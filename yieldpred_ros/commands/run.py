"""`yieldpred run`: the perception-input and intention nodes in this process, the trajectory node in
a child process of its own (its solves spread over its ``workers`` processes); ``--one-process``
keeps all three here."""

from __future__ import annotations

import argparse
import functools
import shutil
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

from yieldpred_ros.core.errors import ConfigError

NODES = ("perception", "intention", "trajectory")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--params", type=Path, default=None, help="ROS 2 parameter file (default config/yieldpred.yaml)"
    )
    parser.add_argument("--namespace", default="", help="namespace of all nodes and topics, e.g. /rsu1")
    parser.add_argument(
        "--models", type=Path, default=None, help="directory with intention.json and trajectory.json"
    )
    parser.add_argument(
        "--map", type=Path, default=None, help="map YAML (default: the latched intersection_map topic)"
    )
    parser.add_argument(
        "--record",
        type=Path,
        default=None,
        help="also record inputs, outputs, markers and diagnostics into this bag (zstd MCAP, log "
        "time = data time; opens in Foxglove as is)",
    )
    parser.add_argument("--nodes", nargs="+", choices=NODES, default=list(NODES), help="which nodes to start")
    parser.add_argument(
        "--use-sim-time", action="store_true", help="follow /clock (from 'yieldpred replay --clock')"
    )
    parser.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    parser.add_argument(
        "--executor",
        choices=["single", "multi"],
        default="single",
        help=(
            "rclpy executor for the nodes of this process (default single: the multi-threaded one "
            "was 3-4x slower at 200 vehicles, its threads contending for the interpreter lock)"
        ),
    )
    parser.add_argument(
        "--ros-args",
        dest="ros_args",
        nargs=argparse.REMAINDER,
        default=[],
        metavar="ARG",
        help=(
            "everything after it goes to ROS as for `ros2 run`: remaps (-r spat:=/rsu1/spat), "
            "parameters (-p frame_id:=rsu1_map), --params-file FILE (after --params, so it wins); "
            "must come last"
        ),
    )
    layout = parser.add_mutually_exclusive_group()
    layout.add_argument(
        "--isolate",
        nargs="+",
        choices=["trajectory"],
        default=["trajectory"],
        metavar="NODE",
        help=(
            "nodes that run in child processes of their own (default: trajectory). The nodes of "
            "one process share Python's interpreter lock, and a trajectory cycle (0.1-0.5 s, "
            "publishing included) would delay the 10 Hz perception and intention stages; the "
            "trajectory node also spreads its solves over the parameter 'workers' processes"
        ),
    )
    parser.add_argument(
        "--trajectory-nice",
        type=int,
        default=10,
        metavar="N",
        help=(
            "niceness added to the isolated trajectory node and its workers (default 10): on a "
            "loaded machine the 10 Hz perception and intention stages then run first, and the "
            "trajectory stage takes what is left (its cycle budget and stale-slot skip absorb it)"
        ),
    )
    layout.add_argument(
        "--one-process",
        action="store_true",
        help="every node in this process (debugging; at 200 vehicles the 10 Hz stages fall behind)",
    )


def _param(name: str, value: object) -> Any:
    from rclpy.parameter import Parameter

    return Parameter(name, value=value)  # type: ignore[no-untyped-call]


def run(args: argparse.Namespace) -> int:
    from yieldpred_ros.ros import topics
    from yieldpred_ros.ros.runner import default_params_file, ros_args, spin_nodes

    if args.models is not None:
        from yieldpred_ros.workflow import verify_model_dir

        verify_model_dir(args.models)  # a mixed or half-written model directory is refused
    params = args.params or default_params_file()
    if not Path(params).is_file():
        raise ConfigError(f"parameter file {params} does not exist (--params)")
    common: list[Any] = []
    if args.use_sim_time:
        common.append(_param("use_sim_time", True))
    map_over = [_param("map_file", str(args.map))] if args.map else []
    factories: list[Any] = []
    if "perception" in args.nodes:
        from yieldpred_ros.ros.perception_node import PerceptionInputNode

        factories.append(functools.partial(PerceptionInputNode, parameter_overrides=common + map_over))
    if "intention" in args.nodes:
        from yieldpred_ros.ros.intention_node import IntentionNode

        over = [_param("model_file", str(args.models / "intention.json"))] if args.models else []
        factories.append(functools.partial(IntentionNode, parameter_overrides=common + over))
    children: list[subprocess.Popen[bytes]] = []
    isolate = [] if args.one_process else args.isolate
    if "trajectory" in args.nodes and "trajectory" in isolate:
        extra = ["-p", f"weights_file:={args.models / 'trajectory.json'}"] if args.models else []
        extra += ["-p", f"map_file:={args.map}"] if args.map else []
        extra += ["-p", "use_sim_time:=true"] if args.use_sim_time else []
        # coreutils' nice, not a preexec_fn: the niceness is in place before the node starts
        # its pool workers (they inherit it), and nothing runs between fork and exec
        nice = (
            ["nice", "-n", str(args.trajectory_nice)] if args.trajectory_nice and shutil.which("nice") else []
        )
        children.append(
            subprocess.Popen(
                [
                    *nice,
                    sys.executable,
                    "-m",
                    "yieldpred_ros.ros.trajectory_node",
                    *ros_args(params, args.namespace, args.ros_args)[1:],
                    *extra,
                ],
            )
        )
    elif "trajectory" in args.nodes:
        from yieldpred_ros.ros.trajectory_node import TrajectoryNode

        over = [_param("weights_file", str(args.models / "trajectory.json"))] if args.models else []
        factories.append(functools.partial(TrajectoryNode, parameter_overrides=common + over + map_over))
    if args.record:
        from yieldpred_ros.ros.recorder import Recorder

        factories.append(functools.partial(Recorder, args.record, list(topics.RECORD_TOPICS)))

    def started(nodes: list[Any]) -> None:
        names = ", ".join(n.get_fully_qualified_name() for n in nodes)
        print(f"yieldpred run: started {names} (params {params}); Ctrl-C to stop", file=sys.stderr)

    try:
        return spin_nodes(
            factories,
            ros_args(params, args.namespace, args.ros_args),
            on_started=started,
            duration_s=args.duration,
            executor_kind=args.executor,
            children=children,
        )
    finally:
        for child in children:
            if child.poll() is None:
                child.send_signal(signal.SIGINT)
            try:
                child.wait(timeout=30)
            except subprocess.TimeoutExpired:
                child.kill()
