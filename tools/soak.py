#!/usr/bin/env python3
"""Soak run of the default `yieldpred run` (not a test; issue 13's real-time targets).

Starts `yieldpred run` (all three nodes in the default process layout: the trajectory node in a
child process with its pool workers; or `--one-process`) in its own process, publishes
`--vehicles` synthetic vehicles (all on a yellow approach: both modes every cycle, the worst
case) at 10 Hz over Fast DDS for `--minutes`, and reports per minute and overall: tracked
objects -> intentions latency (p50/p99), tracked objects -> trajectories latency (p99),
intention frames lost, the share of fallback trajectories, and the resident memory of the
`yieldpred run` process and its children (growth from the end of the first minute to the end).
The targets of issue 13 are printed beside each figure. ``--approaches 4`` spreads the vehicles
over an intersection's four approaches (12 lanes instead of 3), ``--flow`` makes them move at their
reported speed, and ``--bag BAG`` replays a replay bag's traffic and signals instead (e.g. a
`simulate --demand-vph 2500` corridor: real signal cycles, drivers that stop or go).

    .venv/bin/python tools/soak.py --minutes 30 --vehicles 200 [--one-process] [--workers N] [--out soak.json]
    .venv/bin/python tools/soak.py --minutes 30 --bag BAG [--out soak.json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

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


def _plain(value: Any) -> Any:
    """``value`` with NaN (a figure that could not be measured) as null: strict JSON."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _p(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


SPACING_M = 1000.0
"""Distance between the intersections of a multi-intersection soak (each bench_nodes' one)."""


FLOW_SPEED_MPS = 12.0
"""Speed of the ``flow`` traffic [m/s]."""
FLOW_SPAN_M = (-150.0, 20.0)
"""Where the ``flow`` traffic runs along its approach: 150 m upstream to 20 m past the bar [m]."""


def _flow(stamp: float, n: int):  # type: ignore[no-untyped-def]
    """n cars on bench_nodes' eastbound approach, three lanes, evenly spaced per lane, moving at
    ``FLOW_SPEED_MPS`` (positions advance at the reported speed); a car 20 m past the bar
    starts again 150 m upstream as a new object (a new id), so the count stays n."""
    from yieldpred_ros.core.types import TrackedObject, TrackedObjectFrame

    lo, hi = FLOW_SPAN_M
    span = hi - lo
    objs = []
    per_lane = [(n + 2 - lane) // 3 for lane in range(3)]
    for lane in range(3):
        gap = span / max(per_lane[lane], 1)
        for j in range(per_lane[lane]):
            run = lane * gap / 3.0 + j * gap + FLOW_SPEED_MPS * stamp  # distance travelled
            lap, pos = divmod(run, span)
            oid = 1 + lane + 3 * j + 3 * 10_000 * (int(lap) % 1000)
            x = lo + pos - 2.25  # centre of a 4.5 m car
            objs.append(TrackedObject(oid, x, 3.6 - 3.6 * lane, 0.0, FLOW_SPEED_MPS, 0.0, 4.5, 1.8))
    return TrackedObjectFrame(stamp, tuple(objs))


def _scene(k: int, approaches: int = 1, flow: bool = False):  # type: ignore[no-untyped-def]
    """(map, spat(stamp) -> snapshots, traffic(stamp, n) -> frame) for ``k`` copies of
    bench_nodes' intersection ``SPACING_M`` apart, the vehicles split evenly between them.

    ``approaches`` 1: bench_nodes' scene, every vehicle on the eastbound approach's three lanes
    (200 vehicles are 67 a lane on 150 m: ~2.2 m apart, overlapping; the worst case for the
    pool, which gives each lane to one worker). 4: the same approach turned by 90, 180 and 270
    degrees about a centre 10 m past its bar (EB, NB, WB, SB through), the vehicles split
    evenly (50 each at 200: ~8.5 m apart, 12 lanes). Every signal group shows yellow either way
    (both modes for every vehicle: not a real signal plan, the worst case for the solver).

    ``flow`` True: the cars move at their reported 12 m/s (``_flow``). False (the default, as in
    every soak row so far): bench_nodes' traffic, which reports 12 m/s but advances 1 m/s and
    jumps back 2 m every 2 s. One predictor's 200-vehicle cycle costs about the same on both
    (the mode solves need 7-10 Gauss-Newton iterations either way: under a yellow that never
    ends, the vehicles follow neither hypothesis, so no warm start fits)."""
    import dataclasses

    from bench_nodes import _map, _spat, _traffic

    from yieldpred_ros.core.geometry import IntersectionMap
    from yieldpred_ros.core.types import TrackedObjectFrame, signal_group_for

    if approaches not in (1, 4):
        raise SystemExit("soak: --approaches must be 1 or 4")
    base = _map().approaches[0]
    cx = 10.0  # the turns' centre: (cx, 0), 10 m past the eastbound bar

    def turn(x: float, y: float, q: int) -> tuple[float, float]:
        c, s_ = round(math.cos(q * math.pi / 2)), round(math.sin(q * math.pi / 2))
        return cx + c * (x - cx) - s_ * y, c * y + s_ * (x - cx)

    aps = []
    for i in range(k):
        for q in range(approaches):
            bar = tuple(turn(x, y, q) for x, y in base.stop_bar)
            bar = tuple((x + SPACING_M * i, y) for x, y in bar)
            aps.append(dataclasses.replace(base, intersection_id=i + 1, direction=1 + q, stop_bar=bar,
                                           signal_group=signal_group_for(1 + q, 1)))  # fmt: skip

    def spat(stamp: float) -> list[object]:
        one = _spat(stamp)
        moves = tuple(
            dataclasses.replace(one.movements[0], signal_group=signal_group_for(1 + q, 1))
            for q in range(approaches)
        )
        return [dataclasses.replace(one, intersection_id=i + 1, movements=moves) for i in range(k)]

    def traffic(stamp: float, n: int) -> TrackedObjectFrame:
        objs = []
        groups = k * approaches
        for g in range(groups):
            i, q = divmod(g, approaches)
            cars = (_flow if flow else _traffic)(stamp, n // groups + (1 if g < n % groups else 0))
            for o in cars.objects:
                x, y = turn(o.x_m, o.y_m, q)
                objs.append(
                    dataclasses.replace(
                        o, object_id=o.object_id + 100_000_000 * g, x_m=x + SPACING_M * i, y_m=y,
                        heading_rad=o.heading_rad + q * math.pi / 2,
                    )
                )  # fmt: skip
        return TrackedObjectFrame(stamp, tuple(objs))

    return IntersectionMap(tuple(aps)), spat, traffic


def _bag_scene(path: Path):  # type: ignore[no-untyped-def]
    """(map, spat(stamp), traffic(stamp, n)) replaying a replay bag's tracked objects and SPaT
    frame by frame, re-stamped to the soak's wall-clock stamps (SPaT times are relative to their
    snapshot, so they stay right); ``n`` is ignored: the bag's traffic is what it is. After its
    last frame the bag starts again (its vehicles jump back; a long enough bag avoids that)."""
    import dataclasses

    from yieldpred_ros.data.bagio import open_replay

    replay = open_replay(path)
    def frames():  # type: ignore[no-untyped-def]
        while True:  # the bag again after its last frame
            yield from replay.frames()

    it = frames()
    current: list[object] = []  # [frame, spat by intersection] of the frame being sent

    def spat(stamp: float) -> list[object]:
        current[:] = next(it)
        return [dataclasses.replace(sp, stamp_s=stamp) for sp in current[1].values()]  # type: ignore[attr-defined]

    def traffic(stamp: float, n: int) -> object:
        return dataclasses.replace(current[0], stamp_s=stamp)  # type: ignore[call-overload]

    return replay.map, spat, traffic


_PHASES = ("traj_loop_ms", "traj_lambda_ms", "traj_uncertainty_ms", "traj_pool_wait_ms", "traj_publish_ms")


def soak(
    minutes: float,
    n: int,
    models: Path,
    isolate: bool,
    workers: int | None = None,
    intersections: int = 1,
    max_vehicles: int | None = None,
    extra_params: list[str] | None = None,
    approaches: int = 1,
    bag: Path | None = None,
    flow: bool = False,
) -> dict[str, object]:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.utilities import try_shutdown

    from yieldpred_ros import conversions
    from yieldpred_ros.ros import qos, topics

    ns = f"/soak{os.getpid() % 1000}"
    cmd = [sys.executable, "-m", "yieldpred_ros.cli", "run", "--namespace", ns, "--models", str(models)]
    if not isolate:
        cmd += ["--one-process"]
    params = [("workers", workers), ("max_vehicles", max_vehicles)]
    if any(v is not None for _, v in params) or extra_params:
        cmd += ["--ros-args"]
        for name, value in params:
            cmd += ["-p", f"{name}:={value}"] if value is not None else []
        for item in extra_params or []:
            cmd += ["-p", item]
    the_map, spats, traffic = _bag_scene(bag) if bag is not None else _scene(intersections, approaches, flow)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stderr=subprocess.DEVNULL)
    ctx = Context()
    rclpy.init(args=[], context=ctx)  # not sys.argv: --param NAME:=VALUE is not a ROS remap
    node = rclpy.create_node("soak", namespace=ns, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    t = conversions.rclpy_namespace()
    sent: dict[int, float] = {}
    sent_traj: dict[int, float] = {}
    missed: list[float] = []  # when (s into the measured run) a slot got no trajectories
    minute: dict[str, list[float]] = {"int": [], "traj": []}
    counts = {"trajectories": 0, "fallbacks": 0}

    # Both subscriptions are raw (serialised bytes) and read only what is measured: this process
    # also publishes the 10 Hz input, and deserialising a 340-trajectory array into rclpy
    # objects (~40 ms) would delay its own publishing and the intention callbacks it times.
    def on_intentions(data: bytes) -> None:
        key = round(conversions.header_stamp_from_cdr(data) * 1e3)
        if key in sent:
            minute["int"].append(time.perf_counter() - sent.pop(key))

    def on_trajectories(data: bytes) -> None:
        arrived = time.perf_counter()
        key = round(conversions.header_stamp_from_cdr(data) * 1e3)
        sent_at = sent_traj.pop(key, None)
        if sent_at is not None:
            minute["traj"].append(arrived - sent_at)
        n, n_fallback = conversions.trajectory_counts_from_cdr(data)
        counts["trajectories"] += n
        counts["fallbacks"] += n_fallback

    # what the trajectory node says about itself, 1 Hz: its longest cycle (wall time of one
    # predict, over the node's last 200 cycles), the phases of the last cycle (vehicle loop,
    # lambda updates, covariances, waiting for the pool, publishing; sampled once a second)
    # and its input ages' maximum over the last second, so a latency tail can be traced
    from diagnostic_msgs.msg import DiagnosticArray

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if not status.name.endswith("trajectory"):
                continue
            for kv in status.values:
                key = {
                    "trajectory max [ms]": "traj_cycle_ms",
                    "predictor loop_ms": "traj_loop_ms",
                    "predictor lambda_ms": "traj_lambda_ms",
                    "predictor uncertainty_ms": "traj_uncertainty_ms",
                    "predictor pool_wait_ms": "traj_pool_wait_ms",
                    "publishing last cycle [ms]": "traj_publish_ms",
                }.get(kv.key)
                if key is None and kv.key.startswith("input age") and kv.key.endswith("max [s]"):
                    key = "traj_input_age_s"
                if key is not None:
                    with contextlib.suppress(ValueError):
                        minute.setdefault(key, []).append(float(kv.value))

    node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_diagnostics, qos.DIAGNOSTICS_QOS)
    node.create_subscription(t.IntentionArray, topics.INTENTIONS, on_intentions, qos.INTENTIONS_QOS, raw=True)
    node.create_subscription(
        t.PredictedTrajectoryArray,
        topics.PREDICTED_TRAJECTORIES,
        on_trajectories,
        qos.TRAJECTORIES_QOS,
        raw=True,
    )
    pub = node.create_publisher(t.TrackedObjectArray, topics.TRACKED_OBJECTS, qos.TRACKED_OBJECTS_QOS)
    node.create_publisher(t.IntersectionMap, topics.INTERSECTION_MAP, qos.MAP_QOS).publish(
        conversions.map_to_msg(the_map, t)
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
        next_t, next_minute = t0, math.inf
        stop = t0 + warm + 60.0 * minutes + 1.0  # set again when measuring starts
        measuring, start = False, t0 + warm
        while time.perf_counter() < stop:
            stamp = round(max(stamp + 0.1, time.time()), 1)
            if not measuring and time.perf_counter() > t0 + warm and round(stamp * 1e3) % 500 == 0:
                # measure from a slot's first frame: a slot begun in the warm-up is not counted
                # as missing from the first minute, and its figures are not the warm-up's
                measuring, start = True, time.perf_counter()
                next_minute, stop = start + 60.0, start + 60.0 * minutes
                minute = {"int": [], "traj": []}
            for snapshot in spats(stamp):
                spat.publish(conversions.spat_to_msg(snapshot, t))
            frame = traffic(stamp, n)
            minute.setdefault("objects", []).append(float(len(frame.objects)))
            msg = conversions.tracked_frame_to_msg(frame, t)
            if measuring:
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
                # only every 5th frame starts a cycle, the rest never get one: forget frames
                # older than 5 s, not all (a cycle whose answer comes after the minute's end
                # counts in the next minute, as it did not before: one per minute went missing)
                for k in [k for k, v in sent_traj.items() if time.perf_counter() - v > 5.0]:
                    if k % 500 == 0:  # a slot's first frame never answered: a missed cycle
                        missed.append(round(sent_traj[k] - start, 1))
                    del sent_traj[k]
                row = {
                    "minute": len(rows) + 1,
                    "intentions_p50_ms": 1e3 * _p(minute["int"], 0.5),
                    "intentions_p99_ms": 1e3 * _p(minute["int"], 0.99),
                    "trajectories_p99_s": _p(minute["traj"], 0.99),
                    "trajectory_cycles": float(len(minute["traj"])),
                    "objects_per_frame_median": _p(minute.get("objects", []), 0.5),
                    "objects_per_frame_max": max(minute.get("objects", []), default=float("nan")),
                    "trajectory_cycle_max_ms": max(minute.get("traj_cycle_ms", []), default=float("nan")),
                    **{
                        f"trajectory_{k[5:]}_max": max(minute.get(k, []), default=float("nan"))
                        for k in _PHASES
                    },
                    "trajectory_input_age_max_s": max(
                        minute.get("traj_input_age_s", []), default=float("nan")
                    ),
                    "rss_mb": _rss_mb(proc.pid),
                }
                rows.append(row)
                print(json.dumps(_plain(row), allow_nan=False), flush=True)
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
        "vehicles": n if bag is None else "the bag's (objects_per_frame_* per minute)",
        "minutes": minutes,
        "layout": "default (trajectory node in its own process)" if isolate else "--one-process",
        "workers": workers if workers is not None else "parameter default",
        "intersections": intersections,
        "approaches": approaches,
        "bag": str(bag) if bag is not None else None,
        "flow": flow,
        "max_vehicles": max_vehicles if max_vehicles is not None else "parameter default",
        "params": list(extra_params or []),
        "frames_sent": sent_total,
        "intention_frames_lost": lost,
        "intentions_p99_ms_worst_minute": max((r["intentions_p99_ms"] for r in rows), default=float("nan")),
        "trajectories_p99_s_worst_minute": max((r["trajectories_p99_s"] for r in rows), default=float("nan")),
        "fallback_share": share,
        "rss_growth": growth,
        "missed_cycles_at_s": missed,
        "targets": TARGETS,
        "per_minute": rows,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--minutes", type=float, default=30.0,
        help="measured minutes (after 20 s of warm-up, from the next 0.5 s slot boundary)",
    )  # fmt: skip
    ap.add_argument("--vehicles", type=int, default=200)
    ap.add_argument("--models", type=Path, default=REPO / "config" / "models", help="model directory")
    ap.add_argument(
        "--one-process",
        action="store_true",
        help="`yieldpred run --one-process` instead of the default layout",
    )
    ap.add_argument("--workers", type=int, default=None, help="the trajectory node's workers parameter")
    ap.add_argument(
        "--intersections",
        type=int,
        default=1,
        help=f"copies of the intersection, {SPACING_M:g} m apart, sharing --vehicles (e.g. 600 over 4)",
    )
    ap.add_argument(
        "--approaches",
        type=int,
        default=1,
        choices=(1, 4),
        help="1: every vehicle on one approach's 3 lanes (overlapping at 200: the pool's worst case); "
        "4: split over the 4 approaches of each intersection (12 lanes, ~8.5 m apart at 200)",
    )
    ap.add_argument(
        "--max-vehicles", type=int, default=None, help="the trajectory node's max_vehicles parameter"
    )
    ap.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="a node parameter for `yieldpred run --ros-args -p` (repeatable), e.g. cycle_budget_s:=0.35",
    )
    ap.add_argument(
        "--flow",
        action="store_true",
        help="synthetic cars that move at their reported speed (default: bench_nodes' scene, whose "
        "positions advance 1 m/s while they report 12 m/s)",
    )
    ap.add_argument(
        "--bag",
        type=Path,
        default=None,
        help="replay this bag's tracked objects and SPaT (re-stamped to the wall clock) instead of "
        "the synthetic scene; --vehicles, --intersections and --approaches are then ignored",
    )
    ap.add_argument("--out", type=Path, default=None, help="also write the summary as JSON here")
    args = ap.parse_args()
    bad = [p for p in args.param if ":=" not in p]
    if bad:
        print(f"soak: --param {bad[0]!r} is not NAME:=VALUE", file=sys.stderr)
        return 1
    if not (args.minutes >= 1.0 and args.vehicles >= 1):
        print("soak: --minutes must be >= 1 and --vehicles >= 1", file=sys.stderr)
        return 1
    result = soak(
        args.minutes,
        args.vehicles,
        args.models,
        not args.one_process,
        args.workers,
        args.intersections,
        args.max_vehicles,
        args.param,
        args.approaches,
        args.bag,
        args.flow,
    )
    summary = {k: v for k, v in result.items() if k != "per_minute"}
    print(json.dumps(_plain(summary), indent=1, allow_nan=False))
    if args.out is not None:
        args.out.write_text(json.dumps(_plain(result), indent=1, allow_nan=False) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
