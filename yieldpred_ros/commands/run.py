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
import tempfile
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


def command_line_values(args: argparse.Namespace) -> tuple[list[str], dict[str, dict[str, Any]]]:
    """What this command line sets, node by node: ``--models``, ``--map``, ``--use-sim-time``
    and every ``-p`` after ``--ros-args`` (which wins); and the other ROS arguments."""
    from yieldpred_ros.ros.node_specs import (
        INTENTION_NODE,
        PERCEPTION_NODE,
        RECORDER_NODE,
        SPECS_BY_NODE,
        TRAJECTORY_NODE,
    )
    from yieldpred_ros.ros.params import lift_command_line_parameters

    specs = {**SPECS_BY_NODE, RECORDER_NODE: []}
    values: dict[str, dict[str, Any]] = {node: {} for node in specs}
    if args.models is not None:
        values[INTENTION_NODE]["model_file"] = str(args.models / "intention.json")
        values[TRAJECTORY_NODE]["weights_file"] = str(args.models / "trajectory.json")
    if args.map is not None:
        values[PERCEPTION_NODE]["map_file"] = str(args.map)
        values[TRAJECTORY_NODE]["map_file"] = str(args.map)
    if args.use_sim_time:
        for node in SPECS_BY_NODE:  # not the recorder: its flush timer stays on wall time
            values[node]["use_sim_time"] = True
    rest, lifted = lift_command_line_parameters(args.ros_args, specs)
    for node, given in lifted.items():
        values[node].update(given)
    return rest, {node: v for node, v in values.items() if v}


def run(args: argparse.Namespace) -> int:
    from yieldpred_ros.ros.params import write_overrides_file
    from yieldpred_ros.ros.runner import default_params_file, ros_args

    if args.models is not None:
        from yieldpred_ros.workflow import verify_model_dir

        verify_model_dir(args.models)  # a mixed or half-written model directory is refused
    params = args.params or default_params_file()
    if not Path(params).is_file():
        raise ConfigError(f"parameter file {params} does not exist (--params)")
    rest, values = command_line_values(args)
    with tempfile.TemporaryDirectory(prefix="yieldpred-run-") as tmp:
        if values:
            # ROS ranks a -p below a node's section of a params file (config/yieldpred.yaml
            # has one for every node), and a constructor override would not reach the child
            # process: one last params file, node by node, makes the command line win everywhere
            overrides = str(Path(tmp) / "command_line.yaml")
            write_overrides_file(overrides, values)
            end = rest.index("--") if "--" in rest else len(rest)
            rest = [*rest[:end], "--params-file", overrides, *rest[end:]]
        return _run(args, params, ros_args(params, args.namespace, rest))


def _run(args: argparse.Namespace, params: Path, ros: list[str]) -> int:
    from yieldpred_ros.ros import topics
    from yieldpred_ros.ros.runner import spin_nodes

    factories: list[Any] = []
    if "perception" in args.nodes:
        from yieldpred_ros.ros.perception_node import PerceptionInputNode

        factories.append(PerceptionInputNode)
    if "intention" in args.nodes:
        from yieldpred_ros.ros.intention_node import IntentionNode

        factories.append(IntentionNode)
    children: list[subprocess.Popen[bytes]] = []
    isolate = [] if args.one_process else args.isolate
    if "trajectory" in args.nodes and "trajectory" in isolate:
        # coreutils' nice, not a preexec_fn: the niceness is in place before the node starts
        # its pool workers (they inherit it), and nothing runs between fork and exec
        nice = (
            ["nice", "-n", str(args.trajectory_nice)] if args.trajectory_nice and shutil.which("nice") else []
        )
        children.append(
            subprocess.Popen([*nice, sys.executable, "-m", "yieldpred_ros.ros.trajectory_node", *ros[1:]])
        )
    elif "trajectory" in args.nodes:
        from yieldpred_ros.ros.trajectory_node import TrajectoryNode

        factories.append(TrajectoryNode)
    if args.record:
        from yieldpred_ros.ros.recorder import Recorder

        factories.append(functools.partial(Recorder, args.record, list(topics.RECORD_TOPICS)))

    def started(nodes: list[Any]) -> None:
        names = ", ".join(n.get_fully_qualified_name() for n in nodes)
        print(f"yieldpred run: started {names} (params {params}); Ctrl-C to stop", file=sys.stderr)

    try:
        return spin_nodes(
            factories,
            ros,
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
