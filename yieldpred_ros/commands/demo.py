"""`yieldpred demo`: the main job on the bundled sample, end to end through the live nodes.

1. load the sample replay (ground truth: tracks and yellow-light episodes);
2. start `yieldpred run --isolate trajectory` recording its outputs;
3. `yieldpred replay` the sample into it over Fast DDS, under its own namespace and domain;
4. run the same stages offline over the same bag (what the nodes should have computed);
5. score both against what the vehicles did, compare them, print the paper-style table and
   write report.json and PNG figures.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bag", type=Path, default=None, help="replay to run (default: bags/sample)")
    parser.add_argument(
        "--models", type=Path, default=None, help="model directory (default: the shipped config/models)"
    )
    parser.add_argument(
        "--train-bag",
        type=Path,
        default=None,
        help="train fresh models on this bag first (must not be the demo bag) instead of the shipped ones",
    )
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output directory")
    parser.add_argument("--rate", type=float, default=1.0, help="replay speed factor (default 1.0)")
    parser.add_argument("--namespace", default="/demo", help="namespace of the demo's nodes and topics")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")


def run(args: argparse.Namespace) -> int:
    from yieldpred_ros.demo_job import DemoOptions, run_demo

    return run_demo(
        DemoOptions(
            bag=args.bag,
            models=args.models,
            train_bag=args.train_bag,
            out=args.out,
            rate=args.rate,
            namespace=args.namespace,
            plots=not args.no_plots,
        )
    )
