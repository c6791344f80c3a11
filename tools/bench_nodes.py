#!/usr/bin/env python3
"""Benchmark the ROS layer on synthetic traffic (not a test).

1. End-to-end latency, tracked objects published -> intentions received, p50/p99, with the
   perception-input and intention nodes running in their own process (`yieldpred run`) over
   Fast DDS, at 10 Hz with each vehicle count of --vehicles.
2. Trajectory cycle time for --trajectory-vehicles vehicles (core predictor, in-process), when
   the trajectory predictor and weights exist.

    .venv/bin/python tools/bench_nodes.py --vehicles 50 200 --seconds 10
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def _traffic(stamp: float, n: int):  # type: ignore[no-untyped-def]
    """n cars on the eastbound approach of MAP, 7 m apart over three lanes, moving at 12 m/s."""
    from yieldpred_ros.core.types import TrackedObject, TrackedObjectFrame

    objs = []
    for k in range(n):
        lane = k % 3
        x = -8.0 - 7.0 * (k // 3) * (150.0 / max(1.0, 7.0 * (n // 3 + 1))) + (stamp % 2.0)
        objs.append(TrackedObject(k + 1, x, 3.6 - 3.6 * lane, 0.0, 12.0, -0.5, 4.5, 1.8))
    return TrackedObjectFrame(stamp, tuple(objs))


def _map():  # type: ignore[no-untyped-def]
    from yieldpred_ros.core.geometry import Approach, IntersectionMap

    return IntersectionMap((Approach(1, 1, 1, ((0.0, 5.4), (0.0, -5.4)), 15.6, upstream_length_m=200.0),))


def _spat(stamp: float):  # type: ignore[no-untyped-def]
    from yieldpred_ros.core.types import MovementState, PhaseState, SpatSnapshot

    return SpatSnapshot(stamp, 1, (MovementState(11, PhaseState.PROTECTED_CLEARANCE, 1.0, 2.5, 2.5),))


def _model_dir(given: Path | None) -> Path:
    if given is not None:
        return given
    from yieldpred_ros.core.intention import IntentionTrainingConfig, save_model, train_intention
    from yieldpred_ros.core.intention.synthetic import SyntheticConfig, synthetic_episodes

    out = Path(tempfile.mkdtemp(prefix="bench_models_"))
    model = train_intention(
        synthetic_episodes(SyntheticConfig(n_vehicles=150, seed=5)), IntentionTrainingConfig()
    )
    save_model(model, out / "intention.json")
    return out


def latency(n: int, seconds: float, models: Path) -> dict[str, float]:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.utilities import try_shutdown

    from yieldpred_ros import conversions
    from yieldpred_ros.ros import qos, topics

    ns = f"/bench{os.getpid() % 1000}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "yieldpred_ros.cli", "run", "--nodes", "perception", "intention",
         "--namespace", ns, "--models", str(models)],
        cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)}, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bench", namespace=ns, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    t = conversions.rclpy_namespace()
    sent: dict[int, float] = {}
    lat: list[float] = []

    def on_intentions(msg) -> None:  # type: ignore[no-untyped-def]
        key = round(conversions.time_from_msg(msg.header.stamp) * 1e3)
        if key in sent:
            lat.append(time.perf_counter() - sent.pop(key))

    node.create_subscription(t.IntentionArray, topics.INTENTIONS, on_intentions, qos.INTENTIONS_QOS)
    pub = node.create_publisher(t.TrackedObjectArray, topics.TRACKED_OBJECTS, qos.TRACKED_OBJECTS_QOS)
    node.create_publisher(t.IntersectionMap, topics.INTERSECTION_MAP, qos.MAP_QOS).publish(
        conversions.map_to_msg(_map(), t)
    )
    spat = node.create_publisher(t.SignalPhaseAndTiming, topics.SPAT, qos.SPAT_QOS)
    try:
        end = time.monotonic() + 30
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        stamp, warm = 1000.0, 2.0
        next_t = time.perf_counter()
        stop = time.perf_counter() + seconds + warm
        while time.perf_counter() < stop:
            stamp += 0.1
            spat.publish(conversions.spat_to_msg(_spat(stamp), t))
            msg = conversions.tracked_frame_to_msg(_traffic(stamp, n), t)
            if time.perf_counter() > stop - seconds:  # after warm-up
                sent[round(stamp * 1e3)] = time.perf_counter()
            pub.publish(msg)
            next_t += 0.1
            while time.perf_counter() < next_t:
                ex.spin_once(timeout_sec=max(0.0, next_t - time.perf_counter()))
        end = time.perf_counter() + 2.0
        while sent and time.perf_counter() < end:
            ex.spin_once(timeout_sec=0.05)
    finally:
        node.destroy_node()
        try_shutdown(context=ctx)
        proc.terminate()
        proc.wait(timeout=20)
    lat.sort()
    if not lat:
        return {"vehicles": n, "frames": 0}
    p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
    return {
        "vehicles": n,
        "frames": len(lat),
        "lost": len(sent),
        "p50_ms": 1e3 * statistics.median(lat),
        "p99_ms": 1e3 * p99,
        "max_ms": 1e3 * lat[-1],
    }


def trajectory_cycle(n: int, models: Path | None, cycles: int) -> dict[str, object]:
    import importlib

    api = importlib.import_module("yieldpred_ros.core.trajectory")
    weights = (models or REPO / "config" / "models") / "trajectory.json"
    if not hasattr(api, "TrajectoryPredictor") or not weights.is_file():
        return {"skipped": f"needs core.trajectory.TrajectoryPredictor and {weights}"}
    from yieldpred_ros.core.association import ApproachAssociator

    assoc = ApproachAssociator(_map())
    pred = api.TrajectoryPredictor(api.TrajectoryWeights.load(weights), _map(), api.PredictorConfig())
    times = []
    for k in range(cycles * 5):
        stamp = 1000.0 + 0.1 * k
        states = assoc.associate(_traffic(stamp, n), {1: _spat(stamp)}).states
        pred.observe(states)
        if k % 5 == 4:
            t0 = time.perf_counter()
            pred.predict(states, {}, stamp)
            times.append(time.perf_counter() - t0)
    return {
        "vehicles": n,
        "cycles": len(times),
        "median_ms": 1e3 * statistics.median(times),
        "max_ms": 1e3 * max(times),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--vehicles", type=int, nargs="+", default=[50, 200], help="vehicle counts for the latency run"
    )
    ap.add_argument("--seconds", type=float, default=10.0, help="measured seconds per vehicle count (10 Hz)")
    ap.add_argument("--models", type=Path, default=None, help="model dir (default: train a synthetic one)")
    ap.add_argument("--trajectory-vehicles", type=int, default=200)
    ap.add_argument("--trajectory-cycles", type=int, default=5)
    ap.add_argument("--out", type=Path, default=None, help="also write the figures as JSON here")
    args = ap.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    models = _model_dir(args.models)
    results: dict[str, object] = {"latency": [latency(n, args.seconds, models) for n in args.vehicles]}
    results["trajectory_cycle"] = trajectory_cycle(
        args.trajectory_vehicles, args.models, args.trajectory_cycles
    )
    print(json.dumps(results, indent=2))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
