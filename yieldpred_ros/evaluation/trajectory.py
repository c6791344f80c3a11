"""Trajectory evaluation of the node chain's own output, against each vehicle's whole future.

One offline loop: ``run_chain`` drives ``pipeline.OfflinePipeline`` (association -> intention
-> trajectory, the stage chain of the live nodes, on the same 0.5 s data-time cadence) over a
replay, with no wall-clock budget, so two runs on the same bag give identical figures on any
machine however loaded. ``evaluate``, ``demo`` and ``make paper`` all score what it produces,
and the demo scores the live nodes' recordings with the same ``score_predictions``.

What is scored:

* every prediction the chain makes (every vehicle associated with an approach, every 0.5 s,
  any signal state) for which the vehicle's own recorded future exists for the whole 3 s
  horizon (30 points at 0.1 s): ground truth is the vehicle's tracked geometric centre in the
  map frame, joined across approaches and intersections by vehicle id, so a vehicle that goes
  through is scored through the intersection and beyond;
* error per point is the Euclidean distance (the paper's ED, eq. 15); ADE/FDE are of the most
  likely published mode; minADE/minFDE over every published mode; miss = FDE > 2 m;
* **episode predictions**: of a yellow-light episode vehicle, from the first prediction at or
  after the yellow onset until it is 3 s past the stop bar, or, if it stops, until it stands
  (< 0.3 m/s) upstream of the bar; grouped by what the vehicle did (``by_label``);
* baselines on exactly the same predictions: constant velocity, constant acceleration and IDM
  (``core.trajectory.baseline``; IDM in the mode the model's own intention chose, and for
  episode predictions also in the true mode).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from yieldpred_ros.core.geometry import IntersectionMap
from yieldpred_ros.core.progress import progress_bar
from yieldpred_ros.core.tracks import YellowEpisode
from yieldpred_ros.core.trajectory.baseline import (
    IdmParams,
    constant_acceleration,
    constant_velocity,
    idm_input,
    idm_rollout,
    road_to_map,
)
from yieldpred_ros.core.trajectory.predictor import PredictorConfig, TrajectoryPredictor
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import (
    ApproachState,
    Intention,
    IntentionEstimate,
    IntentionSource,
    PredictedTrajectory,
    SpatSnapshot,
    TrackedObjectFrame,
)

HORIZON_STEPS = 30
DT_S = 0.1
MISS_THRESHOLD_M = 2.0
STANDING_SPEED_MPS = 0.3
"""A vehicle slower than this at prediction time is "standing" (and an episode vehicle that
stops is done once it stands upstream of the bar)."""
PAST_BAR_S = 3.0
"""Episode predictions of a vehicle that goes through continue this long after it crosses."""
OVERSPEED_FACTOR = 1.15
"""A predicted point above this x the speed limit, for a vehicle not already that fast, is
counted (``n_overspeed``): no real driver on the corridor accelerates that far in 3 s."""
BASELINE_NAMES = ("constant_velocity", "constant_acceleration", "idm")

Key = tuple[int, int]
"""(vehicle id, prediction stamp in microseconds)."""


def key_of(vehicle_id: int, stamp_s: float) -> Key:
    return int(vehicle_id), round(stamp_s * 1e6)


def offline_predictor_config(base: PredictorConfig | None = None) -> PredictorConfig:
    """The live predictor's settings without its wall-clock cycle budget: offline, every
    vehicle is solved and every due lambda updated, whatever the machine's load (inside
    ``predict``: nobody calls ``finish_cycle`` here)."""
    return replace(
        base or PredictorConfig(),
        cycle_budget_s=math.inf,
        lambda_budget_s=math.inf,
        lambda_after_publish=False,
    )


# --------------------------------------------------------------------------------------------
# Ground truth and the chain run


class GroundTruth:
    """Every object's recorded centre and speed by id, time ascending (from the replay)."""

    def __init__(self) -> None:
        self._rows: dict[int, list[tuple[float, float, float, float]]] = defaultdict(list)
        self._arrays: dict[int, np.ndarray] = {}

    def add(self, frame: TrackedObjectFrame) -> None:
        for o in frame.objects:
            self._rows[o.object_id].append((frame.stamp_s, o.x_m, o.y_m, o.speed_mps))
        self._arrays.clear()

    def _array(self, vehicle_id: int) -> np.ndarray | None:
        arr = self._arrays.get(vehicle_id)
        if arr is None:
            rows = self._rows.get(vehicle_id)
            if not rows:
                return None
            arr = np.asarray(rows, dtype=np.float64)
            self._arrays[vehicle_id] = arr
        return arr

    def future(
        self, vehicle_id: int, stamp_s: float, n: int = HORIZON_STEPS, dt_s: float = DT_S
    ) -> np.ndarray | None:
        """Rows (t, x, y, v) at stamp + dt .. stamp + n dt, or None unless all n exist."""
        arr = self._array(vehicle_id)
        if arr is None:
            return None
        k = int(np.searchsorted(arr[:, 0], stamp_s + 0.5 * dt_s))
        fut = arr[k : k + n]
        if len(fut) < n:
            return None
        want = stamp_s + dt_s * np.arange(1, n + 1)
        if np.max(np.abs(fut[:, 0] - want)) > 0.3 * dt_s:
            return None  # a gap in the track: no full future
        return fut

    def series(self, vehicle_id: int) -> np.ndarray | None:
        """All rows (t, x, y, v) of one object."""
        return self._array(vehicle_id)


def ground_truth_of(frames: Iterable[tuple[TrackedObjectFrame, Any]]) -> GroundTruth:
    """Ground truth from another replay of the same scene (e.g. the clean trajectories of a
    simulation with tracker noise, ``simulate --tracker-noise``)."""
    truth = GroundTruth()
    for frame, _ in frames:
        truth.add(frame)
    return truth


@dataclass
class ChainRun:
    """What the offline node chain produced over one replay."""

    predictions: list[PredictedTrajectory] = field(default_factory=list)
    states: dict[Key, ApproachState] = field(default_factory=dict)
    """Every predicted vehicle's approach state at each prediction instant."""
    by_stamp: dict[int, dict[int, ApproachState]] = field(default_factory=dict)
    """Prediction stamp (us) -> vehicle -> state (for leaders)."""
    intentions: list[IntentionEstimate] = field(default_factory=list)
    """Every frame's intentions (with ``keep_intentions``)."""
    side_intentions: list[IntentionEstimate] = field(default_factory=list)
    """A second intention predictor's answers on the same states (``side_intention``)."""
    truth: GroundTruth = field(default_factory=GroundTruth)
    frames: int = 0


class OracleIntention:
    """The intention model, except that episode vehicles inside their evaluation windows get
    their true outcome with certainty (the 'true mode' ablation)."""

    def __init__(self, model: Any, windows: Mapping[int, Sequence[tuple[float, float, Intention]]]):
        self.model = model
        self.windows = windows

    def predict(self, states: Sequence[ApproachState]) -> list[IntentionEstimate]:
        out = list(self.model.predict(states))
        for i, (st, est) in enumerate(zip(states, out, strict=True)):
            for a, b, label in self.windows.get(st.vehicle_id, ()):
                if a - 1e-6 <= st.stamp_s < b:
                    p = 1.0 if label == Intention.PASS else 0.0
                    out[i] = IntentionEstimate(
                        est.vehicle_id, est.stamp_s, p, 1.0 - p, IntentionSource.LEARNED, "oracle"
                    )
                    break
        return out


def run_chain(
    imap: IntersectionMap,
    frames: Iterable[tuple[TrackedObjectFrame, Mapping[int, SpatSnapshot]]],
    intention_model: Any,
    weights: TrajectoryWeights,
    predictor_config: PredictorConfig | None = None,
    *,
    progress: bool = False,
    total_frames: int | None = None,
    desc: str = "node chain",
    keep_intentions: bool = False,
    side_intention: Any | None = None,
    uncertainty: Any | None = None,
    stopping: Any | None = None,
) -> ChainRun:
    """Drive the offline pipeline over ``frames`` and keep what scoring needs (``uncertainty``:
    an ``UncertaintyModel`` giving every point its covariance, as the node publishes;
    ``stopping``: the ``RedLightParams`` whose stopping term corrects the mode probabilities, as
    the node does with its red-light model; ``workflow.load_stopping``)."""
    from yieldpred_ros.pipeline import OfflinePipeline

    predictor = TrajectoryPredictor(
        weights, imap, offline_predictor_config(predictor_config), uncertainty=uncertainty, stopping=stopping
    )
    pipe = OfflinePipeline(imap, intention_model, predictor)
    run = ChainRun()
    it = progress_bar(
        frames, desc=desc, unit="frame", total=total_frames, disable=not progress, mininterval=2.0
    )
    for frame, spat in it:
        run.truth.add(frame)
        step = pipe.step(frame, spat)
        run.frames += 1
        if keep_intentions:
            run.intentions += step.intentions
        if side_intention is not None:
            run.side_intentions += side_intention.predict(step.states)
        if step.trajectories is None:
            continue
        run.predictions += step.trajectories
        stamp = round(step.stamp_s * 1e6)
        here = {s.vehicle_id: s for s in step.states}
        run.by_stamp[stamp] = here
        for vid, s in here.items():
            run.states[(vid, stamp)] = s
    return run


# --------------------------------------------------------------------------------------------
# Episode windows


@dataclass(frozen=True)
class EpisodeWindow:
    vehicle_id: int
    intersection_id: int
    start_s: float
    end_s: float
    label: Intention


def episode_windows(episodes: Sequence[YellowEpisode]) -> list[EpisodeWindow]:
    """Per episode: from the onset until 3 s past the bar, or until it stands upstream."""
    out = []
    for ep in episodes:
        tr = ep.track
        t, d, v = tr.t, tr.f("distance_to_stop_bar_m"), tr.f("speed_mps")
        after = t >= ep.yellow_start_s - 1e-6
        crossed = after & (d <= 0.0)
        stands = after & (d > 0.0) & (v < STANDING_SPEED_MPS)
        end = math.inf
        if ep.label == Intention.STOP and stands.any():
            end = float(t[np.argmax(stands)])
        elif crossed.any():
            end = float(t[np.argmax(crossed)]) + PAST_BAR_S
        elif stands.any():
            end = float(t[np.argmax(stands)])
        else:
            end = float(t[-1]) + PAST_BAR_S  # track ends on the approach (e.g. leaves the map)
        out.append(EpisodeWindow(ep.vehicle_id, tr.intersection_id, ep.yellow_start_s, end, ep.label))
    return out


# --------------------------------------------------------------------------------------------
# Scoring


@dataclass
class Scores:
    """Per scored prediction (one row per (vehicle, instant)), aligned arrays."""

    keys: list[Key]
    ade: np.ndarray
    fde: np.ndarray
    min_ade: np.ndarray
    min_fde: np.ndarray
    fallback: np.ndarray
    base_ade: dict[str, np.ndarray]
    base_fde: dict[str, np.ndarray]
    idm_true_ade: np.ndarray
    idm_true_fde: np.ndarray
    speed: np.ndarray
    signal: list[str]
    mode: np.ndarray
    episode_label: np.ndarray
    """Intention value of the episode the prediction belongs to (UNKNOWN if none)."""
    episode_intersection: np.ndarray
    overspeed: np.ndarray
    """Some point of some published mode above ``OVERSPEED_FACTOR`` x the speed limit while the
    vehicle was not already that fast."""
    n_unscored: int


def _signal_name(st: ApproachState) -> str:
    if st.phase.is_green:
        return "green"
    if st.phase.is_yellow:
        return "yellow"
    if st.phase.is_red:
        return "red"
    return "unknown"


def _overspeed(modes: Sequence[PredictedTrajectory], st: ApproachState) -> bool:
    lim = st.speed_limit_mps
    if not (math.isfinite(lim) and lim > 0.0):
        return False
    ceiling = OVERSPEED_FACTOR * lim
    if st.speed_mps > ceiling:
        return False
    return any(len(p.speed_mps) and float(np.max(p.speed_mps)) > ceiling + 1e-3 for p in modes)


def score_predictions(
    predictions: Iterable[PredictedTrajectory],
    states: Mapping[Key, ApproachState],
    by_stamp: Mapping[int, Mapping[int, ApproachState]],
    truth: GroundTruth,
    imap: IntersectionMap,
    idm: IdmParams,
    windows: Sequence[EpisodeWindow] = (),
) -> Scores:
    """Score every (vehicle, instant) that has a state and a full recorded future."""
    grouped: dict[Key, list[PredictedTrajectory]] = defaultdict(list)
    for p in predictions:
        grouped[key_of(p.vehicle_id, p.stamp_s)].append(p)
    win_by_vehicle: dict[int, list[EpisodeWindow]] = defaultdict(list)
    for w in windows:
        win_by_vehicle[w.vehicle_id].append(w)

    n, dt = HORIZON_STEPS, DT_S
    keys: list[Key] = []
    rows: list[tuple[float, float, float, float, bool, float, int, int, int, bool]] = []
    signals: list[str] = []
    fut_xy: list[np.ndarray] = []
    ctx: list[ApproachState] = []
    idm_in = []
    idm_true_in = []
    unscored = 0
    for key in sorted(grouped):
        st = states.get(key)
        modes = grouped[key]
        fut = truth.future(key[0], key[1] / 1e6, n, dt) if st is not None else None
        ap = imap.find(st.intersection_id, st.direction, st.movement) if st is not None else None
        if st is None or fut is None or ap is None or any(len(p.x_m) != n for p in modes):
            unscored += 1
            continue
        tx, ty = fut[:, 1], fut[:, 2]
        errs = [np.hypot(p.x_m - tx, p.y_m - ty) for p in modes]
        if not all(np.all(np.isfinite(e)) for e in errs):
            unscored += 1
            continue
        best = max(range(len(modes)), key=lambda i: modes[i].probability)
        e = errs[best]
        label, ep_int = Intention.UNKNOWN, -1
        for w in win_by_vehicle.get(key[0], ()):
            if w.start_s - 1e-6 <= st.stamp_s < w.end_s:
                label, ep_int = w.label, w.intersection_id
                break
        keys.append(key)
        rows.append(
            (
                float(e.mean()),
                float(e[-1]),
                min(float(x.mean()) for x in errs),
                min(float(x[-1]) for x in errs),
                bool(modes[best].fallback),
                float(st.speed_mps),
                int(modes[best].mode),
                int(label),
                ep_int,
                _overspeed(modes, st),
            )
        )
        signals.append(_signal_name(st))
        fut_xy.append(fut[:, 1:3])
        ctx.append(st)
        leader = by_stamp.get(key[1], {}).get(st.leader_id) if st.has_leader else None
        stop_mode = modes[best].mode == Intention.STOP
        idm_in.append(idm_input(st, leader, stop_mode, idm))
        true_stop = stop_mode if label == Intention.UNKNOWN else label == Intention.STOP
        idm_true_in.append(idm_input(st, leader, true_stop, idm))

    m = len(keys)
    truth_xy = np.asarray(fut_xy, dtype=np.float64).reshape(m, n, 2)
    base_ade: dict[str, np.ndarray] = {}
    base_fde: dict[str, np.ndarray] = {}
    if m:
        cv, ca = np.empty((m, n, 2)), np.empty((m, n, 2))
        idm_xy, idm_true_xy = np.empty((m, n, 2)), np.empty((m, n, 2))
        s_idm, _ = idm_rollout(idm_in, idm, n, dt)
        s_idm_true, _ = idm_rollout(idm_true_in, idm, n, dt)
        for i, st in enumerate(ctx):
            ap = imap.find(st.intersection_id, st.direction, st.movement)
            assert ap is not None
            s0, l0 = -st.distance_to_stop_bar_m, st.lateral_offset_m
            psi = st.heading_rel_rad if math.isfinite(st.heading_rel_rad) else 0.0
            cs, cl, _ = constant_velocity(s0, l0, st.speed_mps, psi, n, dt)
            cv[i, :, 0], cv[i, :, 1] = road_to_map(ap, cs, cl, psi, st.length_m)
            as_, al, _ = constant_acceleration(s0, l0, st.speed_mps, st.accel_mps2, psi, n, dt)
            ca[i, :, 0], ca[i, :, 1] = road_to_map(ap, as_, al, psi, st.length_m)
            lat = np.full(n, l0)
            idm_xy[i, :, 0], idm_xy[i, :, 1] = road_to_map(ap, s_idm[i], lat, 0.0, st.length_m)
            idm_true_xy[i, :, 0], idm_true_xy[i, :, 1] = road_to_map(ap, s_idm_true[i], lat, 0.0, st.length_m)
        for name, xy in (("constant_velocity", cv), ("constant_acceleration", ca), ("idm", idm_xy)):
            err = np.hypot(*(xy - truth_xy).transpose(2, 0, 1))
            base_ade[name], base_fde[name] = err.mean(axis=1), err[:, -1]
        err_true = np.hypot(*(idm_true_xy - truth_xy).transpose(2, 0, 1))
        idm_true_ade, idm_true_fde = err_true.mean(axis=1), err_true[:, -1]
    else:
        for name in BASELINE_NAMES:
            base_ade[name], base_fde[name] = np.zeros(0), np.zeros(0)
        idm_true_ade, idm_true_fde = np.zeros(0), np.zeros(0)
    r = np.asarray(rows, dtype=np.float64).reshape(m, 10)
    return Scores(
        keys=keys,
        ade=r[:, 0],
        fde=r[:, 1],
        min_ade=r[:, 2],
        min_fde=r[:, 3],
        fallback=r[:, 4].astype(bool),
        base_ade=base_ade,
        base_fde=base_fde,
        idm_true_ade=idm_true_ade,
        idm_true_fde=idm_true_fde,
        speed=r[:, 5],
        signal=signals,
        mode=r[:, 6].astype(int),
        episode_label=r[:, 7].astype(int),
        episode_intersection=r[:, 8].astype(int),
        overspeed=r[:, 9].astype(bool),
        n_unscored=unscored,
    )


def _mean(a: np.ndarray) -> float:
    return float(a.mean()) if len(a) else math.nan


def block(sc: Scores, mask: np.ndarray, *, true_mode: bool = False) -> dict[str, Any]:
    """Metrics of the selected predictions, with every baseline on the same ones."""
    fde = sc.fde[mask]
    out: dict[str, Any] = {
        "ade_m": _mean(sc.ade[mask]),
        "fde_m": _mean(fde),
        "min_ade_m": _mean(sc.min_ade[mask]),
        "min_fde_m": _mean(sc.min_fde[mask]),
        "miss_rate": _mean((fde > MISS_THRESHOLD_M).astype(float)),
        "n_predictions": int(mask.sum()),
        "n_vehicles": len({sc.keys[i][0] for i in np.flatnonzero(mask)}),
        "n_fallback": int(sc.fallback[mask].sum()),
        "n_overspeed": int(sc.overspeed[mask].sum()),
        "cv_ade_m": _mean(sc.base_ade["constant_velocity"][mask]),
        "cv_fde_m": _mean(sc.base_fde["constant_velocity"][mask]),
    }
    bases: dict[str, Any] = {}
    for name in BASELINE_NAMES:
        bf = sc.base_fde[name][mask]
        bases[name] = {
            "ade_m": _mean(sc.base_ade[name][mask]),
            "fde_m": _mean(bf),
            "miss_rate": _mean((bf > MISS_THRESHOLD_M).astype(float)),
        }
    if true_mode:
        bases["idm_true_mode"] = {
            "ade_m": _mean(sc.idm_true_ade[mask]),
            "fde_m": _mean(sc.idm_true_fde[mask]),
        }
    out["baselines"] = bases
    names = [*BASELINE_NAMES, "idm_true_mode"] if true_mode else list(BASELINE_NAMES)
    finite = {k: bases[k]["ade_m"] for k in names if math.isfinite(bases[k]["ade_m"])}
    out["best_baseline"] = min(finite, key=lambda k: finite[k]) if finite else None
    return out


def trajectory_report(sc: Scores, selected_vehicles: set[tuple[int, int]] | None = None) -> dict[str, Any]:
    """The ``trajectory`` report block. ``selected_vehicles``: (vehicle, intersection) of the
    episodes to report (the paper's 60); None = every episode of the bag."""
    in_ep = sc.episode_label != int(Intention.UNKNOWN)
    if selected_vehicles is not None:
        chosen = np.array(
            [
                (k[0], int(i)) in selected_vehicles
                for k, i in zip(sc.keys, sc.episode_intersection, strict=True)
            ],
            dtype=bool,
        ).reshape(len(sc.keys))
        in_ep &= chosen
    result = block(sc, in_ep, true_mode=True)
    result["by_label"] = {
        name: block(sc, in_ep & (sc.episode_label == int(lab)), true_mode=True)
        for name, lab in (("pass", Intention.PASS), ("stop", Intention.STOP))
    }
    result["by_mode"] = {
        name: block(sc, in_ep & (sc.mode == int(lab)))
        for name, lab in (("pass", Intention.PASS), ("stop", Intention.STOP))
    }
    every = np.ones(len(sc.keys), dtype=bool)
    signal = np.array(sc.signal, dtype=object)
    standing = sc.speed < STANDING_SPEED_MPS
    av = block(sc, every)
    av["by_motion"] = {"moving": block(sc, ~standing), "standing": block(sc, standing)}
    av["by_signal"] = {name: block(sc, signal == name) for name in ("green", "yellow", "red", "unknown")}
    known = signal != "unknown"
    av["by_signal_known"] = {
        "known": {"moving": block(sc, known & ~standing), "standing": block(sc, known & standing)},
        "unknown": {"moving": block(sc, ~known & ~standing), "standing": block(sc, ~known & standing)},
    }
    result["all_vehicles"] = av
    result["n_unscored"] = sc.n_unscored
    return result


# --------------------------------------------------------------------------------------------
# Figure 5


def plot_cases(
    episodes: Sequence[YellowEpisode],
    sc: Scores,
    run_predictions: Sequence[PredictedTrajectory],
    truth: GroundTruth,
    imap: IntersectionMap,
    out_dir: Path,
    prefix: str = "trajectory",
) -> list[str]:
    """Figure 5: distance to the episode's stop bar and speed vs time, what the vehicle did and
    every 0.5 s prediction (most likely mode), for the pass and the stop episode with the most
    scored predictions. Positions are projected on the episode's approach axis, so the vehicle
    is followed through the intersection."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    best_pred: dict[Key, PredictedTrajectory] = {}
    for p in run_predictions:
        k = key_of(p.vehicle_id, p.stamp_s)
        if k not in best_pred or p.probability > best_pred[k].probability:
            best_pred[k] = p
    scored = defaultdict(list)
    for k, lab, i in zip(sc.keys, sc.episode_label, sc.episode_intersection, strict=True):
        if lab != int(Intention.UNKNOWN):
            scored[(k[0], int(i), int(lab))].append(k)
    written: list[str] = []
    for label, name in ((Intention.PASS, "pass"), (Intention.STOP, "stop")):
        cands = [
            e
            for e in episodes
            if e.label == label and scored.get((e.vehicle_id, e.track.intersection_id, int(label)))
        ]
        if not cands:
            continue
        e = max(cands, key=lambda x: len(scored[(x.vehicle_id, x.track.intersection_id, int(label))]))
        keys = sorted(scored[(e.vehicle_id, e.track.intersection_id, int(label))], key=lambda k: k[1])
        keys = [k for k in keys if abs(k[1] / 1e6 - e.yellow_start_s) <= 15.0]
        ap = imap.find(e.track.intersection_id, e.track.direction, e.track.movement)
        series = truth.series(e.vehicle_id)
        if ap is None or series is None or not keys:
            continue
        t0 = e.yellow_start_s
        sel = (series[:, 0] >= keys[0][1] / 1e6 - 1.0) & (series[:, 0] <= keys[-1][1] / 1e6 + 3.2)
        s_true = np.array([ap.to_road(x, y)[0] for x, y in series[sel, 1:3]])
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        axes[0].plot(series[sel, 0] - t0, s_true, "k-x", ms=3, label="actual")
        axes[1].plot(series[sel, 0] - t0, series[sel, 3], "k-x", ms=3, label="actual")
        for j, k in enumerate(keys):
            p = best_pred[k]
            ts = p.stamp_s + p.t_s - t0
            s_pred = np.array([ap.to_road(float(x), float(y))[0] for x, y in zip(p.x_m, p.y_m, strict=True)])
            lab = "predicted (most likely mode, every 0.5 s, 3 s)" if j == 0 else None
            axes[0].plot(ts, s_pred, "r-", lw=1, label=lab)
            axes[1].plot(ts, p.speed_mps, "r-", lw=1, label=lab)
        axes[0].axhline(0.0, color="grey", lw=0.8, ls="--")
        axes[0].set_ylabel("position along the approach s [m] (0 = stop bar, centre)")
        axes[1].set_ylabel("speed [m/s]")
        for ax in axes:
            ax.set_xlabel("time since yellow onset [s]")
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        fig.suptitle(f"{name} case, vehicle {e.vehicle_id} at intersection {e.track.intersection_id}")
        fig.tight_layout()
        path = out_dir / f"{prefix}_{name}_case.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(str(path))
    return written
