"""Red-light-running risk: will this vehicle's front cross the stop bar after red onset?

For every vehicle upstream of the bar whose signal group shows yellow or red (``applicable``)::

    P(run) = P(pass) * P(crosses after red onset | pass trajectory)
           + P(stop) * P(cannot or does not stop | required deceleration, acceleration)

* ``P(pass)``/``P(stop)``: the intention stage's probabilities as the trajectory stage
  would publish them before its own stopping correction (``core.modes``). During
  red the intention rule gives P(pass) = 0, so only the second term is left; during yellow the
  network's posterior weighs both.
* ``P(crosses after red | pass)``: the PASS trajectory's predicted bar-crossing time (where its
  front distance reaches 0; beyond the 3 s horizon extrapolated at its last speed) against
  the red onset, with a Gaussian timing error whose bias and spread (growing with how far
  ahead the crossing is) are learned on the training bag: ``Phi((t_pass + bias - t_red) / sd)``,
  ``sd = sd0 + sd1 * (t_pass - now)``.
* ``P(cannot or does not stop)`` (for a vehicle that, at its current speed, would reach the bar
  after red onset; 0 otherwise): physics, as the STOP trajectory is capped at the bar by
  construction and cannot say it: a logistic in the reachability test of the naive rule below
  (cannot stop at the fitted comfortable deceleration and cannot reach the bar before red; 0/1),
  the deceleration needed to stop before the bar, ``v^2 / (2 d)``, and the vehicle's current
  acceleration (a driver needing 5 m/s^2 who is not braking yet will not stop), fitted on the
  training bag's rows of vehicles that have to stop (yellow and red, moving, upstream, within
  reach). The event share of those rows is a step, not a slope, in the required deceleration
  (on the simulator ~2 % below 4.5 m/s^2, 67-90 % above), which a term linear in it cannot
  follow; the rule's test carries the step. ``train`` fits the test and the acceleration and
  leaves the linear term at 0 (on the development run, seed 4, it cost 7 points of recall);
  files of version 1 have no rule term and keep their fitted linear one. Version 3 adds the
  vehicle's speed over the limit, ``v / limit``: among vehicles the rule flags, those that
  then brake hard and stop drive nearer the limit than those that go on (on the simulator all
  red runners are of its aggressive class, whose desired speed is ~1.10 x the limit; that
  speeding goes with red running is plausible on real roads but not shown here). Chosen on
  two development runs, each fitted on the other (seed 21, 30 min, 26 events; seed 23, 90 min,
  47 events): fitted on 21, the same warnings on 23 at the default threshold and 5 fewer
  false alarms at 0.6; fitted on 23, 2 fewer on 21 at the same recall. Files of
  versions 1 and 2 load with it at 0. Without events to fit on it falls back to a documented
  prior (50 % at ``PRIOR_BRAKE_MPS2``).

Predicted crossing: the PASS trajectory's when that term dominates, else constant speed.
The parameters, and the two rules ``evaluate`` holds the model against (fitted on the same
bag), are plain JSON (``red_light.json`` beside the models), loaded by ``RedLightParams.from_dict``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from yieldpred_ros.core.errors import ModelFileError
from yieldpred_ros.core.intention.naive import max_travel_distance
from yieldpred_ros.core.modes import intention_modes, pass_probability
from yieldpred_ros.core.types import ApproachState, Intention, IntentionEstimate, PredictedTrajectory

RED_LIGHT_FORMAT = "yieldpred-red-light"
RED_LIGHT_VERSION = 3
"""Version 2 adds ``brake_rule_coef``, version 3 ``brake_speed_ratio_coef``; older files load
with the missing ones at 0 (their behaviour)."""
_ADDED_IN = {"brake_rule_coef": 2, "brake_speed_ratio_coef": 3}
"""The version that added each parameter (absent from older files)."""
RED_LIGHT_FILE = "red_light.json"
DEFAULT_WARNING_THRESHOLD = 0.7
"""Default probability at which a warning is published (node parameter ``red_light_threshold``)
and scored. Chosen by a criterion fixed before the runs were seen: the highest F1 at a 1 s lead,
pooled over three 90-minute development runs (seeds 23, 24, 25; 150 events; models trained on
seed 21), ties to the lower threshold (``tools/red_light_threshold.py``). There 0.7 gave recall
78.0 % / precision 66.9 % (117 of 150 in time, 175 alarms), 0.5 gave 81.3 % / 60.4 % (122, 202),
exactly the naive rule's counts. The F1 curve is flat (0.69-0.72 from 0.45 to 0.8): with red-light
models trained by an earlier commit on the same run the criterion gave 0.6. An encounter is
warned at its highest probability over its 0.5 s predictions, so a per-prediction 0.5 over-warns."""
PRIOR_BRAKE_MPS2 = 4.5
"""Prior 50 % point of the stopping logistic [m/s^2], used only when the training bag has too
few runners to fit it: an assumed hard-but-plausible braking level (about 0.45 g), not a
cited figure."""
MIN_CROSSING_SPEED_MPS = 0.5
"""A predicted path slower than this at its end is not going to cross."""


@dataclass(frozen=True)
class RedLightParams:
    """The fitted risk model and the two rules it is scored against."""

    timing_bias_s: float = 0.0
    """Mean of (actual - PASS-predicted) crossing time on the training bag [s]."""
    timing_sd0_s: float = 0.3
    """Timing spread at zero look-ahead [s]."""
    timing_sd1: float = 0.1
    """Growth of the spread per second of look-ahead."""
    brake_intercept: float = -PRIOR_BRAKE_MPS2 * 2.0
    brake_required_coef: float = 2.0
    """Logistic coefficient per m/s^2 of required deceleration v^2/(2d)."""
    brake_accel_coef: float = 0.0
    """Logistic coefficient per m/s^2 of current acceleration."""
    brake_rule_coef: float = 0.0
    """Logistic coefficient of the naive rule's test (1 if it says "runner", else 0)."""
    brake_speed_ratio_coef: float = 0.0
    """Logistic coefficient of the speed over the limit, v / limit."""
    reach_m: float = 120.0
    """Vehicles farther than this from the bar are not assessed (they can always stop)."""
    min_speed_mps: float = 1.0
    """Slower vehicles are not assessed (they are stopping or standing)."""
    naive_comfort_decel_mps2: float = 3.0
    """Naive rule: runner iff it cannot stop at this deceleration and cannot reach the bar
    before red (accelerating at ``naive_a_max_mps2`` to 1.1 x the limit)."""
    naive_a_max_mps2: float = 2.0
    ttb_margin_s: float = 1.0
    """Time-to-bar rule: runner iff its time to the bar at current speed exceeds the remaining
    yellow by at most this (later arrivals have time to stop)."""
    info: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        body = {k: v for k, v in asdict(self).items() if k != "info"}
        return {
            "format": RED_LIGHT_FORMAT,
            "version": RED_LIGHT_VERSION,
            "params": body,
            "info": dict(self.info),
        }

    @staticmethod
    def from_dict(doc: Any, where: str = "red-light parameters") -> RedLightParams:
        """Parse a document written by ``to_dict``; any problem is one ModelFileError sentence."""
        if not isinstance(doc, dict) or doc.get("format") != RED_LIGHT_FORMAT:
            raise ModelFileError(f"{where}: not a yieldpred red-light file (no format {RED_LIGHT_FORMAT!r})")
        version = doc.get("version")
        if not isinstance(version, int) or isinstance(version, bool) or not 1 <= version <= RED_LIGHT_VERSION:
            raise ModelFileError(
                f"{where}: red-light version {version!r}, expected 1 to {RED_LIGHT_VERSION}"
            )
        body = doc.get("params")
        names = [
            f.name for f in fields(RedLightParams) if f.name != "info" and _ADDED_IN.get(f.name, 1) <= version
        ]
        if not isinstance(body, dict) or set(body) != set(names):
            raise ModelFileError(f"{where}: 'params' must hold exactly the keys {names}")
        for k, v in body.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ModelFileError(f"{where}: params.{k} = {v!r} is not a finite number")
        for k in ("timing_sd0_s", "reach_m", "naive_comfort_decel_mps2", "naive_a_max_mps2"):
            if body[k] <= 0:
                raise ModelFileError(f"{where}: params.{k} = {body[k]!r} must be > 0")
        for k in ("timing_sd1", "min_speed_mps", "ttb_margin_s"):
            if body[k] < 0:
                raise ModelFileError(f"{where}: params.{k} = {body[k]!r} must be >= 0")
        info = doc.get("info", {})
        if not isinstance(info, dict):
            raise ModelFileError(f"{where}: 'info' must be an object")
        return RedLightParams(**{k: float(v) for k, v in body.items()}, info=info)

    def save(self, path: Path) -> None:
        tmp = Path(path).with_name(Path(path).name + ".partial")
        tmp.write_text(json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n")
        tmp.replace(path)

    @staticmethod
    def load(path: Path) -> RedLightParams:
        try:
            doc = json.loads(Path(path).read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ModelFileError(f"{path}: cannot read the red-light parameters ({exc})") from None
        return RedLightParams.from_dict(doc, str(path))

    @staticmethod
    def load_beside(model_dir: Path) -> tuple[RedLightParams, Path | None]:
        """The model directory's ``red_light.json`` and its path, else the documented prior and
        None: what the trajectory stage uses, live and offline, when no file is named."""
        path = Path(model_dir) / RED_LIGHT_FILE
        return (RedLightParams.load(path), path) if path.is_file() else (RedLightParams(), None)


@dataclass(frozen=True)
class RedLightRisk:
    """The risk of one vehicle at one instant (times are absolute data time)."""

    vehicle_id: int
    stamp_s: float
    probability: float
    crossing_s: float
    """Predicted bar crossing (NaN if it is not predicted to cross)."""
    crossing_speed_mps: float
    red_onset_s: float
    p_pass: float
    p_late_given_pass: float
    p_no_stop: float


def applicable(st: ApproachState, params: RedLightParams) -> bool:
    """Upstream, within reach, moving, facing yellow or red with known timing."""
    return (
        (st.phase.is_yellow or st.phase.is_red)
        and math.isfinite(st.distance_to_stop_bar_m)
        and 0.0 < st.distance_to_stop_bar_m <= params.reach_m
        and math.isfinite(st.speed_mps)
        and st.speed_mps >= params.min_speed_mps
        and math.isfinite(red_onset_of(st))
    )


def red_onset_of(st: ApproachState) -> float:
    """Onset of the red this vehicle faces: the end of its yellow, or the current red's start."""
    if st.phase.is_red:
        return st.stamp_s - st.phase_elapsed_s if math.isfinite(st.phase_elapsed_s) else st.stamp_s
    if st.phase.is_yellow:
        rem = st.yellow_remaining_s if math.isfinite(st.yellow_remaining_s) else st.phase_remaining_s
        return st.stamp_s + rem if math.isfinite(rem) else math.nan
    return math.nan


def required_deceleration(distance_m: float, speed_mps: float) -> float:
    """Deceleration that stops the front at the bar, v^2 / (2 d), capped at 20 m/s^2."""
    return min(speed_mps**2 / (2.0 * max(distance_m, 0.05)), 20.0)


def path_crossing(traj: PredictedTrajectory) -> tuple[float, float]:
    """(absolute time, speed) at which a predicted path's front reaches the bar; beyond its end
    at its last speed; (NaN, NaN) if it ends slower than ``MIN_CROSSING_SPEED_MPS``."""
    d = traj.distance_to_stop_bar_m
    t = traj.stamp_s + traj.t_s
    if len(d) == 0:
        return math.nan, math.nan
    t_prev = traj.stamp_s + float(traj.t_s[0]) - traj.dt_s
    for k in range(len(d)):
        dk = float(d[k])
        if not math.isfinite(dk):
            return math.nan, math.nan
        if dk <= 0.0:
            if k == 0:
                return float(t[0]), float(traj.speed_mps[0])
            frac = float(d[k - 1]) / (float(d[k - 1]) - dk)
            return (
                float(t[k - 1] + frac * (t[k] - t[k - 1])),
                float(traj.speed_mps[k - 1] + frac * (traj.speed_mps[k] - traj.speed_mps[k - 1])),
            )
        t_prev = float(t[k])
    v_last = float(traj.speed_mps[-1])
    if not (math.isfinite(v_last) and v_last >= MIN_CROSSING_SPEED_MPS):
        return math.nan, math.nan
    return t_prev + float(d[-1]) / v_last, v_last


def _phi(z: float) -> float:
    return 0.5 * math.erfc(-z / math.sqrt(2.0))


def _sigmoid(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z)) if z >= 0 else math.exp(z) / (1.0 + math.exp(z))


def must_stop(st: ApproachState) -> bool:
    """At its current speed the vehicle would reach the bar after red onset: it has to stop."""
    return st.stamp_s + st.distance_to_stop_bar_m / max(st.speed_mps, 0.1) > red_onset_of(st)


def speed_ratio(st: ApproachState) -> float:
    """Speed over the approach's limit (1 where the limit is unknown)."""
    lim = st.speed_limit_mps
    return st.speed_mps / lim if math.isfinite(lim) and lim > 0.0 else 1.0


def stop_features(st: ApproachState, params: RedLightParams) -> list[float]:
    """(required deceleration v^2/(2d), current acceleration, the naive rule's test as 0/1 at
    ``params``' constants, speed over the limit) of the stopping logistic."""
    a = st.accel_mps2 if math.isfinite(st.accel_mps2) else 0.0
    rule = 1.0 if naive_rule(st, params) else 0.0
    return [required_deceleration(st.distance_to_stop_bar_m, st.speed_mps), a, rule, speed_ratio(st)]


def p_no_stop(st: ApproachState, params: RedLightParams) -> float:
    """P(a vehicle that has to stop cannot or does not stop before the bar); 0 for one that
    reaches the bar before red at its current speed (it does not have to stop)."""
    if not must_stop(st):
        return 0.0
    req, a, rule, ratio = stop_features(st, params)
    return _sigmoid(
        params.brake_intercept
        + params.brake_required_coef * req
        + params.brake_accel_coef * a
        + params.brake_rule_coef * rule
        + params.brake_speed_ratio_coef * ratio
    )


def p_late(crossing_s: float, now_s: float, red_onset_s: float, params: RedLightParams) -> float:
    """P(an actual crossing predicted for ``crossing_s`` happens after ``red_onset_s``)."""
    if not math.isfinite(crossing_s):
        return 0.0
    sd = params.timing_sd0_s + params.timing_sd1 * max(crossing_s - now_s, 0.0)
    return _phi((crossing_s + params.timing_bias_s - red_onset_s) / sd)


def assess(
    st: ApproachState,
    modes: Sequence[PredictedTrajectory],
    params: RedLightParams,
    intention: IntentionEstimate | None,
) -> RedLightRisk | None:
    """The risk of one vehicle from its state, its intention and its published modes' PASS path
    (None: not applicable). P(pass) is the intention's (``core.modes.intention_modes``),
    not the published PASS mode's, which already holds the stopping term's share."""
    if not applicable(st, params):
        return None
    pass_traj = next((m for m in modes if m.mode == Intention.PASS), None)
    p_pass = pass_probability(intention_modes(st, intention))
    t_pass, v_pass = path_crossing(pass_traj) if pass_traj is not None else (math.nan, math.nan)
    return risk_from(st, p_pass, t_pass, v_pass, params)


def risk_from(
    st: ApproachState, p_pass: float, t_pass: float, v_pass: float, params: RedLightParams
) -> RedLightRisk:
    """The risk from the stages' outputs: P(pass) and the PASS path's crossing (time, speed)."""
    red_at = red_onset_of(st)
    p_pass = min(max(p_pass, 0.0), 1.0) if math.isfinite(p_pass) else 0.5
    late = p_late(t_pass, st.stamp_s, red_at, params)
    no_stop = p_no_stop(st, params)
    run_pass, run_stop = p_pass * late, (1.0 - p_pass) * no_stop
    if run_pass >= run_stop and math.isfinite(t_pass):
        crossing, speed = t_pass, v_pass
    else:
        crossing = st.stamp_s + st.distance_to_stop_bar_m / max(st.speed_mps, 0.1)
        speed = st.speed_mps
    return RedLightRisk(
        vehicle_id=st.vehicle_id,
        stamp_s=st.stamp_s,
        probability=min(max(run_pass + run_stop, 0.0), 1.0),
        crossing_s=crossing,
        crossing_speed_mps=speed,
        red_onset_s=red_at,
        p_pass=p_pass,
        p_late_given_pass=late,
        p_no_stop=no_stop,
    )


# -- the rules an engineer would use -----------------------------------------------------------


def _cannot_reach(st: ApproachState, params: RedLightParams) -> bool:
    """The naive rule's reach test: the bar is farther than the vehicle gets before red
    accelerating at ``naive_a_max_mps2`` up to 1.1 x the speed limit."""
    remaining = max(red_onset_of(st) - st.stamp_s, 0.0)
    limit = st.speed_limit_mps if math.isfinite(st.speed_limit_mps) and st.speed_limit_mps > 0 else 15.65
    reach = float(
        max_travel_distance(
            np.array([st.speed_mps]), np.array([remaining]), np.array([1.1 * limit]), params.naive_a_max_mps2
        )[0]
    )
    return reach < st.distance_to_stop_bar_m


def naive_parts(st: ApproachState, params: RedLightParams) -> tuple[float, bool] | None:
    """The naive rule's two tests of an applicable vehicle (None otherwise): the deceleration it
    needs to stop at the bar, v^2/(2d), and whether it cannot reach the bar before red. Apart so
    that an evaluation can sweep the comfortable deceleration without recomputing the reach."""
    if not applicable(st, params):
        return None
    return required_deceleration(st.distance_to_stop_bar_m, st.speed_mps), _cannot_reach(st, params)


def naive_rule(st: ApproachState, params: RedLightParams) -> bool:
    """Runner iff it cannot stop at the comfortable deceleration and cannot reach the bar
    before red accelerating at ``naive_a_max_mps2`` up to 1.1 x the speed limit (the reach is
    computed only where the first test holds: this runs per vehicle per cycle)."""
    return (
        applicable(st, params)
        and required_deceleration(st.distance_to_stop_bar_m, st.speed_mps) > params.naive_comfort_decel_mps2
        and _cannot_reach(st, params)
    )


def late_by(st: ApproachState) -> float:
    """How long after red onset the vehicle reaches the bar at its current speed [s]."""
    return st.stamp_s + st.distance_to_stop_bar_m / st.speed_mps - red_onset_of(st)


def time_to_bar_rule(st: ApproachState, params: RedLightParams) -> bool:
    """Runner iff, at its current speed, it reaches the bar after red onset but at most
    ``ttb_margin_s`` after it (a vehicle arriving later has time to stop)."""
    if not applicable(st, params):
        return False
    return 0.0 < late_by(st) <= params.ttb_margin_s


# -- warnings and the all-red advice (what the trajectory node publishes) ----------------------


@dataclass(frozen=True)
class RedLightWarning:
    """One vehicle likely to enter on red, at one prediction instant."""

    intersection_id: int
    direction: int
    movement: int
    signal_group: int
    vehicle_id: int
    probability: float
    crossing_s: float
    crossing_speed_mps: float
    distance_to_stop_bar_m: float
    warning_s: float


@dataclass(frozen=True)
class AllRedAdvice:
    """Per intersection: hold the all-red until the warned vehicles have cleared."""

    intersection_id: int
    extension_advised: bool
    duration_s: float
    vehicle_ids: tuple[int, ...]


@dataclass(frozen=True)
class WarningConfig:
    """When to warn and how long an all-red extension is advised."""

    threshold: float = DEFAULT_WARNING_THRESHOLD
    """Warn at or above this probability."""
    clearance_m: float = 20.0
    """Distance past the stop bar a warned vehicle must cover (plus its length) to have cleared
    the conflict area."""
    max_extension_s: float = 3.0
    """Cap on the advised all-red extension [s]."""


def red_light_warnings(
    states: Sequence[ApproachState],
    predictions: Sequence[PredictedTrajectory],
    intentions: Mapping[int, IntentionEstimate],
    params: RedLightParams,
    config: WarningConfig,
    now_s: float,
) -> tuple[list[RedLightWarning], list[AllRedAdvice]]:
    """Warnings for every applicable vehicle at or above the threshold, and the advice for every
    intersection in ``states`` (not advised where nobody is warned). The advised duration runs
    from ``now_s`` until the latest warned vehicle's rear is predicted ``clearance_m`` past the bar
    at its predicted crossing speed, capped at ``max_extension_s``."""
    modes: dict[int, list[PredictedTrajectory]] = {}
    for p in predictions:
        modes.setdefault(p.vehicle_id, []).append(p)
    warnings: list[RedLightWarning] = []
    clear_until: dict[int, float] = {}
    warned: dict[int, list[int]] = {}
    for st in states:
        risk = assess(st, modes.get(st.vehicle_id, ()), params, intentions.get(st.vehicle_id))
        if risk is None or risk.probability < config.threshold:
            continue
        warnings.append(
            RedLightWarning(
                st.intersection_id, st.direction, st.movement, st.signal_group, st.vehicle_id,
                risk.probability, risk.crossing_s, risk.crossing_speed_mps,
                st.distance_to_stop_bar_m, st.stamp_s,
            )
        )  # fmt: skip
        speed = max(risk.crossing_speed_mps if math.isfinite(risk.crossing_speed_mps) else 0.0, 1.0)
        crossing = risk.crossing_s if math.isfinite(risk.crossing_s) else now_s
        cleared = crossing + (config.clearance_m + st.length_m) / speed
        clear_until[st.intersection_id] = max(clear_until.get(st.intersection_id, -math.inf), cleared)
        warned.setdefault(st.intersection_id, []).append(st.vehicle_id)
    advice = []
    for iid in sorted({s.intersection_id for s in states}):
        if iid in clear_until:
            duration = min(max(clear_until[iid] - now_s, 0.0), config.max_extension_s)
            advice.append(AllRedAdvice(iid, True, duration, tuple(sorted(warned[iid]))))
        else:
            advice.append(AllRedAdvice(iid, False, 0.0, ()))
    return warnings, advice
