"""Rolling-horizon evaluation of the trajectory stage exactly as paper V-B, plus figure 5.

For each test yellow, the whole approach is replayed at 10 Hz from ``lead_in_s`` before the
yellow onset (``observe`` every frame, so lambda has history). Every 0.5 s from the onset the
intention callable runs on all vehicles, then the predictor predicts all of them (leaders'
futures are the predictor's own predictions, never ground truth). For each episode vehicle
the most likely mode's 3 s prediction is compared with what it actually did, until it
passes the bar or stands in the queue. ED = eq. (15) on front-bumper road coordinates
(the map-frame offset to the geometric centre is the same rigid shift for both).
Baseline: constant speed and heading over the same windows.

``all_vehicles``: every vehicle with a full 3 s future at the same 0.5 s instants of the same
replays, any signal state (green, yellow, red; replay windows span ``lead_in_s`` before to
``follow_s`` after each onset).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from yieldpred_ros.core.geometry import IntersectionMap
from yieldpred_ros.core.tracks import ApproachTrack, YellowEpisode
from yieldpred_ros.core.trajectory.baseline import constant_velocity
from yieldpred_ros.core.trajectory.predictor import PredictorConfig, TrajectoryPredictor
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import (
    ApproachState,
    Intention,
    IntentionEstimate,
    IntentionSource,
    PredictedTrajectory,
)

IntentionFn = Callable[[Sequence[ApproachState]], list[IntentionEstimate]]


@dataclass(frozen=True)
class EvalConfig:
    """Rolling evaluation settings."""

    period_s: float = 0.5
    """Prediction instants spacing [s]."""
    lead_in_s: float = 1.5
    """Replay starts this long before the yellow onset (lambda history) [s]."""
    follow_s: float = 12.0
    """Replay ends this long after the onset at the latest [s]."""
    standing_speed_mps: float = 0.3
    """An episode vehicle below this speed upstream of the bar is "stopped at the queue"."""


@dataclass
class _Rec:
    vehicle_id: int
    intersection_id: int
    stamp_s: float
    mode: Intention
    label: Intention
    ade: float
    cv_ade: float
    fde: float
    cv_fde: float
    episode: bool
    pred_t: np.ndarray
    pred_s: np.ndarray
    pred_v: np.ndarray


def _states_at(tracks: Sequence[ApproachTrack], t: float) -> list[ApproachState]:
    out = []
    for tr in tracks:
        if tr.t[0] - 0.051 <= t <= tr.t[-1] + 0.051:
            r = tr.index_at(t)
            if r is not None:
                out.append(tr.state(r))
    return out


def _run(
    episodes: Sequence[YellowEpisode],
    tracks: Sequence[ApproachTrack],
    weights: TrajectoryWeights,
    map: IntersectionMap,
    intention: IntentionFn,
    cfg: EvalConfig,
    pcfg: PredictorConfig,
    oracle: bool,
) -> list[_Rec]:
    n, dt = pcfg.optimizer.horizon_steps, pcfg.optimizer.dt_s
    by_yellow: dict[tuple[float, int], list[YellowEpisode]] = defaultdict(list)
    for ep in episodes:
        by_yellow[(round(ep.yellow_start_s, 1), ep.track.intersection_id)].append(ep)
    recs: list[_Rec] = []
    for (y0, _), eps in sorted(by_yellow.items()):
        labels = {ep.vehicle_id: ep.label for ep in eps}
        done: set[int] = set()
        pred = TrajectoryPredictor(weights, map, pcfg)
        t_end = y0 + cfg.follow_s
        # the approaches these episodes are on: their queues and leaders are all that matter,
        # and predicting the rest of the corridor would only cost time
        approaches = {(ep.track.intersection_id, ep.track.direction) for ep in eps}
        active = [
            tr
            for tr in tracks
            if (tr.intersection_id, tr.direction) in approaches
            and tr.t[0] <= t_end
            and tr.t[-1] >= y0 - cfg.lead_in_s
        ]
        stride = round(cfg.period_s / dt)
        k0 = -round(cfg.lead_in_s / dt)
        for k in range(k0, round(cfg.follow_s / dt) + 1):
            t = y0 + k * dt
            states = _states_at(active, t)
            pred.observe(states)
            if k < 0 or k % stride:
                continue
            ests = {e.vehicle_id: e for e in intention(states)}
            if oracle:
                for vid, lab in labels.items():
                    p = 1.0 if lab == Intention.PASS else 0.0
                    ests[vid] = IntentionEstimate(vid, t, p, 1.0 - p, IntentionSource.LEARNED, "oracle")
            trajs = pred.predict(states, ests, t)
            pred.expire(t)
            best: dict[int, PredictedTrajectory] = {}
            for cand in trajs:
                if cand.vehicle_id not in best or cand.probability > best[cand.vehicle_id].probability:
                    best[cand.vehicle_id] = cand
            for st in states:
                got = best.get(st.vehicle_id)
                tr = next((x for x in active if x.vehicle_id == st.vehicle_id), None)
                if got is None or tr is None:
                    continue
                tj = got
                r = tr.index_at(t)
                if r is None or r + n >= len(tr):
                    continue
                fut = slice(r + 1, r + 1 + n)
                s_true, l_true = -tr.f("distance_to_stop_bar_m")[fut], tr.f("lateral_offset_m")[fut]
                s_pred = -tj.distance_to_stop_bar_m
                # predicted front bumper back from the geometric centre in the map frame
                ap = map.find(st.intersection_id, st.direction, st.movement)
                assert ap is not None
                sc_l = np.array([ap.to_road(float(x), float(y)) for x, y in zip(tj.x_m, tj.y_m, strict=True)])
                hpsi = tj.heading_rad - ap.heading_rad
                l_pred = sc_l[:, 1] + st.length_m / 2.0 * np.sin(hpsi)
                err = np.hypot(s_pred - s_true, l_pred - l_true)
                cs, cl, _cv = constant_velocity(
                    -st.distance_to_stop_bar_m, st.lateral_offset_m, st.speed_mps, st.heading_rel_rad, n, dt
                )
                cerr = np.hypot(cs - s_true, cl - l_true)
                if not (np.all(np.isfinite(err)) and np.all(np.isfinite(cerr))):
                    continue
                is_ep = st.vehicle_id in labels and st.vehicle_id not in done
                if is_ep and (
                    st.distance_to_stop_bar_m <= 0.0
                    or (labels[st.vehicle_id] == Intention.STOP and st.speed_mps < cfg.standing_speed_mps)
                ):
                    done.add(st.vehicle_id)
                    is_ep = False
                recs.append(
                    _Rec(
                        st.vehicle_id,
                        st.intersection_id,
                        t,
                        tj.mode,
                        labels.get(st.vehicle_id, Intention.UNKNOWN),
                        float(err.mean()),
                        float(cerr.mean()),
                        float(err[-1]),
                        float(cerr[-1]),
                        is_ep,
                        tj.t_s + t,
                        s_pred.copy(),
                        tj.speed_mps.copy(),
                    )
                )
    return recs


def _mean(vals: Sequence[float]) -> float:
    return float(np.mean(vals)) if len(vals) else math.nan


def evaluate_trajectories(
    episodes: Sequence[YellowEpisode],
    tracks: Sequence[ApproachTrack],
    weights: TrajectoryWeights,
    map: IntersectionMap,
    intention: IntentionFn,
    config: EvalConfig | None = None,
    predictor_config: PredictorConfig | None = None,
    plot_dir: str | Path | None = None,
) -> dict[str, Any]:
    """The ``{"trajectory": {...}}`` metrics block (and figure-5 PNGs into ``plot_dir``)."""
    cfg = config or EvalConfig()
    pcfg = predictor_config or PredictorConfig()
    main = _run(episodes, tracks, weights, map, intention, cfg, pcfg, oracle=False)
    oracle = _run(episodes, tracks, weights, map, intention, cfg, pcfg, oracle=True)
    fixed = _run(
        episodes, tracks, weights, map, intention, cfg, replace(pcfg, update_lambda=False), oracle=False
    )
    ep = [r for r in main if r.episode]

    def by(attr: str) -> dict[str, dict[str, float | int]]:
        out: dict[str, dict[str, float | int]] = {}
        for name, m in (("pass", Intention.PASS), ("stop", Intention.STOP)):
            sel = [r for r in ep if getattr(r, attr) == m]
            out[name] = {
                "ade_m": _mean([r.ade for r in sel]),
                "cv_ade_m": _mean([r.cv_ade for r in sel]),
                "n_predictions": len(sel),
            }
        return out

    result = {
        "ade_m": _mean([r.ade for r in ep]),
        "cv_ade_m": _mean([r.cv_ade for r in ep]),
        "fde_m": _mean([r.fde for r in ep]),
        "cv_fde_m": _mean([r.cv_fde for r in ep]),
        "n_predictions": len(ep),
        "n_vehicles": len({r.vehicle_id for r in ep}),
        "by_mode": by("mode"),  # the mode the intention chose
        "by_label": by("label"),  # what the vehicle did: what a CAV meets
        "oracle_mode_ade_m": _mean([r.ade for r in oracle if r.episode]),
        "fixed_lambda_ade_m": _mean([r.ade for r in fixed if r.episode]),
        "all_vehicles": {
            "ade_m": _mean([r.ade for r in main]),
            "cv_ade_m": _mean([r.cv_ade for r in main]),
            "n_predictions": len(main),
        },
    }
    if plot_dir is not None:
        result["plots"] = plot_cases(episodes, main, Path(plot_dir))
    return {"trajectory": result}


def case_records(e: YellowEpisode, recs: Sequence[_Rec]) -> list[_Rec]:
    """The episode's own rolling predictions: a vehicle meets yellows at several intersections
    of a corridor, and each has its own records."""
    return [
        r
        for r in recs
        if r.episode
        and r.vehicle_id == e.vehicle_id
        and r.intersection_id == e.track.intersection_id
        and e.yellow_start_s - 0.01 <= r.stamp_s <= e.yellow_start_s + 15
    ]


def plot_cases(episodes: Sequence[YellowEpisode], recs: Sequence[_Rec], out_dir: Path) -> list[str]:
    """Figure 5: position and speed vs time, actual vs every-0.5 s predictions, pass and stop."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[str] = []
    for label, name in ((Intention.PASS, "pass"), (Intention.STOP, "stop")):
        cands = [e for e in episodes if e.label == label]
        best = None
        for e in cands:
            rs = case_records(e, recs)
            if best is None or len(rs) > len(best[1]):
                best = (e, rs)
        if best is None or not best[1]:
            continue
        e, rs = best
        tr = e.track
        t0, t1 = rs[0].stamp_s - 0.5, rs[-1].stamp_s + 3.2
        sel = (tr.t >= t0) & (tr.t <= t1)
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        axes[0].plot(
            tr.t[sel] - e.yellow_start_s, -tr.f("distance_to_stop_bar_m")[sel], "k-x", ms=3, label="actual"
        )
        axes[1].plot(tr.t[sel] - e.yellow_start_s, tr.f("speed_mps")[sel], "k-x", ms=3, label="actual")
        for i, r in enumerate(rs):
            lab = "predicted (every 0.5 s, 3 s horizon)" if i == 0 else None
            axes[0].plot(r.pred_t - e.yellow_start_s, r.pred_s, "r-", lw=1, label=lab)
            axes[1].plot(r.pred_t - e.yellow_start_s, r.pred_v, "r-", lw=1, label=lab)
        axes[0].set_ylabel("position along road s [m] (0 = stop bar)")
        axes[1].set_ylabel("speed [m/s]")
        for ax in axes:
            ax.set_xlabel("time since yellow onset [s]")
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        fig.suptitle(f"{name} case, vehicle {e.vehicle_id}: position (left) and speed (right)")
        fig.tight_layout()
        path = out_dir / f"trajectory_{name}_case.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(str(path))
    return written
