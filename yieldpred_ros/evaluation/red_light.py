"""Red-light-running warnings: the stages run for vehicles facing yellow or red, scored per encounter.

**What runs** (``stage_rows``): the intention model and the trajectory predictor of the node
chain, on the live node's 0.5 s data-time cadence, but only for the vehicles the risk applies
to (``core.red_light.applicable``: upstream of the bar within reach, moving, facing yellow or
red) and their leaders, whose states come from the dataset's tracks (what perception input
produced for every frame). So the warnings of a several-hour bag are computed in minutes
instead of the hour the whole chain takes. Difference to the live node: a vehicle's driver
characteristic lambda starts its history when it becomes a candidate (the live node has its
history from the approach's start), and followers of an unassessed leader see that leader's
measured gap and speed rather than its prediction.

**Scoring** (``score``): the unit is an encounter (``core.episodes.red_light_encounters``: one
vehicle facing a yellow or red on one approach, until it crosses, the light turns green or its
track ends); an event is an encounter whose front crosses the bar after red onset.

* an *alarm* is an encounter warned at least once (probability >= threshold on some
  prediction of it);
* a *true positive* is an alarm on an event whose first warning is at least ``min_lead_s``
  before its crossing; every other alarm is a *false alarm* (on a vehicle that did not run,
  or on a runner warned too late; both are counted separately too);
* recall = true positives / events; precision = true positives / alarms;
* false alarms per approach-hour: false alarms / (approaches of the scored movements x
  observed hours of the bag);
* lead time: crossing minus first warning, for every warned event.

The precision-recall curve sweeps the threshold: an encounter is an alarm at threshold q iff
its highest probability reaches q, and a true positive iff its highest probability up to
``min_lead_s`` before the crossing reaches q. The two rules are scored the same way (a rule's
"probability" is 0 or 1), at the constant fitted on the training bag and, for their own curves,
over a sweep of that constant (the naive rule's comfortable deceleration, the time-to-bar
rule's margin): an engineer would tune a rule too, so the model is also set beside each rule
tuned to the model's recall, and the model beside each rule at the rule's recall
(``matched``: the highest precision at a recall at least the other's).
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from yieldpred_ros.core.cadence import cadence_slot
from yieldpred_ros.core.episodes import (
    RedLightConfig,
    RedLightEncounter,
    red_light_encounters,
    red_light_summary,
)
from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.modes import intention_modes, pass_probability
from yieldpred_ros.core.progress import progress_bar
from yieldpred_ros.core.red_light import (
    DEFAULT_WARNING_THRESHOLD,
    PRIOR_BRAKE_MPS2,
    RedLightParams,
    applicable,
    late_by,
    must_stop,
    naive_parts,
    path_crossing,
    red_onset_of,
    risk_from,
    stop_features,
)
from yieldpred_ros.core.tracks import ApproachTrack
from yieldpred_ros.core.trajectory.predictor import PredictorConfig, TrajectoryPredictor
from yieldpred_ros.core.types import FRAME_PERIOD_S, ApproachState, Intention, PhaseState

MIN_LEAD_S = 1.0
"""Lead time the headline figures require: a warning later than this is of no use to a CAV."""
MODEL_THRESHOLDS = tuple(round(float(q), 2) for q in np.arange(0.05, 1.0, 0.05))
"""The model's precision-recall curve."""
NAIVE_DECEL_SWEEP_MPS2 = tuple(round(float(b), 2) for b in np.arange(2.0, 8.01, 0.25))
"""The naive rule's own curve: comfortable decelerations [m/s^2] (its fit searches 2-6)."""
TTB_MARGIN_SWEEP_S = tuple(round(float(c), 2) for c in np.arange(0.25, 4.01, 0.25))
"""The time-to-bar rule's own curve: margins [s] (the grid its fit searches)."""
_EPS = 1e-6


@dataclass(frozen=True)
class StageRow:
    """One assessed vehicle at one prediction instant: its state and what the stages said."""

    state: ApproachState
    p_pass: float
    pass_crossing_s: float
    pass_crossing_speed_mps: float


def _candidate_mask(tr: ApproachTrack, params: RedLightParams) -> np.ndarray:
    ph = tr.i("phase")
    d, v = tr.f("distance_to_stop_bar_m"), tr.f("speed_mps")
    yr = np.isin(ph, [int(p) for p in PhaseState if p.is_yellow or p.is_red])
    with np.errstate(invalid="ignore"):
        return yr & (d > 0.0) & (d <= params.reach_m) & (v >= params.min_speed_mps)


def stage_rows(
    tracks: Sequence[ApproachTrack],
    intention_model: Any,
    weights: Any,
    map_: Any,
    params: RedLightParams,
    *,
    config: RedLightConfig | None = None,
    period_s: float = 0.5,
    predictor_config: PredictorConfig | None = None,
    progress: bool = False,
) -> list[StageRow]:
    """The intention and trajectory stages for every applicable vehicle (see module docstring)."""
    cfg = config or RedLightConfig()
    movements = {int(m) for m in cfg.movements}
    by_vehicle: dict[int, list[ApproachTrack]] = defaultdict(list)
    for tr in tracks:
        by_vehicle[tr.vehicle_id].append(tr)
    frames: dict[int, dict[int, ApproachState]] = defaultdict(dict)  # stamp_us -> vehicle -> state
    candidates: dict[int, set[int]] = defaultdict(set)

    def add(tr: ApproachTrack, row: int) -> ApproachState:
        st = tr.state(row)
        frames[round(st.stamp_s * 1e6)][st.vehicle_id] = st
        return st

    for tr in tracks:
        if tr.movement not in movements:
            continue
        rows = np.flatnonzero(_candidate_mask(tr, params))
        leaders = tr.i("leader_id")
        for r in rows.tolist():
            st = add(tr, r)
            candidates[round(st.stamp_s * 1e6)].add(st.vehicle_id)
            lid = int(leaders[r])
            if lid >= 0:
                for ltr in by_vehicle.get(lid, ()):
                    k = ltr.index_at(st.stamp_s)
                    if k is not None:
                        add(ltr, k)
                        break
    from yieldpred_ros.evaluation.trajectory import offline_predictor_config

    predictor = TrajectoryPredictor(weights, map_, offline_predictor_config(predictor_config))
    out: list[StageRow] = []
    stamps = sorted(frames)
    it = progress_bar(stamps, desc="red-light stages", unit="frame", disable=not progress, mininterval=2.0)
    for stamp_us in it:
        stamp = stamp_us / 1e6
        states = sorted(
            frames[stamp_us].values(),
            key=lambda s: (s.intersection_id, s.direction, s.movement, s.lane, s.distance_to_stop_bar_m),
        )
        # only a vehicle with a PASS hypothesis (the intention's P(pass) > 0: yellow) needs the
        # trajectory stage; on red the rule gives P(pass) = 0 and the risk is physics alone
        yellow = [s for s in states if s.phase.is_yellow]
        predictor.observe(yellow)
        if cadence_slot(stamp, period_s) == cadence_slot(stamp - FRAME_PERIOD_S, period_s):
            continue
        wanted = candidates.get(stamp_us, set())
        if not wanted:
            continue
        intentions = {e.vehicle_id: e for e in intention_model.predict(states)}
        need = {
            s.vehicle_id for s in states if s.vehicle_id in wanted and intentions[s.vehicle_id].p_pass > 0.0
        }
        need |= {s.leader_id for s in states if s.vehicle_id in need and s.has_leader}
        modes: dict[int, list[Any]] = defaultdict(list)
        if need:
            for p in predictor.predict([s for s in states if s.vehicle_id in need], intentions, stamp):
                modes[p.vehicle_id].append(p)
        predictor.expire(stamp)
        for st in states:
            if st.vehicle_id not in wanted or not applicable(st, params):
                continue
            pt = next((m for m in modes.get(st.vehicle_id, ()) if m.mode == Intention.PASS), None)
            t_p, v_p = path_crossing(pt) if pt is not None else (math.nan, math.nan)
            # the intention's P(pass), as the node's warnings use it (core.red_light.assess)
            p_pass = pass_probability(intention_modes(st, intentions.get(st.vehicle_id))) if pt else 0.0
            out.append(StageRow(st, p_pass, t_p, v_p))
    return out


# -- joining rows to encounters ------------------------------------------------------------------


def encounter_index(
    encounters: Sequence[RedLightEncounter],
) -> dict[tuple[int, int, int, int], list[int]]:
    index: dict[tuple[int, int, int, int], list[int]] = defaultdict(list)
    for i, e in enumerate(encounters):
        index[e.key].append(i)
    return index


def encounter_of(
    st: ApproachState,
    encounters: Sequence[RedLightEncounter],
    index: Mapping[tuple[int, int, int, int], list[int]],
) -> int | None:
    key = (st.vehicle_id, st.intersection_id, st.direction, st.movement)
    for i in index.get(key, ()):
        e = encounters[i]
        if e.start_s - _EPS <= st.stamp_s <= e.end_s + _EPS:
            return i
    return None


# -- scoring -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Scored:
    """Per encounter: event, crossing, the highest probability overall and up to min_lead_s
    before the crossing, and the first time each threshold is reached is derived from rows."""

    event: np.ndarray
    crossing: np.ndarray
    p_any: np.ndarray
    p_early: np.ndarray
    rows: list[list[tuple[float, float]]]
    """Per encounter: (stamp, probability) of its rows, time ascending."""


def score_units(
    encounters: Sequence[RedLightEncounter],
    stamps: Sequence[float],
    unit: Sequence[int | None],
    prob: Sequence[float],
    min_lead_s: float,
) -> Scored:
    n = len(encounters)
    rows: list[list[tuple[float, float]]] = [[] for _ in range(n)]
    for t, u, p in zip(stamps, unit, prob, strict=True):
        if u is not None:
            rows[u].append((t, p))
    event = np.array([e.event for e in encounters], dtype=bool)
    crossing = np.array([e.crossing_s for e in encounters], dtype=np.float64)
    p_any = np.zeros(n)
    p_early = np.zeros(n)
    for i, rs in enumerate(rows):
        rs.sort()
        if rs:
            p_any[i] = max(p for _, p in rs)
            if event[i]:
                early = [p for t, p in rs if t <= crossing[i] - min_lead_s + _EPS]
                p_early[i] = max(early) if early else 0.0
    return Scored(event, crossing, p_any, p_early, rows)


def metrics_at(sc: Scored, threshold: float, approach_hours: float) -> dict[str, Any]:
    """Recall, precision, alarm counts and lead times at one threshold."""
    alarm = sc.p_any >= threshold
    tp = sc.event & (sc.p_early >= threshold)
    late = sc.event & alarm & ~tp
    false_no_event = alarm & ~sc.event
    n_events, n_alarms, n_tp = int(sc.event.sum()), int(alarm.sum()), int(tp.sum())
    leads = []
    for i in np.flatnonzero(sc.event & alarm).tolist():
        first = next(t for t, p in sc.rows[i] if p >= threshold)
        leads.append(float(sc.crossing[i] - first))
    n_false = n_alarms - n_tp
    return {
        "recall": n_tp / n_events if n_events else math.nan,
        "precision": n_tp / n_alarms if n_alarms else math.nan,
        "n_events": n_events,
        "n_alarms": n_alarms,
        "n_true_positive": n_tp,
        "n_false_alarms": n_false,
        "n_false_alarms_no_event": int(false_no_event.sum()),
        "n_events_warned_too_late": int(late.sum()),
        "false_alarms_per_approach_hour": n_false / approach_hours if approach_hours > 0 else math.nan,
        "lead_times_s": sorted(round(x, 3) for x in leads),
    }


def f1_score(m: Mapping[str, Any]) -> float:
    """F1 of a ``metrics_at`` block (0 where recall or precision is undefined or both are 0)."""
    r, p = float(m["recall"]), float(m["precision"])
    if not (math.isfinite(r) and math.isfinite(p)) or r + p == 0:
        return 0.0
    return 2 * r * p / (r + p)


# -- the whole evaluation ------------------------------------------------------------------------


@dataclass
class Prepared:
    encounters: list[RedLightEncounter]
    rows: list[StageRow]
    unit: list[int | None]
    approach_hours: float
    observed_hours: float
    n_approaches: int


def prepare(
    ds: Any,
    intention_model: Any,
    weights: Any,
    params: RedLightParams,
    progress: bool = False,
    config: RedLightConfig | None = None,
    predictor_config: PredictorConfig | None = None,
) -> Prepared:
    """Encounters of a dataset, the stages' rows and which encounter each row belongs to."""
    cfg = config or RedLightConfig()
    encounters = red_light_encounters(ds.tracks, cfg)
    rows = stage_rows(
        ds.tracks, intention_model, weights, ds.map, params, config=cfg, progress=progress,
        predictor_config=predictor_config,
    )  # fmt: skip
    index = encounter_index(encounters)
    unit = [encounter_of(r.state, encounters, index) for r in rows]
    hours = observed_hours(ds.tracks)
    n_app = sum(1 for a in ds.map.approaches if a.movement in set(cfg.movements))
    return Prepared(encounters, rows, unit, hours * n_app, hours, n_app)


def observed_hours(tracks: Sequence[ApproachTrack]) -> float:
    if not tracks:
        return 0.0
    return (max(float(tr.t[-1]) for tr in tracks) - min(float(tr.t[0]) for tr in tracks)) / 3600.0


def probabilities(prep: Prepared, params: RedLightParams) -> list[float]:
    """The risk model's probability of every stage row (what the node would publish)."""
    return [
        risk_from(r.state, r.p_pass, r.pass_crossing_s, r.pass_crossing_speed_mps, params).probability
        for r in prep.rows
    ]


def evaluate_red_light(
    prep: Prepared,
    params: RedLightParams,
    *,
    threshold: float = DEFAULT_WARNING_THRESHOLD,
    min_lead_s: float = MIN_LEAD_S,
    plots_dir: Path | None = None,
) -> dict[str, Any]:
    """The ``red_light_running`` report block (keys as issue 15 lists them, plus counts)."""
    t0 = time.perf_counter()
    stamps = [r.state.stamp_s for r in prep.rows]
    model = score_units(prep.encounters, stamps, prep.unit, probabilities(prep, params), min_lead_s)
    m = metrics_at(model, threshold, prep.approach_hours)
    probs_at = rule_probabilities(prep.rows, params)
    curves = rule_curves(prep, probs_at, min_lead_s)
    baselines = {}
    for name, (key, _) in RULE_SWEEPS.items():
        fitted = float(getattr(params, _PARAM_OF[key]))
        bm = metrics_at(
            score_units(prep.encounters, stamps, prep.unit, probs_at[name](fitted), min_lead_s),
            0.5, prep.approach_hours,
        )  # fmt: skip
        baselines[name] = {k: v for k, v in bm.items() if k != "lead_times_s"}
        baselines[name][key] = fitted
        baselines[name]["pr_curve"] = curves[name]
        baselines[name]["at_model_recall"] = matched(curves[name], m["recall"])
    thresholds = list(MODEL_THRESHOLDS)
    curve = [metrics_at(model, q, prep.approach_hours) for q in thresholds]
    model_curve = {
        "threshold": thresholds,
        "recall": [c["recall"] for c in curve],
        "precision": [c["precision"] for c in curve],
        "false_alarms_per_approach_hour": [c["false_alarms_per_approach_hour"] for c in curve],
    }
    leads = np.array(m["lead_times_s"], dtype=np.float64)
    out: dict[str, Any] = {
        "n_events": m["n_events"],
        "recall": m["recall"],
        "precision": m["precision"],
        "min_lead_s": min_lead_s,
        "false_alarms_per_approach_hour": m["false_alarms_per_approach_hour"],
        "threshold": threshold,
        "counts": {
            k: m[k]
            for k in (
                "n_alarms",
                "n_true_positive",
                "n_false_alarms",
                "n_false_alarms_no_event",
                "n_events_warned_too_late",
            )
        },
        "n_encounters": len(prep.encounters),
        "n_assessed_encounters": len({u for u in prep.unit if u is not None}),
        "n_predictions": len(prep.rows),
        "approaches": prep.n_approaches,
        "observed_hours": prep.observed_hours,
        "approach_hours": prep.approach_hours,
        "rates": red_light_summary(prep.encounters, prep.observed_hours, prep.n_approaches),
        "lead_time_s": {
            "values": m["lead_times_s"],
            "median": float(np.median(leads)) if leads.size else math.nan,
            "p10": float(np.percentile(leads, 10)) if leads.size else math.nan,
            "p90": float(np.percentile(leads, 90)) if leads.size else math.nan,
        },
        "baselines": baselines,
        "pr_curve": model_curve,
        "at_rule_recall": {name: matched(model_curve, b["recall"]) for name, b in baselines.items()},
    }
    if plots_dir is not None:
        out["plot"] = plot_pr_curve(out, Path(plots_dir))
    out["scoring_s"] = round(time.perf_counter() - t0, 2)
    return out


RULE_SWEEPS: dict[str, tuple[str, Sequence[float]]] = {
    "naive": ("comfort_decel_mps2", NAIVE_DECEL_SWEEP_MPS2),
    "time_to_bar": ("margin_s", TTB_MARGIN_SWEEP_S),
}
"""Each rule's constant (the report's key) and the values its own curve sweeps."""
_PARAM_OF = {"comfort_decel_mps2": "naive_comfort_decel_mps2", "margin_s": "ttb_margin_s"}
"""The ``RedLightParams`` field behind each rule's report key."""


def rule_probabilities(
    rows: Sequence[StageRow], params: RedLightParams
) -> dict[str, Callable[[float], list[float]]]:
    """Per rule, its 0/1 verdict on every stage row as a function of its constant, from the
    rows' tests computed once (``naive_rule`` / ``time_to_bar_rule`` at that constant), for the
    fit's search and the rules' curves."""
    parts = [naive_parts(r.state, params) for r in rows]
    late = [late_by(r.state) if applicable(r.state, params) else math.nan for r in rows]
    return {
        "naive": lambda b: [float(p is not None and p[0] > b and p[1]) for p in parts],
        "time_to_bar": lambda c: [float(0.0 < x <= c) for x in late],
    }


def rule_curves(
    prep: Prepared, probs_at: Mapping[str, Callable[[float], list[float]]], min_lead_s: float
) -> dict[str, dict[str, list[float]]]:
    """Each rule's own precision-recall curve over a sweep of its constant (``RULE_SWEEPS``),
    scored as the model is; ``probs_at`` from ``rule_probabilities``."""
    stamps = [r.state.stamp_s for r in prep.rows]
    out: dict[str, dict[str, list[float]]] = {}
    for name, (key, values) in RULE_SWEEPS.items():
        curve: dict[str, list[float]] = {key: list(values), "recall": [], "precision": [],
                                         "false_alarms_per_approach_hour": []}  # fmt: skip
        for v in values:
            sc = score_units(prep.encounters, stamps, prep.unit, probs_at[name](v), min_lead_s)
            m = metrics_at(sc, 0.5, prep.approach_hours)
            for k in ("recall", "precision", "false_alarms_per_approach_hour"):
                curve[k].append(m[k])
        out[name] = curve
    return out


def matched(curve: Mapping[str, Sequence[float]], recall: float) -> dict[str, float] | None:
    """The point of a precision-recall curve with the highest precision among those whose recall
    is at least ``recall`` (ties: the higher recall, then the first), with its parameter; None if
    no point reaches that recall (or it is undefined)."""
    if not math.isfinite(recall):
        return None
    key = next(k for k in curve if k not in ("recall", "precision", "false_alarms_per_approach_hour"))
    best: int | None = None
    for i, (r, p) in enumerate(zip(curve["recall"], curve["precision"], strict=True)):
        if not (math.isfinite(r) and math.isfinite(p)) or r < recall - 1e-9:
            continue
        if best is None or (p, r) > (curve["precision"][best], curve["recall"][best]):
            best = i
    if best is None:
        return None
    return {key: float(curve[key][best]), "recall": float(curve["recall"][best]),
            "precision": float(curve["precision"][best])}  # fmt: skip


def plot_pr_curve(block: Mapping[str, Any], out_dir: Path) -> str:
    """Precision against recall over the threshold sweep; the two rules at their fitted constant
    as points and over a sweep of it as dotted curves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    pr = block["pr_curve"]
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    ax.plot(pr["recall"], pr["precision"], "b.-", label="risk model (threshold 0.05-0.95)")
    ax.plot(
        [block["recall"]],
        [block["precision"]],
        "bo",
        ms=9,
        mfc="none",
        label=f"default threshold {block['threshold']:g}",
    )
    for name, mk, sweep in (
        ("naive", "rs", "comfortable deceleration 2-8 m/s\u00b2"), ("time_to_bar", "g^", "margin 0.25-4 s")
    ):
        b = block["baselines"][name]
        label = name.replace("_", "-")
        if "pr_curve" in b:
            ax.plot(b["pr_curve"]["recall"], b["pr_curve"]["precision"], mk[0] + ":", lw=1,
                    label=f"{label} rule, {sweep}")  # fmt: skip
        ax.plot([b["recall"]], [b["precision"]], mk, ms=8, label=f"{label} rule, fitted constant")
    ax.set_xlabel(f"recall (warned >= {block['min_lead_s']:g} s before crossing)")
    ax.set_ylabel("precision")
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0, 1.02)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=7.5)
    ax.set_title(f"red-light running, {block['n_events']} events")
    fig.tight_layout()
    path = out_dir / "red_light_pr_curve.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


# -- fitting on the training bag -----------------------------------------------------------------


def fit_red_light(preps: Sequence[Prepared], min_lead_s: float = MIN_LEAD_S) -> RedLightParams:
    """Fit the timing spread, the stopping logistic and the two rules' constants on training data."""
    base = RedLightParams()
    rows = [r for p in preps for r in p.rows]
    encs = [p.encounters for p in preps]
    # timing: actual crossing against the PASS path's, where the pass hypothesis dominates
    resid, ahead = [], []
    for p in preps:
        for r, u in zip(p.rows, p.unit, strict=True):
            if u is None or r.p_pass < 0.5 or not math.isfinite(r.pass_crossing_s):
                continue
            actual = p.encounters[u].crossing_s
            if math.isfinite(actual):
                resid.append(actual - r.pass_crossing_s)
                ahead.append(r.pass_crossing_s - r.state.stamp_s)
    info: dict[str, Any] = {"n_timing_samples": len(resid)}
    bias, sd0, sd1 = base.timing_bias_s, base.timing_sd0_s, base.timing_sd1
    if len(resid) >= 20:
        r_arr, h_arr = np.asarray(resid), np.asarray(ahead)
        bias = float(np.median(r_arr))
        dev = np.abs(r_arr - bias)
        dev = np.minimum(dev, np.percentile(dev, 95)) * math.sqrt(
            math.pi / 2.0
        )  # E|N(0,s)| = s sqrt(2/pi); outliers clipped
        a_mat = np.column_stack([np.ones_like(h_arr), h_arr])
        coef, *_ = np.linalg.lstsq(a_mat, dev, rcond=None)
        sd0, sd1 = max(float(coef[0]), 0.1), max(float(coef[1]), 0.0)
    fitted = replace(base, timing_bias_s=bias, timing_sd0_s=sd0, timing_sd1=sd1)
    # the rules' constants first (the stopping logistic uses the naive rule's test): the best
    # F1 at the lead time, on the training encounters
    all_encs = [e for es in encs for e in es]
    shift, gunits = 0, []
    for p in preps:
        gunits += [None if u is None else u + shift for u in p.unit]
        shift += len(p.encounters)
    stamps = [r.state.stamp_s for r in rows]
    hours = sum(p.approach_hours for p in preps)

    probs_at = rule_probabilities(rows, fitted)

    def f1_of(rule: str, value: float) -> float:
        sc = score_units(all_encs, stamps, gunits, probs_at[rule](value), min_lead_s)
        return f1_score(metrics_at(sc, 0.5, hours))

    best_b = max(np.arange(2.0, 6.01, 0.25), key=lambda b: f1_of("naive", float(b)))
    best_c = max(np.arange(0.25, 4.01, 0.25), key=lambda c: f1_of("time_to_bar", float(c)))
    fitted = replace(fitted, naive_comfort_decel_mps2=float(best_b), ttb_margin_s=float(best_c))
    # stopping logistic on the rows that must stop to avoid entering on red: in the naive
    # rule's test, the current acceleration and the speed over the limit; the required
    # deceleration enters through the test only (see core.red_light: its event share is a
    # step the linear term cannot follow)
    x, y = [], []
    for p in preps:
        for r, u in zip(p.rows, p.unit, strict=True):
            if u is not None and must_stop(r.state):
                _, a, rule, ratio = stop_features(r.state, fitted)
                x.append([a, rule, ratio])
                y.append(int(p.encounters[u].event))
    info["n_must_stop_rows"] = len(y)
    info["n_must_stop_rows_event"] = int(sum(y))
    b0, b_req, b_a = base.brake_intercept, base.brake_required_coef, base.brake_accel_coef
    b_rule, b_ratio = 0.0, 0.0
    if sum(y) >= 5 and len(y) - sum(y) >= 5:
        from sklearn.linear_model import LogisticRegression

        clf = LogisticRegression(C=1.0, max_iter=2000).fit(np.asarray(x), np.asarray(y, dtype=np.int64))
        b0, b_req = float(clf.intercept_[0]), 0.0
        b_a, b_rule, b_ratio = (float(c) for c in clf.coef_[0])
        info["stopping_logistic"] = "fitted"
    else:
        info["stopping_logistic"] = f"prior (50 % at {PRIOR_BRAKE_MPS2} m/s^2): fewer than 5 rows of runners"
    fitted = replace(
        fitted,
        brake_intercept=b0,
        brake_required_coef=b_req,
        brake_accel_coef=b_a,
        brake_rule_coef=b_rule,
        brake_speed_ratio_coef=b_ratio,
    )
    info["n_encounters"] = len(all_encs)
    info["n_events"] = int(sum(e.event for e in all_encs))
    info["n_predictions"] = len(rows)
    return replace(fitted, info=info)


def check_threshold(value: float) -> float:
    if not (math.isfinite(value) and 0.0 < value <= 1.0):
        raise ConfigError(f"red-light warning threshold = {value!r} must be in (0, 1]")
    return value


__all__ = [
    "MIN_LEAD_S",
    "Prepared",
    "StageRow",
    "evaluate_red_light",
    "f1_score",
    "fit_red_light",
    "prepare",
    "probabilities",
    "red_onset_of",
    "stage_rows",
]
