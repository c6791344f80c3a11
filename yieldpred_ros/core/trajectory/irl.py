"""Maximum-entropy IRL, Algorithm 1 of the paper, over the trajectory optimiser.

Demonstrations are 3 s windows of real trajectories, one every ``window_step_s`` from yellow
onset, with their initial state and environment ``u_j``: the leader's *actual* future rear
positions (the demo's environment; extrapolated at constant speed where the leader's track
ends) and, for stop demos, the stop position and launch time observed in the data.

Update (paper eqs. 12-14): with ``eta = log theta`` and normalised features,
``grad = mean f(s_j^theta) - mean f(s_j)``, ``eta += alpha * grad * theta``. The cost is
``theta^T f``: a feature the optimum has *more* of than the demos gets a higher weight, so
the gap shrinks. Each demo's solve is warm-started from its previous iteration.

Which features are learned: all of the mode's except ``IrlConfig.fixed_features`` (heading and
lateral acceleration, held at theta = 1 because the optimiser cannot reproduce the demos'
lateral wander, see there). Stopping: converged when the largest projected gap of the learned
features is below ``gap_threshold``; stalled when theta stops moving; else the iteration cap.
The per-iteration gap of every feature is in ``IrlResult.curve`` (and the weights file).
An empty demonstration set for a mode raises ``InputDataError`` naming the mode (a model
trained without stop examples would silently predict nonsense stops).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from yieldpred_ros.core.errors import InputDataError
from yieldpred_ros.core.progress import progress_bar
from yieldpred_ros.core.tracks import ApproachTrack, YellowEpisode
from yieldpred_ros.core.trajectory.condensed import single_threaded_blas
from yieldpred_ros.core.trajectory.features import FEATURE_NAMES, PASS_MASK, STOP_MASK, FeatureEvaluator
from yieldpred_ros.core.trajectory.optimizer import (
    OptimizerConfig,
    ProblemInput,
    TrajectoryOptimizer,
    WarmStart,
)
from yieldpred_ros.core.trajectory.queue import launch_step
from yieldpred_ros.core.trajectory.reference import ReferenceSpeedConfig, reference_speed
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import FloatArray, Intention

TrackLookup = Callable[[int, float], "ApproachTrack | None"]


@dataclass(frozen=True)
class IrlConfig:
    """Settings of demonstration extraction and of Algorithm 1."""

    window_step_s: float = 0.5
    """Spacing of demonstration windows along a trajectory [s]."""
    max_demos_per_mode: int = 240
    """Cap on demonstrations per mode (evenly subsampled) to bound training time."""
    learning_rate: float = 2.0
    """alpha of the eta update."""
    max_step: float = 0.5
    """Largest |change of eta| per iteration (keeps large theta from overshooting)."""
    max_iterations: int = 40
    """Iteration limit of Algorithm 1."""
    gap_threshold: float = 0.03
    """Stop when the largest |projected normalised feature gap| of the learned features is
    below this (converged)."""
    fixed_features: tuple[int, ...] = (3, 4)
    """Features whose theta is held at its start value (1 = the demos' mean size) and that do
    not count towards convergence: heading (d) and lateral acceleration (e). The optimiser has
    no lateral target, so its optimum straightens out for *any* theta > 0 (their optimised
    value is ~0 against the demos' wander: normalised gap -1.0 at every iteration); the
    gradient would only walk their theta down to the bound, 0.5 per iteration at most, and
    with theta -> 0 the heading would stop decaying and the prediction drift sideways.
    Their gap is still reported in the curve."""
    stall_step: float = 2e-3
    """Also stop (not converged, ``stalled``) when no learned eta moved more than this for
    ``stall_iterations`` iterations in a row: the remaining gap cannot be closed."""
    stall_iterations: int = 3
    """See ``stall_step``."""
    theta_bounds: tuple[float, float] = (1e-2, 1e2)
    """theta is kept in these bounds; a feature pinned at a bound with its gradient pushing
    outwards (e.g. heading: the optimum always straightens out, demos wander) no longer counts
    towards convergence (projected gradient)."""
    standing_speed_mps: float = 0.3
    """A stop demo's stop position is where its speed first drops below this [m/s]."""
    launch_speed_mps: float = 1.0
    """... and its launch is where its speed rises above this again [m/s]."""
    optimizer: OptimizerConfig = field(default_factory=OptimizerConfig)
    """The problem the weights are learned for (must match the predictor's)."""
    reference: ReferenceSpeedConfig = field(default_factory=ReferenceSpeedConfig)
    """The PASS mode's target speed (``reference.py``): the demonstrations' feature (a) and
    their solves use it, and it is saved with the weights so the predictor uses the same."""


@dataclass(frozen=True)
class Demonstration:
    """One demo window: problem input (weights unset) and its observed trajectory/features."""

    mode: Intention
    problem: ProblemInput
    x: FloatArray
    y: FloatArray
    features: FloatArray
    vehicle_id: int
    stamp_s: float


def leader_rear_future(leader: ApproachTrack | None, stamps: FloatArray) -> FloatArray | None:
    """Leader's rear ``s`` at ``stamps``; constant speed past the end of its track."""
    if leader is None or len(leader) == 0:
        return None
    t = leader.t
    s_front = -leader.f("distance_to_stop_bar_m")
    out = np.interp(stamps, t, s_front)
    after = stamps > t[-1]
    if np.any(after):
        out[after] = s_front[-1] + max(float(leader.f("speed_mps")[-1]), 0.0) * (stamps[after] - t[-1])
    before = stamps < t[0]
    if np.any(before):
        return None
    res: FloatArray = out - leader.length_m
    return res


def demonstrations_from_episode(
    ep: YellowEpisode, lookup: TrackLookup, cfg: IrlConfig, evaluator: FeatureEvaluator
) -> list[Demonstration]:
    """Windows every ``window_step_s`` from yellow onset until passing the bar / standing."""
    tr, n = ep.track, cfg.optimizer.horizon_steps
    stride = max(1, round(cfg.window_step_s / cfg.optimizer.dt_s))
    t = tr.t
    s = -tr.f("distance_to_stop_bar_m")
    v, a = tr.f("speed_mps"), tr.f("accel_mps2")
    lat, psi = tr.f("lateral_offset_m"), tr.f("heading_rel_rad")
    rows = ep.yellow_rows()
    if len(rows) == 0:
        return []
    r0 = int(rows[0])
    x_queue, t_launch = 0.0, math.inf
    if ep.label == Intention.STOP:
        stand = np.flatnonzero((v[r0:] < cfg.standing_speed_mps) & (s[r0:] < 0.5))
        if len(stand) == 0:
            return []
        rs = r0 + int(stand[0])
        x_queue = float(s[rs])
        go = np.flatnonzero(v[rs:] > cfg.launch_speed_mps)
        if len(go):
            t_launch = float(t[rs + int(go[0])])
    out: list[Demonstration] = []
    for r in range(r0, len(tr) - n, stride):
        if ep.label == Intention.PASS and s[r] > 0.0:
            break
        if ep.label == Intention.STOP and v[r] < cfg.standing_speed_mps:
            break
        fut = slice(r + 1, r + 1 + n)
        if not np.all(np.isfinite(s[r : r + 1 + n])) or not np.all(np.isfinite(v[r : r + 1 + n])):
            continue
        lid = int(tr.i("leader_id")[r])
        lead = leader_rear_future(lookup(lid, float(t[r])), t[fut]) if lid >= 0 else None
        stop = ep.label == Intention.STOP
        i_launch = launch_step(t_launch, float(t[r]), n, cfg.optimizer.dt_s) if stop else 0
        prob = ProblemInput(
            x0=float(s[r]),
            y0=float(lat[r]),
            v0=float(v[r]),
            a0=float(a[r]),
            psi0=float(psi[r]),
            v_lim=float(tr.f("speed_limit_mps")[r]),
            weights=np.zeros(6),
            lead_rear=lead,
            x_queue=x_queue,
            i_launch=i_launch,
            cap=ep.label == Intention.STOP,
            v_ref=math.nan if stop else demo_reference(t, v, r, float(tr.f("speed_limit_mps")[r]), cfg),
        )
        mask = np.zeros(n)
        mask[:i_launch] = 1.0
        f = evaluator(s[fut], v[fut], a[fut], psi[fut], lead, prob.v_target, x_queue, mask)
        out.append(
            Demonstration(ep.label, prob, s[fut].copy(), lat[fut].copy(), f, tr.vehicle_id, float(t[r]))
        )
    return out


def build_demonstrations(
    episodes: Sequence[YellowEpisode], lookup: TrackLookup, cfg: IrlConfig
) -> dict[Intention, list[Demonstration]]:
    """Pass and stop demonstrations of ``episodes`` (label = the episode's true outcome)."""
    ev = FeatureEvaluator(cfg.optimizer.horizon_steps, cfg.optimizer.features)
    demos: dict[Intention, list[Demonstration]] = {Intention.PASS: [], Intention.STOP: []}
    for ep in episodes:
        if ep.label in demos:
            demos[ep.label].extend(demonstrations_from_episode(ep, lookup, cfg, ev))
    for mode, lst in demos.items():
        if len(lst) > cfg.max_demos_per_mode:
            idx = np.linspace(0, len(lst) - 1, cfg.max_demos_per_mode).round().astype(int)
            demos[mode] = [lst[i] for i in idx]
    return demos


@dataclass(frozen=True)
class IrlResult:
    """theta of one mode over normalised features, its normalisers and training curve."""

    theta: FloatArray
    normalisers: FloatArray
    curve: list[dict[str, float]]
    converged: bool


def _normalisers(demos: Sequence[Demonstration], mask: FloatArray) -> FloatArray:
    mean = np.mean(np.abs(np.stack([d.features for d in demos])), axis=0)
    out: FloatArray = np.where(mask > 0, np.maximum(mean, 1e-6), 1.0)
    return out


def learn_mode(
    demos: Sequence[Demonstration],
    mode: Intention,
    cfg: IrlConfig,
    optimizer: TrajectoryOptimizer | None = None,
    progress: bool = True,
    theta0: FloatArray | None = None,
    label: str | None = None,
) -> IrlResult:
    """Algorithm 1 for one mode's demonstrations (``label`` names them in messages)."""
    with single_threaded_blas():  # once for all the solves, not once per solve
        return _learn_mode(demos, mode, cfg, optimizer, progress, theta0, label)


def _learn_mode(
    demos: Sequence[Demonstration],
    mode: Intention,
    cfg: IrlConfig,
    optimizer: TrajectoryOptimizer | None,
    progress: bool,
    theta0: FloatArray | None,
    label: str | None,
) -> IrlResult:
    name = label or ("pass" if mode == Intention.PASS else "stop")
    if not demos:
        raise InputDataError(
            f"trajectory IRL: no {name} demonstrations (need yellow episodes labelled {name.upper()} "
            "with a full 3 s window after yellow onset)"
        )
    opt = optimizer or TrajectoryOptimizer(cfg.optimizer)
    mask = PASS_MASK if mode == Intention.PASS else STOP_MASK
    norm = _normalisers(demos, mask)
    f_demo = np.mean(np.stack([d.features for d in demos]), axis=0) / norm
    theta = np.ones(6) if theta0 is None else np.asarray(theta0, dtype=np.float64).copy()
    lo, hi = math.log(cfg.theta_bounds[0]), math.log(cfg.theta_bounds[1])
    eta = np.clip(np.log(theta), lo, hi)
    theta = np.exp(eta)
    warm: list[WarmStart | None] = [None] * len(demos)
    curve: list[dict[str, float]] = []
    converged = False
    learned = mask * np.array([0.0 if k in cfg.fixed_features else 1.0 for k in range(6)])
    n_still = 0
    bar = progress_bar(range(cfg.max_iterations), desc=f"IRL {name}", disable=not progress, leave=False)
    for it in bar:
        w = theta / norm * mask
        f_opt = np.zeros(6)
        n_fail = 0
        for j, d in enumerate(demos):
            sol = opt.solve(_with_weights(d.problem, w), warm[j])
            warm[j] = sol.warm
            n_fail += not sol.success
            f_opt += sol.features
        f_opt = f_opt / len(demos) / norm
        grad = (f_opt - f_demo) * mask
        pinned = ((eta <= lo + 0.05) & (grad < 0)) | ((eta >= hi - 0.05) & (grad > 0))
        gap = float(np.max(np.abs(np.where(pinned, 0.0, grad * learned))))
        rec = {"iteration": float(it), "gap": gap, "n_failed": float(n_fail)}
        rec.update({f"theta_{FEATURE_NAMES[k]}": float(theta[k]) for k in range(6)})
        rec.update({f"gap_{FEATURE_NAMES[k]}": float(grad[k]) for k in range(6)})
        curve.append(rec)
        bar.set_postfix(gap=f"{gap:.3f}")
        if gap < cfg.gap_threshold:
            converged = True
            break
        step = np.clip(cfg.learning_rate * grad * learned * theta, -cfg.max_step, cfg.max_step)
        eta_new = np.clip(eta + step, lo, hi)
        n_still = n_still + 1 if float(np.max(np.abs(eta_new - eta))) < cfg.stall_step else 0
        eta = eta_new
        theta = np.exp(eta)
        if n_still >= cfg.stall_iterations:
            rec["stalled"] = 1.0
            break
    bar.close()
    return IrlResult(theta, norm, curve, converged)


def demo_reference(t: FloatArray, v: FloatArray, r: int, v_lim: float, cfg: IrlConfig) -> float:
    """The PASS target speed of a demonstration starting at row ``r`` of a track (its rows up to
    ``r`` only, as the predictor sees a vehicle's history)."""
    ceiling = cfg.optimizer.speed_ceiling_factor * v_lim
    return reference_speed(t[: r + 1], v[: r + 1], float(t[r]), ceiling, cfg.reference)


def _with_weights(p: ProblemInput, w: FloatArray) -> ProblemInput:
    return replace(p, weights=w)


def train_trajectory_weights(
    episodes: Sequence[YellowEpisode],
    lookup: TrackLookup,
    cfg: IrlConfig | None = None,
    progress: bool = True,
) -> TrajectoryWeights:
    """theta_pass and theta_stop, trained separately on pass and stop episodes."""
    return train_trajectory_weights_from([(episodes, lookup)], cfg, progress)


def train_trajectory_weights_from(
    sources: Sequence[tuple[Sequence[YellowEpisode], TrackLookup]],
    cfg: IrlConfig | None = None,
    progress: bool = True,
    green_demos: Sequence[Demonstration] = (),
) -> TrajectoryWeights:
    """Like :func:`train_trajectory_weights` over several datasets, each with its own track
    lookup (vehicle ids of different replays collide, so leaders are found per source).

    ``green_demos`` (``green.green_demonstrations``, windows that stay green) adds theta_green:
    the pass weights of a vehicle on green or past the bar."""
    cfg = cfg or IrlConfig()
    uncapped = replace(cfg, max_demos_per_mode=2**31 - 1)
    demos: dict[Intention, list[Demonstration]] = {Intention.PASS: [], Intention.STOP: []}
    for episodes, lookup in sources:
        for mode, lst in build_demonstrations(episodes, lookup, uncapped).items():
            demos[mode].extend(lst)
    for mode, lst in demos.items():
        if len(lst) > cfg.max_demos_per_mode:
            idx = np.linspace(0, len(lst) - 1, cfg.max_demos_per_mode).round().astype(int)
            demos[mode] = [lst[i] for i in idx]
    opt = TrajectoryOptimizer(cfg.optimizer)
    res = {m: learn_mode(demos[m], m, cfg, opt, progress) for m in (Intention.PASS, Intention.STOP)}
    rp, rs = res[Intention.PASS], res[Intention.STOP]
    config: dict[str, object] = {
        "trained": True,
        "n_demos_pass": len(demos[Intention.PASS]),
        "n_demos_stop": len(demos[Intention.STOP]),
        "converged_pass": rp.converged,
        "converged_stop": rs.converged,
        "irl": {k: v for k, v in asdict(cfg).items() if k != "optimizer"},
        "optimizer": asdict(cfg.optimizer),
    }
    curves = {"pass": rp.curve, "stop": rs.curve}
    theta_green = norm_green = None
    if green_demos:
        green = list(green_demos)
        if len(green) > cfg.max_demos_per_mode:
            idx = np.linspace(0, len(green) - 1, cfg.max_demos_per_mode).round().astype(int)
            green = [green[i] for i in idx]
        rg = learn_mode(green, Intention.PASS, cfg, opt, progress, label="green")
        theta_green = tuple(float(x) for x in rg.theta)
        norm_green = tuple(float(x) for x in rg.normalisers)
        config["n_demos_green"] = len(green)
        config["converged_green"] = rg.converged
        curves["green"] = rg.curve
    return TrajectoryWeights(
        tuple(float(x) for x in rp.theta),
        tuple(float(x) for x in rs.theta),
        tuple(float(x) for x in rp.normalisers),
        tuple(float(x) for x in rs.normalisers),
        FEATURE_NAMES,
        config,
        curves,
        theta_green,
        norm_green,
    )
