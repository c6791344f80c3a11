"""Online trajectory prediction for every vehicle on every approach (paper IV-C).

What is published per vehicle (``PredictedTrajectory`` per mode): the modes and probabilities
of ``core.modes`` -- PASS only past the bar or on green; on yellow and red the
intention's PASS/STOP, with the share of STOP that cannot or does not stop before the bar moved
to PASS when the red-light model's stopping term is given (``stopping``); without a usable
signal state PASS and STOP at 0.5 each, every status starting "no signal state", a vehicle
standing with no leader, or behind a standing leader, held where it is (in both modes) until
its leader moves.

Vehicles are predicted front to back per lane; a follower's car-following term uses the
leader's prediction in its most likely mode (constant-speed extrapolation beyond its end, or
from the follower's measured gap and leader speed when the leader is not predicted). Solver
failure, NaN input or an exhausted cycle budget give a constant-velocity trajectory with
``fallback=True`` and ``status`` naming the reason; ``predict`` itself never raises for data.
"""

from __future__ import annotations

import math
import time
from collections import defaultdict, deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from yieldpred_ros.core.geometry import Approach, IntersectionMap
from yieldpred_ros.core.modes import Modes, intention_modes, with_cannot_stop
from yieldpred_ros.core.red_light import RedLightParams, applicable, p_no_stop
from yieldpred_ros.core.trajectory.baseline import constant_velocity
from yieldpred_ros.core.trajectory.condensed import single_threaded_blas
from yieldpred_ros.core.trajectory.driver_lambda import DriverLambdaConfig, DriverLambdaTracker
from yieldpred_ros.core.trajectory.kernels import combine_k
from yieldpred_ros.core.trajectory.optimizer import (
    OptimizerConfig,
    ProblemInput,
    TrajectoryOptimizer,
    WarmStart,
)
from yieldpred_ros.core.trajectory.queue import QueueConfig, QueueSlot, launch_step, queue_slot, red_end_time
from yieldpred_ros.core.trajectory.reference import (
    LIMIT,
    ReferenceSpeedConfig,
    reference_speed,
    speed_trend,
    trailing_mean,
)
from yieldpred_ros.core.trajectory.turns import TURN_MIN_HEADING_RAD, along_curve, exit_approach, turn_curve
from yieldpred_ros.core.trajectory.uncertainty import UncertaintyModel
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import (
    ApproachState,
    FloatArray,
    IntArray,
    Intention,
    IntentionEstimate,
    PredictedTrajectory,
)

CA_BLEND = 0.4
"""Default ``PredictorConfig.ca_blend``, chosen on the development replay (seed 4, first 20
minutes, the combination applied to the scored paths of one replay of the chain) among 0.2-0.5
for the lowest every-vehicle ADE: 0.605 m alone, 0.568 / 0.558 / 0.553 / 0.557 m at 0.2 / 0.3 /
0.4 / 0.5 (constant acceleration 0.664 m); vehicles that stopped do best at 0.2 (0.751 m,
0.772 m at 0.4), vehicles that went through at 0.4 (1.289 m; constant velocity 1.269 m)."""

CA_BLEND_STOP = 0.7
"""Default ``PredictorConfig.ca_blend_stop``: the STOP mode's weight. Chosen on the development
replay (seed 4, first 20 minutes, ``tools/dev_breakdown.py --config``, the shipped models of
2026-12-20) as the one best for vehicles that went through (the class whose target was still
missed) among those no worse over every vehicle than 0.4 for both modes. STOP weight 0.2 /
0.4 / 0.55 / 0.7 (PASS 0.4): every vehicle 0.551 / 0.546 / 0.545 / 0.545 m, went through
1.178 / 1.143 / 1.122 / 1.106 m (constant velocity 1.213 m; most of the gain on those whose
most likely mode was STOP: 1.591 -> 1.424 m), stopped 0.720 / 0.713 / 0.718 / 0.735 m (IDM
1.084 m). A larger PASS weight helps over every vehicle and costs those that went through (PASS
0.5 / 0.6 with STOP 0.55: every vehicle 0.539 / 0.538 m, went through 1.136 / 1.152 m)."""

CA_BLEND_ACCELS = ("reported", "speed_trend", "speed_trend_pass", "blend")
"""Values of ``PredictorConfig.ca_blend_accel``."""
INITIAL_ACCELS = ("reported", "speed_trend", "blend")
"""Values of ``PredictorConfig.initial_accel``."""

MOVING_MIN_SPEED_MPS = 0.3
"""A vehicle at least this fast is moving (the evaluation's moving / standing split)."""
CA_BLEND_MIN_SPEED_MPS = MOVING_MIN_SPEED_MPS
"""Only moving vehicles' paths are combined: for one standing at the head of a green queue
constant acceleration says it stays."""


@dataclass(frozen=True)
class PredictorConfig:
    """Online prediction settings."""

    optimizer: OptimizerConfig = field(default_factory=OptimizerConfig)
    """Problem (2); must match the one the weights were learned with."""
    queue: QueueConfig = field(default_factory=QueueConfig)
    """Stop target and launch model."""
    driver_lambda: DriverLambdaConfig = field(default_factory=DriverLambdaConfig)
    """Online lambda sampling."""
    update_lambda: bool = True
    """Sample lambda online (False: every driver is the learned average, lambda = 0.5)."""
    lambda_max_distance_m: float = 120.0
    """Sample lambda only for vehicles closer than this to the bar (budget) [m]."""
    consistent_leader_modes: bool = True
    """A follower's PASS hypothesis follows its leader's PASS prediction (it cannot go through
    behind a leader that stops); False: every mode follows the leader's most likely one."""
    hold_standing: bool = True
    """With a signal state, a standing vehicle behind a standing leader, or standing past the
    bar, is predicted to stay until its leader moves (False: the optimiser decides)."""
    unknown_signal_green_weights: bool = True
    """Without a signal state the PASS hypothesis uses the weights learned on green (driving
    with no light to react to: free flow and car following), not those of drivers hurrying
    through a yellow (False: the yellow pass weights, as before)."""
    initial_accel: str = "reported"
    """The optimiser's initial acceleration: "reported" (the state's, from the tracker or the
    perception stage's estimate), "speed_trend" (the least-squares slope of the vehicle's own
    observed speeds over ``accel_window_s``: trackers whose accelerations are noise) or
    "blend" (their mean). On the real CommonRoad clips "speed_trend" was worse than "reported"
    on every network (Lankershim-1 moving vehicles 1.84 vs 1.79 m ADE); on the ngsim noise
    profile's development replay too (every vehicle 1.223 m with it and ``ca_blend_accel``
    "speed_trend", 1.194 m with the latter alone)."""
    accel_window_s: float = 1.0
    """Window of the speed trend [s]."""
    reference_smoothing_s: float = 0.0
    """The observed reference speed (the highest speed over the reference's window) taken from
    the speeds' trailing mean over this window [s]; 0: the speeds as reported. With noisy speeds
    the highest sample is the noise's: with the ``ngsim`` profile (speed sd 0.5 m/s) it sat
    ~0.6 m/s above the true speed, and fast followers overshot (along-track bias at 3 s +0.68 m
    on green, IDM +0.14 m). ``config/noisy_tracker.yaml`` sets 1 s (the speed trend's window).
    Noisy development replay (seed 4, first 10 minutes, with that overlay): every vehicle
    1.134 -> 1.121 m (0.5 s: 1.129 m), moving 1.322 -> 1.301 m (IDM 1.317 m). Not the default:
    on the clean replay 0.533 -> 0.536 m (the real clips 1.010 -> 1.005 m)."""
    launch_reference: bool = True
    """With the observed reference speed: a vehicle slower than half the limit whose reported
    acceleration is above the reference's ``accel_mps2`` is getting up to speed (a queue head
    at its launch, whose last second of speeds is still flat), so its target is the limit.
    False (before): its target was its highest recent speed, ~0, and a queue head pulling away
    at 2.5-3 m/s^2 was predicted to go ~3 m in 3 s where it went ~11 m. Chosen on the
    development replays (``tools/dev_breakdown.py``, first 20 minutes; shipped models): seed 4
    every vehicle 0.527 -> 0.521 m, standing 0.156 -> 0.148 m, standing and accelerating 1.745
    -> 1.202 m; the other corridor's development seed 6 0.492 -> 0.485, 0.138 -> 0.126 m."""
    launch_blend: bool = True
    """A launching vehicle (``launch_reference``'s test) is combined with constant acceleration
    at its reported acceleration, though slower than ``CA_BLEND_MIN_SPEED_MPS`` (False: not
    combined, as before). With ``launch_reference``, on the same replays: seed 4 every vehicle
    0.519 m, standing 0.144 m, standing and accelerating 0.952 m (constant acceleration 0.782
    m); seed 6 of the other corridor 0.483, 0.122 m (constant acceleration 0.127 m on standing
    vehicles, which it beat before); the real CommonRoad clips every vehicle 1.039 -> 1.006 m,
    moving 1.684 -> 1.634 m (constant velocity 1.860 m)."""
    align_below_mps: float = 1.0
    """Before the bar, a vehicle slower than this (the association's
    ``heading_check_min_speed_mps``) is taken to point along its approach: its reported heading
    is used neither for its path nor for the front-to-centre offset of its points. 0: the
    reported heading always (as before). A heading from the motion of a near-standing vehicle
    is noise (NGSIM files have none; the converter derives it): a standing vehicle's |heading|
    averaged 0.26 rad on the noisy development replay, and the offset put its points 0.36 m off
    sideways on average (IDM, which maps along the axis, 0.20 m). Development replay seed 4,
    first 10 minutes (``tools/dev_breakdown.py``): with the ``ngsim`` noise and
    ``config/noisy_tracker.yaml``'s settings every vehicle 1.194 -> 1.165 m (IDM 1.155 m),
    standing at red or yellow 0.683 -> 0.574 m (IDM 0.540 m); clean 0.536 -> 0.533 m, standing
    at red or yellow 0.088 -> 0.077 m (IDM 0.080 m). On the real CommonRoad clips, whose
    orientations are measured, 1.006 -> 1.010 m (standing 0.138 -> 0.147 m, constant velocity
    0.162 m); 0.3 m/s gave the same on both."""
    align_past_bar: bool = False
    """``align_below_mps`` applies past the stop bar too (False: before the bar only). For a
    tracker whose headings are noise (``config/noisy_tracker.yaml``): with the ``ngsim`` noise,
    that overlay and ``align_below_mps`` 50 (development replay seed 4, first 10 minutes,
    ``tools/dev_breakdown.py --truth``) every vehicle 1.143 -> 1.134 m (IDM 1.155 m), standing
    past the bar 1.164 -> 1.029 m. Not for trackers that measure orientation: past the bar
    vehicles turn (``past_bar_heading``, which it contradicts)."""
    past_bar_heading: bool = False
    """Past the stop bar (inside the junction, where the approach's axis no longer describes the
    road: turning vehicles), a moving vehicle's solved path keeps its step lengths but is laid
    along the vehicle's current heading, as constant velocity does; False (default): along the
    approach's axis, where the optimiser's heading cost steers it back. For trackers that
    measure orientation. On the real CommonRoad clips (measured orientations;
    ``tools/dev_breakdown.py`` on ``real_check``'s bags), 22 of the 98 moving predictions past
    the bar turn more than 0.2 rad in 3 s, and the approach's axis put them 3.1 m off sideways
    on average (constant velocity 1.9 m): moving vehicles 1.634 -> 1.596 m (constant velocity
    1.860 m). On the simulator, whose headings come from the motion (NGSIM files have none),
    it is worse (development replay seed 4, first 10 minutes, every vehicle 0.536 -> 0.541 m;
    with the ``ngsim`` noise 1.194 -> 1.212 m): a heading from motion lags the turn and carries
    the position noise (its sign matched the coming turn's in 53 % of such predictions), so it
    is off by default. Following the heading's rate of turn was worse on the real clips too
    (1.659 m)."""
    past_bar_turns: bool = True
    """Past the stop bar, a moving vehicle whose heading (as the path uses it: not where
    ``align_past_bar`` aligns it) is ``TURN_MIN_HEADING_RAD`` (0.15 rad) or more off its
    approach's axis is predicted to turn that way by a quarter turn onto the departure road of
    the approach that runs the way it turns (``core.trajectory.turns``: from the map's
    approaches, no lanelets through the junction needed), its solved step lengths laid along
    the curve and held to a comfortable lateral acceleration there; False: as
    ``past_bar_heading`` says (before 2026-12-24). On the real CommonRoad clips
    (development; ``tools/dev_breakdown.py`` on ``tools/real_check.sh``'s bags) the 22 moving
    predictions past the bar that turn more than 0.3 rad in 3 s were 3.68 m along the axis
    (constant velocity 2.56 m), 3.16 m with ``past_bar_heading``, 2.35 m with the turn and
    2.21 m with both; moving vehicles 1.595 -> 1.481 m (constant velocity 1.860 m). Development replay seed 4,
    first 10 minutes (``tools/dev_breakdown.py``): every vehicle 0.533 -> 0.527 m clean, 1.243
    -> 1.240 m with the ``ngsim`` noise (defaults)."""
    cannot_stop_passes: bool = True
    """With the red-light model's stopping term (``TrajectoryPredictor(stopping=...)``), the
    share of a STOP hypothesis that cannot or does not stop before the bar is published as PASS
    (``core.modes``); False: the intention's probabilities as they are (the paper)."""
    ca_blend: float = CA_BLEND
    """Forecast combination: each solved mode's path (positions, speeds and accelerations, front
    bumper in road coordinates) is ``(1 - w)`` the optimiser's plus ``w`` constant acceleration's from the
    same state (its gain capped so it does not pass ``max(v0, speed limit)`` within the
    horizon; a STOP path never beyond the optimiser's own stop). The two err in different ways:
    the optimiser knows the bar, the leader and the driver's target speed, the measured
    acceleration knows what the driver is doing now. 0: the optimiser's paths alone (the
    paper). Vehicles slower than ``CA_BLEND_MIN_SPEED_MPS``, fallbacks and the lambda fits are
    left as they are."""
    ca_blend_accel: str = "speed_trend_pass"
    """The acceleration constant acceleration's part of the combination runs on (``CA_BLEND_ACCELS``):
    "reported" (the state's), "speed_trend" (the least-squares slope of the vehicle's own
    observed speeds over ``accel_window_s``; the state's where the history is shorter), "blend"
    (their mean) or "speed_trend_pass" (the trend for PASS and single-mode paths, the reported
    one for STOP paths: braking shows in the reported acceleration before it shows in a 1 s
    trend). Chosen on the development replay (seed 4, first 20 minutes, ``tools/dev_breakdown.py
    --config``): reported / speed_trend / blend / speed_trend_pass, every vehicle 0.545 / 0.529
    / 0.531 / **0.527** m, went through 1.106 / 1.048 / 1.077 / **1.029** m, stopped **0.735** /
    0.814 / 0.772 / **0.735** m; with the ``ngsim`` tracker-noise profile (seed 4 noisy, models
    trained on noisy seed 1, scored against the clean positions) every vehicle 1.301 m reported,
    1.194 m speed_trend, 1.220 m speed_trend_pass (IDM 1.137 m): for such a tracker
    "speed_trend" (its STOP paths then lag a braking driver by about half a second). The
    simulator's drivers dawdle (SUMO's sigma): an instant's acceleration says less about the
    next 3 s than the last second's trend."""
    ca_blend_stop: float = CA_BLEND_STOP
    """The same weight for STOP-mode paths (``ca_blend`` is that of the PASS mode and of a
    single mode): a vehicle told to stop that does not is what constant acceleration catches."""
    reference_speed: str = "weights"
    """The PASS mode's target speed (``core.trajectory.reference``): "weights" (what the weights
    were learned with, ``TrajectoryWeights.reference``), or "limit" / "observed" to override
    that (ablations; the weights then meet a target they were not learned for)."""
    lambda_budget_s: float = 0.25
    """Lambda updates start only while a cycle has run less than this [s]: they come after every
    vehicle is predicted and would otherwise stretch each loaded cycle to ``cycle_budget_s``;
    the ones left wait for the next cycle, longest waiting first. Only without
    ``lambda_after_publish``: after publishing they delay nothing but the next cycle, so the
    cycle budget alone bounds them (counted from the cycle's start, publishing included)."""
    min_lambda_updates: int = 8
    """Lambda updates done per cycle even past ``lambda_budget_s`` (not past the cycle budget),
    so an overloaded cycle still refreshes some drivers' lambda, longest waiting first."""
    cycle_budget_s: float = 0.45
    """Wall-time budget of one predict call [s]: vehicles left over get flagged CV, and lambda
    updates (done after every vehicle is predicted, nearest to the bar first) stop there. Below
    the node's 0.5 s period by the ~20-50 ms that merging and publishing take."""
    lambda_after_publish: bool = False
    """False: ``predict`` ends with the lambda updates (offline evaluation). True (the live
    node): ``predict`` returns once every vehicle is predicted and the caller runs the updates
    with ``finish_cycle`` after publishing; they only change the next cycle's predictions, so
    the published ones are the same and reach subscribers the updates' time (up to ~0.13 s at
    200 vehicles) sooner. The updates then stop at ``cycle_budget_s`` from the cycle's start;
    ``lambda_budget_s`` does not apply (nothing waits for them)."""


@dataclass(frozen=True)
class _LambdaJob:
    """What the lambda updates after a ``predict`` need (run by ``finish_cycle``)."""

    order: list[tuple[Approach | None, ApproachState]]
    now_s: float
    t_cycle: float
    """perf_counter at the cycle's start: the budgets count from there."""
    top_modes: Mapping[int, Intention]
    """Each vehicle's most likely mode this cycle, which its lambda is fitted in (computed once,
    in ``predict``: the stopping term of the modes calls the red-light model)."""
    budget_s: float
    """Where the updates stop, from ``t_cycle``: this call's budget (``cycle_budget_s`` or the
    caller's lower one), also after publishing, so that they do not take the next cycle's
    processor (the soak that chose this: ``docs/notes/runtime.md``)."""


@dataclass(frozen=True)
class PredictorStats:
    """What the last ``predict`` call did."""

    n_vehicles: int = 0
    n_solves: int = 0
    n_fallbacks: int = 0
    n_lambda_updates: int = 0
    n_lambda_deferred: int = 0
    """Vehicles whose lambda update was due but waits for a later cycle (``lambda_budget_s``)."""
    n_closed_form: int = 0
    """Predictions given in closed form without a solve (standing in a queue, see ``_standing``)."""
    solve_ms_median: float = math.nan
    solve_ms_max: float = math.nan
    cycle_ms: float = math.nan
    loop_ms: float = math.nan
    """Wall time of the vehicle loop (every mode's solve or fallback)."""
    lambda_ms: float = math.nan
    """Wall time of the lambda updates after it (``lambda_budget_s``, ``min_lambda_updates``);
    with ``lambda_after_publish`` those of the previous cycle, run after it was published (so
    are ``n_lambda_updates`` and ``n_lambda_deferred``)."""
    uncertainty_ms: float = math.nan
    """Wall time of the position covariances."""
    pool_wait_ms: float = math.nan
    """In a pool: time waiting for the other workers' answers after this process's own share."""


@dataclass
class VehicleMemory:
    """What ``predict`` learned about one vehicle and reuses next cycle: its lambda (and when it
    was last re-chosen) and the warm starts of its solves per mode. Handed between the
    predictors of a pool (``core.trajectory.pool``) when the vehicle changes lanes."""

    lam: float | None
    lam_updated_s: float | None
    warm: dict[int, tuple[float, WarmStart]]
    warm_hist: dict[int, list[tuple[float, WarmStart]]]


@dataclass
class _Leader:
    s_rear: FloatArray | None  # rear s at points 1..N, most likely mode
    slot: QueueSlot | None
    pass_rear: FloatArray | None = None  # rear s in its PASS hypothesis, when it has one


def extend_to_horizon(s: FloatArray, v_last: float, n: int, dt_s: float) -> FloatArray:
    """Pad a (leader) position sequence to ``n`` points at constant speed ``v_last``."""
    if len(s) >= n:
        return s[:n]
    if len(s) == 0:
        raise ValueError("extend_to_horizon needs at least one known position")
    k = np.arange(1, n - len(s) + 1, dtype=np.float64)
    return np.concatenate([s, s[-1] + max(v_last, 0.0) * dt_s * k])


NO_SIGNAL_STATUS = "no signal state"
"""Status of every prediction made without a usable signal state for the vehicle."""


class TrajectoryPredictor:
    """Predicts PASS/STOP trajectories of every vehicle; keeps per-vehicle lambda and warm starts."""

    def __init__(
        self,
        weights: TrajectoryWeights,
        map: IntersectionMap,
        config: PredictorConfig | None = None,
        uncertainty: UncertaintyModel | None = None,
        stopping: RedLightParams | None = None,
    ):
        self.weights = weights
        self.uncertainty = uncertainty
        """Per-point position covariances of every prediction (None: published without)."""
        self.stopping = stopping
        """The red-light model whose stopping term corrects the mode probabilities (None: the
        intention's as they are; ``PredictorConfig.cannot_stop_passes``)."""
        self.map = map
        self.config = cfg = config or PredictorConfig()
        self.optimizer = TrajectoryOptimizer(cfg.optimizer)
        self._reference = self._reference_config(weights, cfg)
        for name, value, allowed in (
            ("ca_blend_accel", cfg.ca_blend_accel, CA_BLEND_ACCELS),
            ("initial_accel", cfg.initial_accel, INITIAL_ACCELS),
        ):
            if value not in allowed:
                raise ValueError(f"{name} must be one of {', '.join(allowed)}, not {value!r}")
        if cfg.align_past_bar and cfg.past_bar_heading:
            raise ValueError(
                "align_past_bar and past_bar_heading contradict each other (past the bar: the "
                "approach's axis, or the vehicle's heading): set one of them"
            )
        self._lambda_config = replace(
            cfg.driver_lambda, history_s=max(cfg.driver_lambda.history_s, self._reference.window_s)
        )  # the history also gives the reference speed: keep as much as its window needs
        self.lambdas = DriverLambdaTracker(self._lambda_config)
        self._warm: dict[tuple[int, int], tuple[float, WarmStart]] = {}
        # past warm starts per (vehicle, mode), oldest first: the lambda candidates start from
        # a state ``window_s`` old, and the solution made at that state is their warm start
        self._warm_hist: dict[tuple[int, int], deque[tuple[float, WarmStart]]] = {}
        self._steps_cache: dict[int, FloatArray] = {}
        self._last_states: dict[int, ApproachState] = {}
        self.last_stats = PredictorStats()
        self.last_solve_ms: FloatArray = np.zeros(0)
        """Every solve time of the last ``predict`` [ms] (``last_stats`` has their median)."""
        self._lambda_job: _LambdaJob | None = None
        self._lambda_done = (0, 0, math.nan)  # updates, deferred, ms of the last finished job

    @staticmethod
    def _reference_config(weights: TrajectoryWeights, cfg: PredictorConfig) -> ReferenceSpeedConfig:
        learned = weights.reference
        if cfg.reference_speed == "weights":
            return learned
        if cfg.reference_speed == "limit":
            return LIMIT
        if cfg.reference_speed == "observed":
            return learned if learned.kind == "observed" else replace(learned, kind="observed")
        raise ValueError(f"reference_speed must be weights, limit or observed, not {cfg.reference_speed!r}")

    # -- state ------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything keyed by time -- per-vehicle lambda and its history, warm starts,
        last states -- as when time restarts (a replay loop); weights, map and config stay."""
        self.lambdas = DriverLambdaTracker(self._lambda_config)
        self._warm.clear()
        self._warm_hist.clear()
        self._last_states.clear()
        self.last_stats = PredictorStats()
        self._lambda_job = None
        self._lambda_done = (0, 0, math.nan)

    def observe(self, states: Sequence[ApproachState]) -> None:
        """Every input cycle (10 Hz): history for the lambda update."""
        for s in states:
            self.lambdas.observe(s)
            self._last_states[s.vehicle_id] = s

    def expire(self, now_s: float) -> None:
        """Forget vehicles not seen for the lambda expiry time."""
        gone = set(self.lambdas.expire(now_s))
        for vid, st in list(self._last_states.items()):
            if vid in gone or now_s - st.stamp_s > self.config.driver_lambda.expiry_s:
                self._last_states.pop(vid, None)
        for key, (t, _) in list(self._warm.items()):
            if now_s - t > self.config.driver_lambda.expiry_s:
                self._warm.pop(key, None)
        keep = self.config.driver_lambda.history_s + 0.5
        for key, hist in list(self._warm_hist.items()):
            while hist and now_s - hist[0][0] > keep:
                hist.popleft()
            if not hist:
                self._warm_hist.pop(key, None)

    def take_vehicles(self, vehicle_ids: Sequence[int]) -> dict[int, VehicleMemory]:
        """Remove and return what ``predict`` keeps per vehicle (``VehicleMemory``), for another
        predictor to carry on with them (``give_vehicles``); observed history stays here."""
        out: dict[int, VehicleMemory] = {}
        for vid in vehicle_ids:
            lam, updated = self.lambdas.take(vid)
            warm: dict[int, tuple[float, WarmStart]] = {}
            hist: dict[int, list[tuple[float, WarmStart]]] = {}
            for mode in (int(Intention.PASS), int(Intention.STOP)):
                w = self._warm.pop((vid, mode), None)
                if w is not None:
                    warm[mode] = w
                h = self._warm_hist.pop((vid, mode), None)
                if h:
                    hist[mode] = list(h)
            out[vid] = VehicleMemory(lam, updated, warm, hist)
        return out

    def give_vehicles(self, memories: Mapping[int, VehicleMemory]) -> None:
        """Carry on with vehicles another predictor predicted until now (``take_vehicles``)."""
        for vid, m in memories.items():
            self.lambdas.give(vid, m.lam, m.lam_updated_s)
            for mode, w in m.warm.items():
                self._warm[(vid, mode)] = w
            for mode, h in m.warm_hist.items():
                self._warm_hist[(vid, mode)] = deque(h)

    def fallback_all(
        self,
        states: Sequence[ApproachState],
        intentions: Mapping[int, IntentionEstimate],
        now_s: float,
        reason: str,
    ) -> list[PredictedTrajectory]:
        """Flagged constant-velocity predictions of every mode of ``states`` (when whoever should
        have predicted them could not, e.g. a pool worker that died)."""
        out = []
        for st in states:
            ap = self.map.find(st.intersection_id, st.direction, st.movement)
            lam = self.lambdas.value(st.vehicle_id) if self.config.update_lambda else 0.5
            for mode, p in self.modes_for(st, intentions.get(st.vehicle_id)):
                out.append(self._fallback(st, ap, mode, p, lam, now_s, reason))
        return out

    # -- modes -------------------------------------------------------------------------------
    def modes_for(self, state: ApproachState, est: IntentionEstimate | None) -> Modes:
        """Modes to publish and their probabilities (``core.modes``)."""
        modes = intention_modes(state, est)
        params = self.stopping
        if params is None or not self.config.cannot_stop_passes or not applicable(state, params):
            return modes
        return with_cannot_stop(modes, p_no_stop(state, params))

    @staticmethod
    def signal_known(state: ApproachState) -> bool:
        return state.phase.is_green or state.phase.is_yellow or state.phase.is_red

    HOLD_SPEED_MPS = 0.3
    """Without a signal state, a vehicle slower than this behind a leader as slow (or with none)
    is held in place: it waits for a light nobody can see, or for its leader to move."""

    def _hold(self, st: ApproachState, by_id: Mapping[int, ApproachState]) -> bool:
        """Whether a standing vehicle is predicted to stay where it is for the whole horizon:
        without a signal state when it has no leader or a standing one; with one (and
        ``hold_standing``) behind a standing leader, or standing past the bar (in the junction,
        waiting for a gap or for traffic ahead). The queue head on green is not held."""
        if not (math.isfinite(st.speed_mps) and st.speed_mps < self.HOLD_SPEED_MPS):
            return False
        leader = by_id.get(st.leader_id) if st.has_leader else None
        lead_v = leader.speed_mps if leader is not None else st.leader_speed_mps
        leader_standing = st.has_leader and (not math.isfinite(lead_v) or lead_v < self.HOLD_SPEED_MPS)
        if not self.signal_known(st):
            return not st.has_leader or leader_standing
        if not self.config.hold_standing:
            return False
        return st.distance_to_stop_bar_m <= 0.0 or leader_standing

    # -- prediction ---------------------------------------------------------------------------
    def predict(
        self,
        states: Sequence[ApproachState],
        intentions: Mapping[int, IntentionEstimate],
        now_s: float,
        budget_s: float | None = None,
    ) -> list[PredictedTrajectory]:
        """One cycle: every vehicle's modes, front to back per lane, then the lambda updates.
        ``budget_s``: this cycle's loop budget when lower than ``cycle_budget_s`` (the live node
        leaves room for what it does after the loop, so that a cycle fits its period); the lambda
        updates stop there too."""
        with single_threaded_blas():  # once per cycle, not once per solve
            return self._predict(states, intentions, now_s, budget_s)

    def _predict(
        self,
        states: Sequence[ApproachState],
        intentions: Mapping[int, IntentionEstimate],
        now_s: float,
        budget_s: float | None,
    ) -> list[PredictedTrajectory]:
        t_cycle = time.perf_counter()
        cfg, n, dt = self.config, self.config.optimizer.horizon_steps, self.config.optimizer.dt_s
        budget = cfg.cycle_budget_s if budget_s is None else max(0.0, min(budget_s, cfg.cycle_budget_s))
        lanes: dict[tuple[int, int, int, int], list[ApproachState]] = defaultdict(list)
        for s in states:
            lanes[(s.intersection_id, s.direction, s.movement, s.lane)].append(s)
        out: list[PredictedTrajectory] = []
        solve_times: list[float] = []
        n_fb = 0
        n_short = 0
        leaders: dict[int, _Leader] = {}
        by_id = {s.vehicle_id: s for s in states}
        order: list[tuple[Approach | None, ApproachState]] = []
        for (iid, d, m, _lane), group in lanes.items():
            ap = self.map.find(iid, d, m)
            group.sort(
                key=lambda s: s.distance_to_stop_bar_m if math.isfinite(s.distance_to_stop_bar_m) else 1e9
            )
            order.extend((ap, s) for s in group)
        top_modes: dict[int, Intention] = {}
        for ap, st in order:
            est = intentions.get(st.vehicle_id)
            modes = self.modes_for(st, est)
            top_modes[st.vehicle_id] = max(modes, key=lambda mp: mp[1])[0]
            over_budget = time.perf_counter() - t_cycle > budget
            lead = self._leader_future(st, by_id, leaders, n, dt)
            red_end = red_end_time(st, cfg.queue)
            leader_state = by_id.get(st.leader_id) if st.has_leader else None
            slot = queue_slot(st, leader_state, lead.slot if lead else None, red_end, cfg.queue)
            lam = self.lambdas.value(st.vehicle_id) if cfg.update_lambda else 0.5
            best_p, best_traj, best_mode = -1.0, None, Intention.PASS
            pass_traj: PredictedTrajectory | None = None
            for mode, p in modes:
                reason = self._bad_input(st, ap)
                if reason is None and over_budget:
                    reason = "cycle budget exhausted"
                if reason is not None:
                    traj = self._fallback(st, ap, mode, p, lam, now_s, reason)
                    n_fb += 1
                else:
                    assert ap is not None
                    rear = lead.s_rear if lead else None
                    pass_lead = lead.pass_rear if lead and cfg.consistent_leader_modes else None
                    if mode == Intention.PASS and pass_lead is not None:
                        rear = pass_lead  # to go through, the leader must go through too
                    inp = self._problem(st, mode, lam, rear, slot, now_s)
                    key = (st.vehicle_id, int(mode))
                    held = self._hold(st, by_id)
                    if held or self._standing(inp):
                        traj = self._standing_msg(st, ap, mode, p, lam, now_s, inp, held)
                        n_short += 1
                        out.append(traj)
                        if p > best_p:
                            best_p, best_traj, best_mode = p, traj, mode
                        continue
                    warm = None
                    if key in self._warm:
                        t_w, w = self._warm[key]
                        warm = w.shifted(round((st.stamp_s - t_w) / dt), n)
                    sol = self.optimizer.solve(inp, warm)
                    solve_times.append(sol.solve_time_s)
                    if sol.success:
                        self._warm[key] = (st.stamp_s, sol.warm)
                        self._warm_hist.setdefault(key, deque()).append((st.stamp_s, sol.warm))
                        status = "ok" if self.signal_known(st) else NO_SIGNAL_STATUS
                        path = self._combined(st, ap, mode, sol.x, sol.y, sol.v, sol.a)
                        path, psi = self._past_bar_path(st, ap, path, sol.psi)
                        traj = self._to_msg(st, ap, mode, p, lam, now_s, *path, psi, status=status)
                    else:
                        self._warm.pop(key, None)
                        traj = self._fallback(st, ap, mode, p, lam, now_s, f"solver: {sol.status}")
                        n_fb += 1
                out.append(traj)
                if mode == Intention.PASS:
                    pass_traj = traj
                if p > best_p:
                    best_p, best_traj, best_mode = p, traj, mode
            if best_traj is not None:
                stop_slot = slot if best_mode == Intention.STOP else None
                best_rear = self._rear(best_traj, st)
                pass_rear = best_rear if pass_traj is best_traj else self._rear(pass_traj, st)
                leaders[st.vehicle_id] = _Leader(best_rear, stop_slot, pass_rear)
        t_loop = time.perf_counter()
        if self.uncertainty is not None:
            out = self.uncertainty.apply(out, by_id)
        t_unc = time.perf_counter()
        job = _LambdaJob(order, now_s, t_cycle, top_modes, budget)
        self._lambda_job = job if cfg.update_lambda else None
        if not cfg.lambda_after_publish:
            self.finish_cycle()
        n_lam, n_deferred, lam_ms = self._lambda_done
        ms = np.asarray(solve_times) * 1e3
        self.last_solve_ms = ms
        self.last_stats = PredictorStats(
            n_vehicles=len(order),
            n_solves=len(solve_times),
            n_fallbacks=n_fb,
            n_lambda_updates=n_lam,
            n_lambda_deferred=n_deferred,
            n_closed_form=n_short,
            solve_ms_median=float(np.median(ms)) if len(ms) else math.nan,
            solve_ms_max=float(np.max(ms)) if len(ms) else math.nan,
            cycle_ms=(time.perf_counter() - t_cycle) * 1e3,
            loop_ms=(t_loop - t_cycle) * 1e3,
            lambda_ms=lam_ms,
            uncertainty_ms=(t_unc - t_loop) * 1e3,
        )
        return out

    def finish_cycle(self) -> None:
        """The lambda updates of the last ``predict`` (``PredictorConfig.lambda_after_publish``;
        without it ``predict`` calls this itself). Their counts and time are in the next
        ``last_stats`` when deferred. Nothing to do: returns at once."""
        job, self._lambda_job = self._lambda_job, None
        if job is None:
            return
        with single_threaded_blas():
            self._lambda_done = self._update_lambdas(job)

    def _update_lambdas(self, job: _LambdaJob) -> tuple[int, int, float]:
        cfg, t0 = self.config, time.perf_counter()
        n_lam = n_deferred = 0
        due = [
            (ap, st)
            for ap, st in job.order
            if ap is not None
            and 0.0 < st.distance_to_stop_bar_m < cfg.lambda_max_distance_m
            and self.lambdas.due(st.vehicle_id, job.now_s)
        ]
        # longest waiting first, then nearest the bar: under load every vehicle gets its turn
        due.sort(key=lambda o: (self.lambdas.last_update(o[1].vehicle_id), o[1].distance_to_stop_bar_m))
        for k, (_ap, st) in enumerate(due):
            spent = time.perf_counter() - job.t_cycle
            # after publishing nothing waits for them but the next cycle: the cycle budget alone
            past_lambda_budget = (
                not cfg.lambda_after_publish and spent > cfg.lambda_budget_s and k >= cfg.min_lambda_updates
            )
            if spent > job.budget_s or past_lambda_budget:
                n_deferred = len(due) - k
                break
            mode = job.top_modes[st.vehicle_id]
            if self.lambdas.update(st.vehicle_id, job.now_s, self._candidate_fn(mode, job.now_s)) is not None:
                n_lam += 1
        return n_lam, n_deferred, (time.perf_counter() - t0) * 1e3

    # -- helpers ---------------------------------------------------------------------------------
    @staticmethod
    def _bad_input(st: ApproachState, ap: Approach | None) -> str | None:
        if ap is None:
            return f"no approach {st.intersection_id}/{st.direction}/{st.movement} in the map"
        vals = (
            st.distance_to_stop_bar_m,
            st.lateral_offset_m,
            st.speed_mps,
            st.accel_mps2,
            st.heading_rel_rad,
        )
        if not all(math.isfinite(v) for v in vals):
            return "non-finite input state"
        return None

    @staticmethod
    def _rear(traj: PredictedTrajectory | None, st: ApproachState) -> FloatArray | None:
        """Rear bumper s of a prediction (points 1..N), None if it has non-finite points."""
        if traj is None:
            return None
        s_front = -traj.distance_to_stop_bar_m
        out: FloatArray = s_front - st.length_m
        return out if bool(np.all(np.isfinite(out))) else None

    def _leader_future(
        self,
        st: ApproachState,
        by_id: Mapping[int, ApproachState],
        leaders: Mapping[int, _Leader],
        n: int,
        dt: float,
    ) -> _Leader | None:
        if not st.has_leader:
            return None
        known = leaders.get(st.leader_id)
        if known is not None and known.s_rear is not None:
            ls = by_id.get(st.leader_id)
            v_last = ls.speed_mps if ls is not None else 0.0
            pass_rear = None if known.pass_rear is None else extend_to_horizon(known.pass_rear, v_last, n, dt)
            return _Leader(extend_to_horizon(known.s_rear, v_last, n, dt), known.slot, pass_rear)
        if math.isfinite(st.gap_m):
            v_l = st.leader_speed_mps if math.isfinite(st.leader_speed_mps) else st.speed_mps
            rear0 = -st.distance_to_stop_bar_m + st.gap_m
            rear = rear0 + max(v_l, 0.0) * dt * np.arange(1, n + 1, dtype=np.float64)
            return _Leader(rear, known.slot if known else None)
        return None

    def _green_weights(self, st: ApproachState) -> bool:
        """Whether the PASS mode of ``st`` uses theta_green (see ``PredictorConfig``)."""
        if st.phase.is_green or st.distance_to_stop_bar_m <= 0.0:
            return True
        return self.config.unknown_signal_green_weights and not self.signal_known(st)

    def _problem(
        self,
        st: ApproachState,
        mode: Intention,
        lam: float,
        lead: FloatArray | None,
        slot: QueueSlot,
        now_s: float,
        v_ref: float | None = None,
    ) -> ProblemInput:
        """One solve's input; ``v_ref``: the PASS mode's speed target when the caller has it
        (None: from the vehicle's history up to ``st``)."""
        n, dt = self.config.optimizer.horizon_steps, self.config.optimizer.dt_s
        stop = mode == Intention.STOP
        v_lim = self._v_lim(st)
        if v_ref is None and not stop:
            v_ref = self._reference_speed(st, v_lim)
        return ProblemInput(
            x0=-st.distance_to_stop_bar_m,
            y0=st.lateral_offset_m,
            v0=st.speed_mps,
            a0=self._initial_accel(st),
            psi0=self._heading(st),
            v_lim=v_lim,
            weights=self.weights.effective(mode, lam, green=self._green_weights(st)),
            lead_rear=lead,
            x_queue=slot.x_queue_m if stop else 0.0,
            i_launch=launch_step(slot.t_launch_s, st.stamp_s, n, dt) if stop else 0,
            cap=stop,
            v_ref=math.nan if stop or v_ref is None else v_ref,
        )

    def _heading(self, st: ApproachState) -> float:
        """The path's initial heading relative to the approach (``align_below_mps``,
        ``align_past_bar``)."""
        slow = math.isfinite(st.speed_mps) and st.speed_mps < self.config.align_below_mps
        where = st.distance_to_stop_bar_m > 0.0 or self.config.align_past_bar
        return 0.0 if slow and where else st.heading_rel_rad

    @staticmethod
    def _v_lim(st: ApproachState) -> float:
        return st.speed_limit_mps if math.isfinite(st.speed_limit_mps) and st.speed_limit_mps > 0 else 15.6

    def _reference_speed(self, st: ApproachState, v_lim: float, at_s: float | None = None) -> float:
        """The PASS mode's speed target from the vehicle's observed history up to ``at_s``
        (default: the state's stamp); NaN: the limit."""
        ref = self._reference
        if ref.kind == "limit":
            return math.nan
        if self.config.launch_reference and self._launching(st, v_lim):
            return math.nan
        t, v = self._history_arrays(st.vehicle_id)
        if self.config.reference_smoothing_s > 0.0:
            v = trailing_mean(t, v, self.config.reference_smoothing_s)
        ceiling = self.config.optimizer.speed_ceiling_factor * v_lim
        return reference_speed(t, v, st.stamp_s if at_s is None else at_s, ceiling, ref)

    def _launching(self, st: ApproachState, v_lim: float) -> bool:
        """Slower than half the limit and accelerating above the reference's ``accel_mps2``
        (reported acceleration): getting up to speed, though the speed trend is still flat."""
        a, v = st.accel_mps2, st.speed_mps
        return math.isfinite(a) and math.isfinite(v) and a > self._reference.accel_mps2 and v < 0.5 * v_lim

    def _initial_accel(self, st: ApproachState) -> float:
        """The optimiser's initial acceleration (``PredictorConfig.initial_accel``)."""
        return self._acceleration(st, st.accel_mps2, self.config.initial_accel)

    def _acceleration(self, st: ApproachState, reported: float, how: str) -> float:
        """``reported`` ("reported"), the vehicle's speed trend ("speed_trend") or their mean
        ("blend"); ``reported`` where the history is too short for a trend."""
        if how == "reported":
            return reported
        trend = self._speed_trend(st)
        if trend is None:
            return reported
        return trend if how == "speed_trend" else 0.5 * (trend + reported)

    def _speed_trend(self, st: ApproachState) -> float | None:
        """Least-squares slope of the vehicle's observed speeds over the ``accel_window_s`` up to
        ``st`` (its own history: causal), None with fewer than 3 points or under half a window."""
        t, v = self._history_arrays(st.vehicle_id)
        return speed_trend(t, v, st.stamp_s, self.config.accel_window_s)

    def _history_arrays(self, vehicle_id: int) -> tuple[FloatArray, FloatArray]:
        """Stamps and speeds of the vehicle's observed history, oldest first."""
        t, v, _rear = self.lambdas.columns(vehicle_id)
        return t, v

    def _candidate_fn(self, mode: Intention, now_s: float):  # type: ignore[no-untyped-def]
        """Prediction from a past state for one lambda candidate, with the leader's observed path."""
        n, dt = self.config.optimizer.horizon_steps, self.config.optimizer.dt_s
        # candidates of one update share their start state: each solve warm-starts from the
        # previous candidate's solution, the first from the prediction made at that state
        chain: list[WarmStart] = []

        # and all of a problem but its weights: built for the first candidate, reused after
        prepared: list[tuple[ApproachState, FloatArray, ProblemInput | None, IntArray]] = []

        def prepare(start: ApproachState, stamps: FloatArray) -> tuple[ProblemInput | None, IntArray]:
            k = np.clip(np.round((stamps - start.stamp_s) / dt).astype(np.int64) - 1, 0, n - 1)
            if self._bad_input(start, self.map.find(start.intersection_id, start.direction, start.movement)):
                return None, k
            lead = None
            if start.has_leader:
                ht, hv, hs = self.lambdas.columns(start.leader_id)
                t_pts = start.stamp_s + dt * np.arange(1, n + 1)
                if len(ht):
                    known = t_pts <= ht[-1] + 1e-6
                    s_known = np.interp(t_pts[known], ht, hs)
                    lead = extend_to_horizon(s_known, float(hv[-1]), n, dt) if len(s_known) else None
                if lead is None and math.isfinite(start.gap_m):
                    v_l = start.leader_speed_mps if math.isfinite(start.leader_speed_mps) else start.speed_mps
                    rear0 = -start.distance_to_stop_bar_m + start.gap_m
                    lead = np.asarray(rear0 + max(v_l, 0.0) * (t_pts - start.stamp_s), dtype=np.float64)
            slot = queue_slot(start, None, None, red_end_time(start, self.config.queue), self.config.queue)
            v_ref = None
            if mode == Intention.PASS and self._reference.kind != "limit":
                # lambda is chosen for the target the next prediction uses: the one seen now
                v_ref = self._reference_speed(start, self._v_lim(start), now_s)
            lam0 = self.lambdas.value(start.vehicle_id)
            return self._problem(start, mode, lam0, lead, slot, start.stamp_s, v_ref), k

        def run(lam: float, start: ApproachState, stamps: FloatArray) -> tuple[FloatArray, FloatArray] | None:
            if not prepared or prepared[0][0] is not start or prepared[0][1] is not stamps:
                prepared[:] = [(start, stamps, *prepare(start, stamps))]
            _start, _stamps, base, k = prepared[0]
            if base is None:
                return None
            inp = replace(base, weights=self.weights.effective(mode, lam, green=self._green_weights(start)))
            if self._standing(inp):
                return np.full(len(stamps), inp.x0), np.full(len(stamps), inp.y0)
            warm = chain[-1] if chain else self._past_warm(start.vehicle_id, mode, start.stamp_s)
            sol = self.optimizer.solve(inp, warm)
            if not sol.success:
                return None
            chain.append(sol.warm)
            return sol.x[k], sol.y[k]

        return run

    def _past_warm(self, vehicle_id: int, mode: Intention, stamp_s: float) -> WarmStart | None:
        """Warm start of the newest solution made at or before ``stamp_s``, shifted to it."""
        hist = self._warm_hist.get((vehicle_id, int(mode)))
        if not hist:
            return None
        dt, n = self.config.optimizer.dt_s, self.config.optimizer.horizon_steps
        for t_w, w in reversed(hist):
            if t_w <= stamp_s + 1e-6:
                return w.shifted(round((stamp_s - t_w) / dt), n)
        return None

    STANDING_SPEED_MPS = 0.1
    """Shortcut threshold: below this speed (and |a| below ``STANDING_ACCEL_MPS2``) ..."""
    STANDING_ACCEL_MPS2 = 0.3
    STANDING_SLOT_TOL_M = 0.5
    """... at most this far behind its queue slot ..."""

    def _standing(self, inp: ProblemInput) -> bool:
        """Closed-form case, no solve: a vehicle standing in its queue slot in stop mode whose
        launch is beyond the horizon. The cap keeps ``x <= x_queue`` for all N points and f6
        pulls ``x`` to ``x_queue``, which it already holds, so the optimum stays put (``v = a =
        0``, any jerk or creep only adds cost). Holding also past the slot: it cannot reverse."""
        n = self.config.optimizer.horizon_steps
        return (
            inp.cap
            and inp.i_launch >= n
            and abs(inp.v0) < self.STANDING_SPEED_MPS
            and abs(inp.a0) < self.STANDING_ACCEL_MPS2
            and inp.x0 >= inp.x_queue - self.STANDING_SLOT_TOL_M
        )

    def _standing_msg(
        self,
        st: ApproachState,
        ap: Approach,
        mode: Intention,
        p: float,
        lam: float,
        now_s: float,
        inp: ProblemInput,
        held: bool = False,
    ) -> PredictedTrajectory:
        n = self.config.optimizer.horizon_steps
        z = np.zeros(n)
        psi = np.full(n, min(max(inp.psi0, -0.35), 0.35))
        return self._to_msg(
            st, ap, mode, p, lam, now_s, np.full(n, inp.x0), np.full(n, inp.y0), z, z.copy(), psi,
            status=(
                f"{NO_SIGNAL_STATUS}: held until its leader moves"
                if held and not self.signal_known(st)
                else "ok: standing until its leader moves (closed form)"
                if held
                else "ok: standing in queue (closed form)"
            ),
        )

    def _to_msg(
        self,
        st: ApproachState,
        ap: Approach,
        mode: Intention,
        p: float,
        lam: float,
        now_s: float,
        s: FloatArray,
        lat: FloatArray,
        v: FloatArray,
        a: FloatArray,
        psi: FloatArray,
        fallback: bool = False,
        status: str = "ok",
    ) -> PredictedTrajectory:
        n, dt = len(s), self.config.optimizer.dt_s
        half = st.length_m / 2.0
        sc, lc = s - half * np.cos(psi), lat - half * np.sin(psi)
        x_m, y_m = ap.to_map_array(np.asarray(sc, dtype=np.float64), np.asarray(lc, dtype=np.float64))
        return PredictedTrajectory(
            vehicle_id=st.vehicle_id,
            stamp_s=now_s,
            mode=mode,
            probability=float(p),
            driver_lambda=float(lam),
            dt_s=dt,
            t_s=(st.stamp_s - now_s) + self._steps_s(n),
            x_m=x_m,
            y_m=y_m,
            distance_to_stop_bar_m=-s,
            speed_mps=v,
            accel_mps2=a,
            heading_rad=ap.heading_rad + psi,
            fallback=fallback,
            status=status,
        )

    def _steps_s(self, n: int) -> FloatArray:
        """``dt * (1..n)``, built once (read-only)."""
        got = self._steps_cache.get(n)
        if got is None:
            got = self._steps_cache[n] = self.config.optimizer.dt_s * np.arange(1, n + 1, dtype=np.float64)
            got.setflags(write=False)
        return got

    def _combined(
        self,
        st: ApproachState,
        ap: Approach,
        mode: Intention,
        s: FloatArray,
        lat: FloatArray,
        v: FloatArray,
        a: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The optimiser's path (s, l, v, a) combined with constant acceleration
        (``PredictorConfig.ca_blend``, ``ca_blend_stop`` for a STOP path)."""
        w = self.config.ca_blend_stop if mode == Intention.STOP else self.config.ca_blend
        launch = self.config.launch_blend and self._launching(st, self._v_lim(st))
        if w <= 0.0 or not (
            launch or (math.isfinite(st.speed_mps) and st.speed_mps >= CA_BLEND_MIN_SPEED_MPS)
        ):
            return s, lat, v, a  # a standing vehicle's "constant acceleration" would say it never moves
        n, dt = len(s), self.config.optimizer.dt_s
        v0 = max(st.speed_mps, 0.0)
        how = self.config.ca_blend_accel
        if how == "speed_trend_pass":
            how = "reported" if mode == Intention.STOP else "speed_trend"
        if launch:
            how = "reported"  # its speed trend is still flat
        a0 = self._acceleration(st, st.accel_mps2 if math.isfinite(st.accel_mps2) else 0.0, how)
        if a0 > 0.0:  # constant acceleration would run on past any limit within 3 s
            limit = ap.speed_limit_mps if math.isfinite(ap.speed_limit_mps) else v0
            a0 = min(a0, max(max(v0, limit) - v0, 0.0) / (n * dt))
        # constant acceleration as baseline.constant_acceleration, a braking vehicle stopping
        # then standing, the STOP path no further than the optimiser's own stop (kernels)
        return combine_k(
            np.ascontiguousarray(s, dtype=np.float64), np.ascontiguousarray(lat, dtype=np.float64),
            np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(a, dtype=np.float64),
            -st.distance_to_stop_bar_m, st.lateral_offset_m, v0, a0, self._heading(st), w, dt,
            mode == Intention.STOP,
        )  # fmt: skip

    def _past_bar_path(
        self,
        st: ApproachState,
        ap: Approach,
        path: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
        psi: FloatArray,
    ) -> tuple[tuple[FloatArray, FloatArray, FloatArray, FloatArray], FloatArray]:
        """``path`` (s, l, v, a) past the bar laid along a turn (``PredictorConfig.past_bar_turns``)
        or the vehicle's heading (``past_bar_heading``) with its step lengths kept (a turn: held
        to the curve's speed); before the bar, or with neither, as it is."""
        cfg = self.config
        if not ((cfg.past_bar_heading or cfg.past_bar_turns) and st.distance_to_stop_bar_m < 0.0):
            return path, psi
        psi0, v0 = st.heading_rel_rad, st.speed_mps
        if not (math.isfinite(psi0) and math.isfinite(v0) and v0 >= MOVING_MIN_SPEED_MPS):
            return path, psi
        s, lat, v, a = path
        x0, y0 = -st.distance_to_stop_bar_m, st.lateral_offset_m
        step = np.hypot(np.diff(s, prepend=x0), np.diff(lat, prepend=y0))
        turning = abs(self._heading(st)) >= TURN_MIN_HEADING_RAD  # not where it is aligned
        if cfg.past_bar_turns and turning and self.map is not None:
            exit_ap = exit_approach(self.map, ap, psi0)
            curve = turn_curve(ap, exit_ap, x0, y0, psi0) if exit_ap is not None else None
            if curve is not None:
                ts, tl, heading, tv, ta = along_curve(*curve, step, v0, cfg.optimizer.dt_s)
                return (ts, tl, tv, ta), heading
        if not cfg.past_bar_heading:
            return path, psi
        dist = np.cumsum(step)
        return (x0 + math.cos(psi0) * dist, y0 + math.sin(psi0) * dist, v, a), np.full(len(s), psi0)

    def _fallback(
        self,
        st: ApproachState,
        ap: Approach | None,
        mode: Intention,
        p: float,
        lam: float,
        now_s: float,
        reason: str,
    ) -> PredictedTrajectory:
        n, dt = self.config.optimizer.horizon_steps, self.config.optimizer.dt_s
        s, lat, v = constant_velocity(
            -st.distance_to_stop_bar_m, st.lateral_offset_m, st.speed_mps, st.heading_rel_rad, n, dt
        )
        psi = np.full(n, st.heading_rel_rad if math.isfinite(st.heading_rel_rad) else 0.0)
        if ap is None:
            nan = np.full(n, math.nan)
            return PredictedTrajectory(
                st.vehicle_id,
                now_s,
                mode,
                float(p),
                float(lam),
                dt,
                (st.stamp_s - now_s) + dt * np.arange(1, n + 1, dtype=np.float64),
                nan,
                nan.copy(),
                -s,
                v,
                np.zeros(n),
                nan.copy(),
                True,
                reason,
            )
        return self._to_msg(st, ap, mode, p, lam, now_s, s, lat, v, np.zeros(n), psi, True, reason)
