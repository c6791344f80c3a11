"""`yieldpred simulate`: run the SUMO Lankershim-like corridor and write NGSIM-shaped files."""

from __future__ import annotations

import argparse
from pathlib import Path

from yieldpred_ros.commands import add_quiet


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.epilog = (
        "Writes OUT/trajectories.csv (NGSIM trajectory columns, US units, front-bumper position), "
        "OUT/signals.csv (one row per G/Y/R change per intersection, direction and movement), "
        "OUT/map.yaml (stop bars in the trajectories' Local frame) and OUT/drivers.csv (each "
        "simulated driver's class and SUMO parameters, red runner or not: what no tracker sees, "
        "for analysis; convert does not read it). The files appear only once the "
        "run is complete. With --tracker-noise other than none, trajectories.csv is what that kind "
        "of roadside tracker would report (noisy kinematics, dropped frames, short id switches, "
        "false objects; figures in yieldpred_ros/sumo/output.py) and "
        "OUT/trajectories_truth.csv the clean trajectories, same format, as ground truth. "
        "Example: yieldpred simulate --out out/sim --minutes 30 --seed 1"
    )
    parser.add_argument("--out", type=Path, required=True, help="output directory (created)")
    parser.add_argument(
        "--minutes",
        type=float,
        default=30.0,
        help="simulated minutes to record after the warm-up (default: %(default)s)",
    )
    parser.add_argument(
        "--corridor",
        choices=("lankershim", "other"),  # sumo.corridor.CORRIDOR_NAMES (not imported for --help)
        default="lankershim",
        help="which corridor: the Lankershim-like one (default) or one of other geometry and signal "
        "timing, to check models on a corridor they were not trained on",
    )
    parser.add_argument(
        "--seed", type=int, default=1, help="seed of demand, drivers and SUMO (default: %(default)s)"
    )
    parser.add_argument(
        "--demand-vph",
        type=float,
        default=None,
        help="arrivals per hour per direction at each end of the arterial (default: 1250 on "
        "lankershim's three lanes, 850 on the other corridor's two)",
    )
    parser.add_argument(
        "--warmup-s",
        type=float,
        default=180.0,
        help="simulated seconds before recording starts (default: %(default)s)",
    )
    parser.add_argument(
        "--tracker-noise",
        choices=("none", "ngsim", "rsu-lidar", "rsu-camera"),
        default="none",
        help="what the written trajectories look like to a tracker (default: %(default)s = the clean truth)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace the simulation output files already in --out (only those)",
    )
    # deprecated spelling of --force, kept working but hidden
    parser.add_argument("--overwrite", action="store_true", dest="force", help=argparse.SUPPRESS)
    add_quiet(parser, "no progress bar")


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from yieldpred_ros.core.errors import ConfigError
    from yieldpred_ros.sumo.corridor import corridor_config, simulate_corridor

    if not 0.0 <= args.warmup_s <= 3600.0:
        raise ConfigError(f"--warmup-s must be in [0, 3600] s, got {args.warmup_s:g}")
    config = replace(corridor_config(args.corridor), warmup_s=float(args.warmup_s))
    if args.demand_vph is not None:
        config = replace(config, demand=replace(config.demand, arterial_vph=float(args.demand_vph)))
    summary = simulate_corridor(
        args.out,
        minutes=args.minutes,
        seed=args.seed,
        config=config,
        overwrite=args.force,
        progress=not args.quiet,
        tracker_noise=args.tracker_noise,
    )
    print(summary.describe())
    return 0
