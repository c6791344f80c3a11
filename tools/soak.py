#!/usr/bin/env python3
"""Soak run of the default `yieldpred run` (not a test; issue 13's real-time targets).

Starts `yieldpred run` (all three nodes in the default process layout: the trajectory node in a
child process with its pool workers; or `--one-process`) in its own process, publishes
`--vehicles` synthetic vehicles (all on a yellow approach: both modes every cycle, the worst
case) at 10 Hz over Fast DDS for `--minutes`, and reports per minute and overall: tracked
objects -> intentions latency (p50/p99), tracked objects -> trajectories latency (p99),
intention frames lost, the share of fallback trajectories, and the resident memory of the
`yieldpred run` process and its children (growth from the end of the first minute to the end).
The targets of issue 13 are printed beside each figure.

    .venv/bin/python tools/soak.py --minutes 30 --vehicles 200 [--one-process] [--workers N] [--out soak.json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tools"))

TARGETS = {"intentions_p99_ms": 50.0, "trajectories_p99_s": 1.0, "fallback_share": 0.01, "rss_growth": 0.05}


def _tree(pid: int) -> list[int]:
    """pid and all its descendants (the trajectory node's process and its pool workers)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        for task in Path(f"/proc/{p}/task").glob("*"):
            with contextlib.suppress(OSError):
                todo += [int(c) for c in (task / "children").read_text().split()]
    return out


def _rss_mb(pid: int) -> float:
    """Resident memory of ``pid`` and its descendants [MB]."""
    total = 0.0
    for p in _tree(pid):
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += float(line.split()[1]) / 1024.0
        except OSError:
            pass
    return total if total > 0 else float("nan")


def _p(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def soak(
    minutes: float, n: int, models: Path, isolate: bool, workers: int | None = None
) -> dict[str, object]:
    import rclpy
    from bench_nodes import _map, _spat, _traffic
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.utilities import try_shutdown

    from yieldpred_ros import conversions
    from yieldpred_ros.ros import qos, topics

    ns = f"/soak{os.getpid() % 1000}"
    cmd = [sys.executable, "-m", "yieldpred_ros.cli", "run", "--namespace", ns, "--models", str(models)]
    if not isolate:
        cmd += ["--one-process"]
    if workers is not None:
        cmd += ["--ros-args", "-p", f"workers:={workers}"]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stderr=subprocess.DEVNULL)
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("soak", namespace=ns, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    t = conversions.rclpy_namespace()
    sent: dict[int, float] = {}
    sent_traj: dict[int, float] = {}
    minute: dict[str, list[float]] = {"int": [], "traj": []}
    counts = {"trajectories": 0, "fallbacks": 0}

    def on_intentions(msg) -> None:  # type: ignore[no-untyped-def]
        key = round(conversions.time_from_msg(msg.header.stamp) * 1e3)
        if key in sent:
            minute["int"].append(time.perf_counter() - sent.pop(key))

    def on_trajectories(msg) -> None:  # type: ignore[no-untyped-def]
        key = round(conversions.time_from_msg(msg.header.stamp) * 1e3)
        sent_at = sent_traj.pop(key, None)
        if sent_at is not None:
            minute["traj"].append(time.perf_counter() - sent_at)
        counts["trajectories"] += len(msg.trajectories)
        counts["fallbacks"] += sum(1 for p in msg.trajectories if p.fallback)

    node.create_subscription(t.IntentionArray, topics.INTENTIONS, on_intentions, qos.INTENTIONS_QOS)
    node.create_subscription(
        t.PredictedTrajectoryArray, topics.PREDICTED_TRAJECTORIES, on_trajectories, qos.TRAJECTORIES_QOS
    )
    pub = node.create_publisher(t.TrackedObjectArray, topics.TRACKED_OBJECTS, qos.TRACKED_OBJECTS_QOS)
    node.create_publisher(t.IntersectionMap, topics.INTERSECTION_MAP, qos.MAP_QOS).publish(
        conversions.map_to_msg(_map(), t)
    )
    spat = node.create_publisher(t.SignalPhaseAndTiming, topics.SPAT, qos.SPAT_QOS)
    rows: list[dict[str, float]] = []
    sent_total = lost = 0
    try:
        end = time.monotonic() + 60
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        # stamps on the wall clock, as a live tracker's: the nodes judge input ages against it
        stamp, warm = round(time.time(), 1), 20.0
        t0 = time.perf_counter()
        next_t, next_minute = t0, t0 + warm + 60.0
        stop = t0 + warm + 60.0 * minutes
        while time.perf_counter() < stop:
            stamp = round(max(stamp + 0.1, time.time()), 1)
            spat.publish(conversions.spat_to_msg(_spat(stamp), t))
            msg = conversions.tracked_frame_to_msg(_traffic(stamp, n), t)
            if time.perf_counter() > t0 + warm:
                now = time.perf_counter()
                sent[round(stamp * 1e3)] = now
                sent_traj[round(stamp * 1e3)] = now
                sent_total += 1
            pub.publish(msg)
            next_t += 0.1
            while time.perf_counter() < next_t:
                ex.spin_once(timeout_sec=max(0.0, next_t - time.perf_counter()))
            if time.perf_counter() >= next_minute:
                old = [k for k, v in sent.items() if time.perf_counter() - v > 5.0]
                lost += len(old)
                for k in old:
                    del sent[k]
                sent_traj.clear()  # only every 5th frame starts a cycle; the rest never get one
                row = {
                    "minute": len(rows) + 1,
                    "intentions_p50_ms": 1e3 * _p(minute["int"], 0.5),
                    "intentions_p99_ms": 1e3 * _p(minute["int"], 0.99),
                    "trajectories_p99_s": _p(minute["traj"], 0.99),
                    "trajectory_cycles": float(len(minute["traj"])),
                    "rss_mb": _rss_mb(proc.pid),
                }
                rows.append(row)
                print(json.dumps(row), flush=True)
                minute = {"int": [], "traj": []}
                next_minute += 60.0
        end = time.perf_counter() + 5.0
        while sent and time.perf_counter() < end:
            ex.spin_once(timeout_sec=0.05)
        lost += len(sent)
    finally:
        node.destroy_node()
        try_shutdown(context=ctx)
        proc.terminate()
        proc.wait(timeout=30)
    rss = [r["rss_mb"] for r in rows]
    growth = (rss[-1] - rss[0]) / rss[0] if len(rss) >= 2 and rss[0] > 0 else float("nan")
    share = counts["fallbacks"] / counts["trajectories"] if counts["trajectories"] else float("nan")
    return {
        "vehicles": n,
        "minutes": minutes,
        "layout": "default (trajectory node in its own process)" if isolate else "--one-process",
        "workers": workers if workers is not None else "parameter default",
        "frames_sent": sent_total,
        "intention_frames_lost": lost,
        "intentions_p99_ms_worst_minute": max((r["intentions_p99_ms"] for r in rows), default=float("nan")),
        "trajectories_p99_s_worst_minute": max((r["trajectories_p99_s"] for r in rows), default=float("nan")),
        "fallback_share": share,
        "rss_growth": growth,
        "targets": TARGETS,
        "per_minute": rows,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=30.0, help="measured minutes (after 20 s of warm-up)")
    ap.add_argument("--vehicles", type=int, default=200)
    ap.add_argument("--models", type=Path, default=REPO / "config" / "models", help="model directory")
    ap.add_argument(
        "--one-process",
        action="store_true",
        help="`yieldpred run --one-process` instead of the default layout",
    )
    ap.add_argument("--workers", type=int, default=None, help="the trajectory node's workers parameter")
    ap.add_argument("--out", type=Path, default=None, help="also write the summary as JSON here")
    args = ap.parse_args()
    if not (args.minutes >= 1.0 and args.vehicles >= 1):
        print("soak: --minutes must be >= 1 and --vehicles >= 1", file=sys.stderr)
        return 1
    result = soak(args.minutes, args.vehicles, args.models, not args.one_process, args.workers)
    summary = {k: v for k, v in result.items() if k != "per_minute"}
    print(json.dumps(summary, indent=1))
    if args.out is not None:
        args.out.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
