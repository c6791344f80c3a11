"""Scoring predictions that were recorded from the live nodes (or produced by the offline
pipeline) against what the vehicles in the replay actually did.

Trajectory error is the paper's ED (eq. 15) between a prediction's geometric-centre points and
the vehicle's recorded positions at the same instants; the constant-velocity baseline
extrapolates the observed state at the prediction instant with constant speed and heading.
Only the most likely mode of each (vehicle, instant) is scored, as the rolling evaluation does.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from yieldpred_ros.core.tracks import ApproachTrack, YellowEpisode
from yieldpred_ros.core.types import IntentionEstimate, PredictedTrajectory

INTENTIONS_TYPE = "yieldpred_msgs/msg/IntentionArray"
TRAJECTORIES_TYPE = "yieldpred_msgs/msg/PredictedTrajectoryArray"


def read_recorded(bag: Path) -> tuple[list[IntentionEstimate], list[PredictedTrajectory]]:
    """Every intention and predicted trajectory in a bag recorded by ``yieldpred run --record``."""
    from rosbags.highlevel import AnyReader

    from yieldpred_ros import conversions
    from yieldpred_ros.data.typestore import yieldpred_typestore

    intentions: list[IntentionEstimate] = []
    trajectories: list[PredictedTrajectory] = []
    with AnyReader([Path(bag)], default_typestore=yieldpred_typestore()) as reader:
        wanted = [c for c in reader.connections if c.msgtype in (INTENTIONS_TYPE, TRAJECTORIES_TYPE)]
        for conn, _, raw in reader.messages(connections=wanted):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.msgtype == INTENTIONS_TYPE:
                intentions += conversions.intentions_from_msg(msg)[2]
            else:
                trajectories += conversions.trajectories_from_msg(msg)[1]
    return intentions, trajectories


def most_likely(predictions: Iterable[PredictedTrajectory]) -> dict[tuple[int, int], PredictedTrajectory]:
    """(vehicle, stamp in us) -> the mode with the highest probability."""
    best: dict[tuple[int, int], PredictedTrajectory] = {}
    for p in predictions:
        key = (p.vehicle_id, round(p.stamp_s * 1e6))
        if key not in best or p.probability > best[key].probability:
            best[key] = p
    return best


def _episode_windows(episodes: Sequence[YellowEpisode]) -> dict[int, list[tuple[float, float]]]:
    """Vehicle -> [from yellow onset until it passes the bar or stands in the queue)."""
    out: dict[int, list[tuple[float, float]]] = {}
    for ep in episodes:
        tr = ep.track
        t, d, v = tr.t, tr.f("distance_to_stop_bar_m"), tr.f("speed_mps")
        after = t >= ep.yellow_start_s - 1e-6
        done = after & ((d <= 0.0) | (v < 0.3))
        end = float(t[np.argmax(done)]) if done.any() else float(t[-1])
        out.setdefault(ep.vehicle_id, []).append((ep.yellow_start_s, end))
    return out


def _observed_heading(tr: ApproachTrack, row: int, fallback: float) -> float:
    """Direction of the last 0.5 s of motion (the baseline's constant heading); while standing,
    the predicted heading (it does not matter at zero speed)."""
    lo = max(0, row - 5)
    dx = float(tr.f("x_m")[row] - tr.f("x_m")[lo])
    dy = float(tr.f("y_m")[row] - tr.f("y_m")[lo])
    if math.hypot(dx, dy) > 0.05:
        return math.atan2(dy, dx)
    return fallback if math.isfinite(fallback) else 0.0


def score_trajectories(
    predictions: Iterable[PredictedTrajectory],
    track_of: Any,
    episodes: Sequence[YellowEpisode] = (),
) -> dict[str, Any]:
    """ADE/FDE of the most likely mode vs constant velocity, for every vehicle and for the
    yellow-light episode vehicles. ``track_of(vehicle_id, stamp_s) -> ApproachTrack | None``."""
    windows = _episode_windows(episodes)
    rows: list[tuple[float, float, float, float, bool, bool]] = []
    skipped = 0
    for (vid, _), p in most_likely(predictions).items():
        tr: ApproachTrack | None = track_of(vid, p.stamp_s)
        r0 = tr.index_at(p.stamp_s) if tr is not None else None
        n = len(p.t_s)
        if tr is None or r0 is None or r0 + n >= len(tr) or n == 0:
            skipped += 1
            continue
        fut = slice(r0 + 1, r0 + 1 + n)
        x, y = tr.f("x_m")[fut], tr.f("y_m")[fut]
        err = np.hypot(p.x_m - x, p.y_m - y)
        speed = float(tr.f("speed_mps")[r0])
        heading = _observed_heading(tr, r0, float(p.heading_rad[0]))
        ts = np.arange(1, n + 1) * p.dt_s
        x0, y0 = float(tr.f("x_m")[r0]), float(tr.f("y_m")[r0])
        cerr = np.hypot(x0 + speed * ts * math.cos(heading) - x, y0 + speed * ts * math.sin(heading) - y)
        if not (np.all(np.isfinite(err)) and np.all(np.isfinite(cerr))):
            skipped += 1
            continue
        in_episode = any(a - 1e-6 <= p.stamp_s < b for a, b in windows.get(vid, ()))
        rows.append(
            (float(err.mean()), float(cerr.mean()), float(err[-1]), float(cerr[-1]), in_episode, p.fallback)
        )

    def block(sel: list[tuple[float, float, float, float, bool, bool]]) -> dict[str, Any]:
        if not sel:
            nan = math.nan
            return {"ade_m": nan, "cv_ade_m": nan, "fde_m": nan, "cv_fde_m": nan, "n_predictions": 0}
        a = np.array([r[:4] for r in sel])
        return {
            "ade_m": float(a[:, 0].mean()),
            "cv_ade_m": float(a[:, 1].mean()),
            "fde_m": float(a[:, 2].mean()),
            "cv_fde_m": float(a[:, 3].mean()),
            "n_predictions": len(sel),
            "n_fallback": sum(1 for r in sel if r[5]),
        }

    return {
        "episodes": block([r for r in rows if r[4]]),
        "all_vehicles": block(rows),
        "n_unscored": skipped,
    }


def compare_intentions(a: Sequence[IntentionEstimate], b: Sequence[IntentionEstimate]) -> dict[str, Any]:
    """How closely two intention streams agree on the (vehicle, stamp) pairs both contain."""
    ia = {(e.vehicle_id, round(e.stamp_s * 1e6)): e for e in a}
    ib = {(e.vehicle_id, round(e.stamp_s * 1e6)): e for e in b}
    common = ia.keys() & ib.keys()
    diffs = [
        abs(ia[k].p_pass - ib[k].p_pass)
        for k in common
        if math.isfinite(ia[k].p_pass) and math.isfinite(ib[k].p_pass)
    ]
    same_none = sum(1 for k in common if not math.isfinite(ia[k].p_pass) and not math.isfinite(ib[k].p_pass))

    def identical(x: IntentionEstimate, y: IntentionEstimate) -> bool:
        if x.source != y.source:
            return False
        if not (math.isfinite(x.p_pass) and math.isfinite(y.p_pass)):
            return not math.isfinite(x.p_pass) and not math.isfinite(y.p_pass)
        return abs(x.p_pass - y.p_pass) <= 1e-9

    return {
        "n_a": len(ia),
        "n_b": len(ib),
        "n_common": len(common),
        "max_abs_p_pass_difference": max(diffs) if diffs else 0.0,
        "n_both_no_prediction": same_none,
        "n_disagreeing_source": sum(1 for k in common if ia[k].source != ib[k].source),
        "n_identical": sum(1 for k in common if identical(ia[k], ib[k])),
    }


def compare_trajectories(
    a: Iterable[PredictedTrajectory], b: Iterable[PredictedTrajectory], tol_m: float = 0.01
) -> dict[str, Any]:
    """Agreement of two prediction streams on the (vehicle, stamp, mode) triples both contain."""

    def index(ps: Iterable[PredictedTrajectory]) -> dict[tuple[int, int, int], PredictedTrajectory]:
        return {(p.vehicle_id, round(p.stamp_s * 1e6), int(p.mode)): p for p in ps}

    ia, ib = index(a), index(b)
    common = sorted(ia.keys() & ib.keys())
    dev = []
    for k in common:
        pa, pb = ia[k], ib[k]
        if len(pa.x_m) == len(pb.x_m):
            dev.append(float(np.max(np.hypot(pa.x_m - pb.x_m, pa.y_m - pb.y_m))))
    within = sum(1 for d in dev if d <= tol_m)
    return {
        "n_a": len(ia),
        "n_b": len(ib),
        "n_common": len(common),
        "n_within_tolerance": within,
        "tolerance_m": tol_m,
        "median_max_deviation_m": float(np.median(dev)) if dev else math.nan,
    }
