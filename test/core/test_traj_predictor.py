"""TrajectoryPredictor on a synthetic approach: modes per signal state, leaders, fallbacks."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from yieldpred_ros.core.trajectory.predictor import PredictorConfig, TrajectoryPredictor, extend_to_horizon
from yieldpred_ros.core.trajectory.synthetic import SyntheticScene, simulate_scene
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import ApproachState, Intention


@pytest.fixture(scope="module")
def scene() -> SyntheticScene:
    return simulate_scene(5, duration_s=80.0)


def _states(scene: SyntheticScene, t: float) -> list[ApproachState]:
    out = []
    for tr in scene.tracks:
        r = tr.index_at(t)
        if r is not None:
            out.append(tr.state(r))
    return out


@pytest.fixture(scope="module")
def predictor(scene: SyntheticScene) -> TrajectoryPredictor:
    return TrajectoryPredictor(TrajectoryWeights.default(), scene.map, PredictorConfig())


def test_traj_predict_yellow_instant(scene: SyntheticScene, predictor: TrajectoryPredictor) -> None:
    ep = scene.episodes[0]
    t = ep.yellow_start_s + 0.5
    for k in range(-15, 6):
        predictor.observe(_states(scene, t + 0.1 * k))
    states = _states(scene, t)
    trajs = predictor.predict(states, {}, t)
    ids = {s.vehicle_id for s in states}
    assert {tj.vehicle_id for tj in trajs} == ids
    stats = predictor.last_stats
    assert stats.n_vehicles == len(states) and stats.n_solves >= len(states)
    ap = scene.map.approaches[0]
    for st in states:
        mine = [tj for tj in trajs if tj.vehicle_id == st.vehicle_id]
        if st.in_yellow and st.distance_to_stop_bar_m > 0:
            assert {tj.mode for tj in mine} == {Intention.PASS, Intention.STOP}
            assert sum(tj.probability for tj in mine) == pytest.approx(1.0)
        if st.distance_to_stop_bar_m <= 0:
            assert [tj.mode for tj in mine] == [Intention.PASS]
        for tj in mine:
            assert not tj.fallback, tj.status
            assert tj.t_s.shape == (30,) and tj.t_s[0] == pytest.approx(0.1)
            # geometric centre = front bumper minus half a length along the heading
            s_front = -tj.distance_to_stop_bar_m[0]
            psi = tj.heading_rad[0] - ap.heading_rad
            s_c, _ = ap.to_road(tj.x_m[0], tj.y_m[0])
            assert s_c == pytest.approx(s_front - st.length_m / 2 * math.cos(psi), abs=1e-6)
    # followers never drive into their leader's predicted (most likely) path
    best = {}
    for tj in trajs:
        if tj.vehicle_id not in best or tj.probability > best[tj.vehicle_id].probability:
            best[tj.vehicle_id] = tj
    for st in states:
        if st.has_leader and st.leader_id in best:
            lead = best[st.leader_id]
            gap = -lead.distance_to_stop_bar_m - 4.5 - (-best[st.vehicle_id].distance_to_stop_bar_m)
            assert gap.min() > 0.0


def test_traj_nan_state_is_flagged_fallback(scene: SyntheticScene, predictor: TrajectoryPredictor) -> None:
    st = _states(scene, 10.0)[0]
    bad = dataclasses.replace(st, speed_mps=float("nan"))
    out = predictor.predict([bad], {}, 10.0)
    assert out and all(tj.fallback and "non-finite" in tj.status for tj in out)


def test_traj_unknown_approach_is_flagged_fallback(
    scene: SyntheticScene, predictor: TrajectoryPredictor
) -> None:
    st = dataclasses.replace(_states(scene, 10.0)[0], intersection_id=99)
    out = predictor.predict([st], {}, 10.0)
    assert out and all(tj.fallback and "no approach" in tj.status for tj in out)
    assert np.all(np.isnan(out[0].x_m))


def test_traj_budget_exhausted_gives_flagged_cv(scene: SyntheticScene) -> None:
    pred = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, PredictorConfig(cycle_budget_s=0.0))
    states = _states(scene, 20.0)
    out = pred.predict(states, {}, 20.0)
    assert out and all(tj.fallback and "budget" in tj.status for tj in out)
    st = states[0]
    tj = next(t for t in out if t.vehicle_id == st.vehicle_id)
    np.testing.assert_allclose(
        np.diff(tj.distance_to_stop_bar_m), -st.speed_mps * np.cos(st.heading_rel_rad) * 0.1
    )


def test_traj_a_cycles_own_budget_can_only_lower_the_configured_one(scene: SyntheticScene) -> None:
    states = _states(scene, 20.0)
    roomy = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, PredictorConfig(cycle_budget_s=10.0))
    out = roomy.predict(states, {}, 20.0, budget_s=0.0)  # the live node's lowered budget
    assert out and all(tj.fallback and "budget" in tj.status for tj in out)
    assert not any(tj.fallback for tj in roomy.predict(states, {}, 20.5, budget_s=10.0))
    tight = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, PredictorConfig(cycle_budget_s=0.0))
    assert all(tj.fallback for tj in tight.predict(states, {}, 20.0, budget_s=10.0))  # capped


def test_traj_leader_prediction_shorter_than_horizon_is_extended() -> None:
    s = np.array([1.0, 2.0, 3.0])
    out = extend_to_horizon(s, 10.0, 6, 0.1)
    np.testing.assert_allclose(out, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    with pytest.raises(ValueError, match="at least one known position"):
        extend_to_horizon(np.array([]), 10.0, 6, 0.1)


def test_traj_stop_mode_not_published_past_the_bar(
    scene: SyntheticScene, predictor: TrajectoryPredictor
) -> None:
    ep = scene.episodes[0]
    st = dataclasses.replace(
        ep.track.state(int(ep.yellow_rows()[0])), distance_to_stop_bar_m=-3.0, speed_mps=14.0
    )
    out = predictor.predict([st], {}, st.stamp_s)
    assert [tj.mode for tj in out] == [Intention.PASS] and out[0].probability == 1.0


def test_traj_expire_forgets_vehicles(scene: SyntheticScene) -> None:
    pred = TrajectoryPredictor(TrajectoryWeights.default(), scene.map)
    states = _states(scene, 20.0)
    pred.observe(states)
    pred.predict(states, {}, 20.0)
    assert len(pred.lambdas) == len(states)
    pred.expire(60.0)
    assert len(pred.lambdas) == 0 and not pred._warm


def test_traj_standing_shortcut_matches_the_optimum(predictor: TrajectoryPredictor) -> None:
    # a vehicle standing at its queue slot on red, launch beyond the horizon: the closed form
    # (hold position) must be what the optimiser itself would give
    from yieldpred_ros.core.trajectory.optimizer import ProblemInput

    w = TrajectoryWeights.default().effective(Intention.STOP, 0.5)
    inp = ProblemInput(
        x0=-8.0,
        y0=0.2,
        v0=0.0,
        a0=0.0,
        psi0=0.0,
        v_lim=15.6,
        weights=w,
        lead_rear=np.full(30, -5.5),
        x_queue=-8.0,
        i_launch=30,
        cap=True,
    )
    assert predictor._standing(inp)
    sol = predictor.optimizer.solve(inp)
    assert sol.success
    np.testing.assert_allclose(sol.x, -8.0, atol=0.05)
    np.testing.assert_allclose(sol.v, 0.0, atol=0.05)
    # launch inside the horizon, moving, or well behind the slot: solve instead
    assert not predictor._standing(dataclasses.replace(inp, i_launch=20))
    assert not predictor._standing(dataclasses.replace(inp, v0=1.0))
    assert not predictor._standing(dataclasses.replace(inp, x0=-12.0))
    assert not predictor._standing(dataclasses.replace(inp, cap=False))


def test_traj_lambda_updates_alternate_halves() -> None:
    from yieldpred_ros.core.trajectory.driver_lambda import DriverLambdaConfig, DriverLambdaTracker

    # default: every vehicle every 0.5 s cycle (staggering cost ADE on a bag1 dev split)
    tr0 = DriverLambdaTracker()
    assert tr0.due(2, 10.0) and tr0.due(3, 10.0)
    tr0._last_update[2] = 10.0
    assert not tr0.due(2, 10.2) and tr0.due(2, 10.5)

    tr = DriverLambdaTracker(DriverLambdaConfig(update_period_s=1.0, stagger_s=0.5))
    # never-updated vehicles: even ids in even 0.5 s slots, odd ids in odd ones
    assert tr.due(2, 10.0) and not tr.due(3, 10.0)
    assert tr.due(3, 10.5) and not tr.due(2, 10.5)
    tr._last_update[2] = 10.0
    assert not tr.due(2, 10.5) and tr.due(2, 11.0)


def test_traj_follower_pass_hypothesis_follows_the_leaders_pass(scene: SyntheticScene) -> None:
    """Leader likely to stop, follower likely to go: the follower's PASS hypothesis assumes its
    leader goes through too (it cannot pass a stopped leader), so it is not stuck behind the
    leader's STOP path; without the rule it is."""
    from yieldpred_ros.core.types import IntentionEstimate, IntentionSource

    ep = scene.episodes[0]
    t = ep.yellow_start_s + 0.5
    states = _states(scene, t)
    by_id = {s.vehicle_id: s for s in states}
    pair = next(s for s in states if s.has_leader and s.leader_id in by_id)
    lead = dataclasses.replace(
        by_id[pair.leader_id], distance_to_stop_bar_m=10.0, speed_mps=12.0, accel_mps2=0.0, leader_id=-1
    )
    foll = dataclasses.replace(
        pair, distance_to_stop_bar_m=10.0 + lead.length_m + 8.0, speed_mps=12.0, accel_mps2=0.0,
        gap_m=8.0, leader_speed_mps=12.0,
    )  # fmt: skip
    ests = {
        lead.vehicle_id: IntentionEstimate(lead.vehicle_id, t, 0.3, 0.7, IntentionSource.LEARNED),
        foll.vehicle_id: IntentionEstimate(foll.vehicle_id, t, 0.7, 0.3, IntentionSource.LEARNED),
    }

    def pass_end(consistent: bool) -> tuple[float, float]:
        pred = TrajectoryPredictor(
            TrajectoryWeights.default(), scene.map, PredictorConfig(consistent_leader_modes=consistent)
        )
        trajs = pred.predict([lead, foll], ests, t)
        fp = next(tj for tj in trajs if tj.vehicle_id == foll.vehicle_id and tj.mode == Intention.PASS)
        lp = next(tj for tj in trajs if tj.vehicle_id == lead.vehicle_id and tj.mode == Intention.PASS)
        gap = (-lp.distance_to_stop_bar_m - lead.length_m) - (-fp.distance_to_stop_bar_m)
        return float(-fp.distance_to_stop_bar_m[-1]), float(gap.min())

    s_end, gap = pass_end(True)
    assert s_end > 5.0 and gap > 0.0  # well through the bar, still behind the leader's PASS path
    assert pass_end(False)[0] < s_end - 5.0  # held back behind the leader's (braking) STOP path


def _unknown(st: ApproachState, **kw: object) -> ApproachState:
    from yieldpred_ros.core.types import PhaseState

    return dataclasses.replace(
        st, phase=PhaseState.UNAVAILABLE, phase_elapsed_s=math.nan, phase_remaining_s=math.nan,
        yellow_elapsed_s=math.nan, yellow_remaining_s=math.nan, **kw,
    )  # fmt: skip


def test_traj_without_signal_state_both_hypotheses_flagged(scene: SyntheticScene) -> None:
    """No SPaT: PASS and STOP at 0.5 each, every status says so (never PASS p = 1, status ok)."""
    st = next(s for s in _states(scene, scene.episodes[0].yellow_start_s) if s.distance_to_stop_bar_m > 20)
    moving = _unknown(st, speed_mps=12.0, leader_id=-1, gap_m=math.nan, leader_speed_mps=math.nan)
    pred = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, PredictorConfig())
    trajs = pred.predict([moving], {}, moving.stamp_s)
    modes = sorted((int(t.mode), t.probability) for t in trajs)
    assert modes == [(int(Intention.PASS), 0.5), (int(Intention.STOP), 0.5)]
    assert all(t.status.startswith("no signal state") and not t.fallback for t in trajs)
    passing = next(t for t in trajs if t.mode == Intention.PASS)
    assert passing.speed_mps[-1] > 5.0  # a moving vehicle keeps driving in its PASS hypothesis


def test_traj_without_signal_state_pass_uses_the_green_weights(scene: SyntheticScene) -> None:
    """No SPaT: the PASS hypothesis is driving with no light to react to (theta_green), the
    same path as on green; with the option off it is the yellow-pass weights' path."""
    from yieldpred_ros.core.types import PhaseState

    st = next(s for s in _states(scene, scene.episodes[0].yellow_start_s) if s.distance_to_stop_bar_m > 40)
    moving = _unknown(
        st, speed_mps=9.0, accel_mps2=0.0, leader_id=-1, gap_m=math.nan, leader_speed_mps=math.nan
    )
    green = dataclasses.replace(moving, phase=PhaseState.PROTECTED_MOVEMENT_ALLOWED)
    base = TrajectoryWeights.default()
    # pass weights pulling hard to the limit, green weights hardly at all: the paths differ
    w = dataclasses.replace(
        base,
        theta_pass=(5.0, *base.theta_pass[1:]),
        theta_green=(0.01, *base.theta_pass[1:]),
        normalisers_green=base.normalisers_pass,
    )

    def pass_path(state: ApproachState, cfg: PredictorConfig) -> np.ndarray:
        trajs = TrajectoryPredictor(w, scene.map, cfg).predict([state], {}, state.stamp_s)
        return next(t for t in trajs if t.mode == Intention.PASS).speed_mps

    on_green = pass_path(green, PredictorConfig())
    assert np.allclose(pass_path(moving, PredictorConfig()), on_green, atol=1e-6)
    yellow_pass = pass_path(moving, PredictorConfig(unknown_signal_green_weights=False))
    assert yellow_pass[-1] > on_green[-1] + 1.0


def test_traj_without_signal_state_standing_queue_waits_for_its_leader(scene: SyntheticScene) -> None:
    st = next(s for s in _states(scene, scene.episodes[0].yellow_start_s) if s.distance_to_stop_bar_m > 20)
    head = _unknown(st, vehicle_id=9001, distance_to_stop_bar_m=3.0, speed_mps=0.0, accel_mps2=0.0,
                    leader_id=-1, gap_m=math.nan, leader_speed_mps=math.nan)  # fmt: skip
    second = _unknown(st, vehicle_id=9002, distance_to_stop_bar_m=3.0 + head.length_m + 2.5, speed_mps=0.0,
                      accel_mps2=0.0, leader_id=9001, gap_m=2.5, leader_speed_mps=0.0)  # fmt: skip
    pred = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, PredictorConfig())
    trajs = pred.predict([head, second], {}, head.stamp_s)
    assert len(trajs) == 4
    for t in trajs:
        assert np.allclose(t.distance_to_stop_bar_m, t.distance_to_stop_bar_m[0])
        assert np.allclose(t.speed_mps, 0.0)
        assert "held until its leader moves" in t.status
    # the leader moves off: the follower is no longer held
    going = dataclasses.replace(head, speed_mps=3.0, accel_mps2=1.5)
    second2 = dataclasses.replace(second, leader_speed_mps=3.0)
    trajs = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, PredictorConfig()).predict(
        [going, second2], {}, head.stamp_s
    )
    follower = [t for t in trajs if t.vehicle_id == 9002]
    assert follower and all("held" not in t.status for t in follower)


def test_traj_green_queue_waits_for_its_leader_but_its_head_goes(scene: SyntheticScene) -> None:
    from yieldpred_ros.core.types import PhaseState

    st = next(s for s in _states(scene, scene.episodes[0].yellow_start_s) if s.distance_to_stop_bar_m > 20)
    green = {"phase": PhaseState.PROTECTED_MOVEMENT_ALLOWED, "phase_elapsed_s": 1.0,
             "phase_remaining_s": 30.0, "yellow_elapsed_s": math.nan,
             "yellow_remaining_s": math.nan}  # fmt: skip
    head = dataclasses.replace(st, vehicle_id=9101, distance_to_stop_bar_m=3.0, speed_mps=0.0, accel_mps2=0.0,
                               leader_id=-1, gap_m=math.nan, leader_speed_mps=math.nan, **green)  # fmt: skip
    second = dataclasses.replace(head, vehicle_id=9102, distance_to_stop_bar_m=3.0 + head.length_m + 2.5,
                                 leader_id=9101, gap_m=2.5, leader_speed_mps=0.0)  # fmt: skip
    for hold, held in ((True, True), (False, False)):
        cfg = PredictorConfig(hold_standing=hold)
        pred = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, cfg)
        trajs = {t.vehicle_id: t for t in pred.predict([head, second], {}, head.stamp_s)}
        assert trajs[9101].speed_mps[-1] > 1.0  # the head drives off on green either way
        assert ("until its leader moves" in trajs[9102].status) == held
        if held:
            assert np.allclose(trajs[9102].speed_mps, 0.0)


def _cruiser(scene: SyntheticScene, speed: float, accel: float, t: float) -> list[ApproachState]:
    """One vehicle alone on green, 1.6 s of history at 0.1 s ending at ``t``: speed ``speed``
    at ``t``, changing at ``accel``."""
    from yieldpred_ros.core.types import PhaseState

    ap = scene.map.approaches[0]
    base = _states(scene, 10.0)[0]
    out = []
    for k in range(-16, 1):
        dt = 0.1 * k
        v = speed + accel * dt
        d = 120.0 - (speed * dt + 0.5 * accel * dt * dt)
        fields = dict(  # noqa: C408 (keyword form reads as the dataclass's fields)
            stamp_s=t + dt, vehicle_id=77, intersection_id=ap.intersection_id,
            direction=ap.direction, movement=ap.movement, distance_to_stop_bar_m=d,
            lateral_offset_m=0.0, speed_mps=v, accel_mps2=accel, heading_rel_rad=0.0,
            leader_id=-1, gap_m=math.nan, leader_speed_mps=math.nan, relative_speed_mps=math.nan,
            phase=PhaseState.PROTECTED_MOVEMENT_ALLOWED, speed_limit_mps=15.0,
        )  # fmt: skip
        out.append(dataclasses.replace(base, **fields))
    return out


def _pass_speed_at_horizon(
    scene: SyntheticScene, config: PredictorConfig, speed: float, accel: float
) -> float:
    config = dataclasses.replace(config, update_lambda=False)
    pred = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, config)
    hist = _cruiser(scene, speed, accel, 50.0)
    for st in hist:
        pred.observe([st])
    (tj,) = pred.predict([hist[-1]], {}, 50.0)
    assert tj.mode == Intention.PASS and not tj.fallback, tj.status
    return float(tj.speed_mps[-1])


def test_traj_observed_reference_speed_keeps_a_slow_cruiser_slow(scene: SyntheticScene) -> None:
    # a driver cruising at 10 m/s under a 15 m/s limit: the limit pulls it up, its own
    # reference (the highest speed seen while not accelerating) keeps it near its speed; the
    # optimiser's own paths (ca_blend 0: constant acceleration would dilute both the same way)
    limit = PredictorConfig(reference_speed="limit", ca_blend=0.0)
    observed = PredictorConfig(reference_speed="observed", ca_blend=0.0)
    v_limit = _pass_speed_at_horizon(scene, limit, 10.0, 0.0)
    v_observed = _pass_speed_at_horizon(scene, observed, 10.0, 0.0)
    assert v_limit > 10.3
    assert abs(v_observed - 10.0) < 0.25 * (v_limit - 10.0)
    # still getting up to speed (trend above reference_accel_mps2): the limit, as before
    assert _pass_speed_at_horizon(scene, observed, 8.0, 1.0) == pytest.approx(
        _pass_speed_at_horizon(scene, limit, 8.0, 1.0), abs=1e-9
    )


def test_traj_reference_speed_moves_the_target_not_the_ceiling() -> None:
    from yieldpred_ros.core.trajectory.optimizer import OptimizerConfig, ProblemInput, speed_ceiling

    w = TrajectoryWeights.default().effective(Intention.PASS, 0.5)
    inp = ProblemInput(x0=-80.0, y0=0.0, v0=10.0, a0=0.0, psi0=0.0, v_lim=15.0, weights=w)
    assert inp.v_target == 15.0
    assert dataclasses.replace(inp, v_ref=10.0).v_target == 10.0
    # the ceiling is a function of the limit only (v_ref is not an argument of it)
    assert speed_ceiling(10.0, 0.0, inp.v_lim, OptimizerConfig()) == pytest.approx(1.15 * 15.0)


def test_traj_ca_blend_combines_the_paths_within_the_bar_and_the_limit(scene: SyntheticScene) -> None:
    """The solved path is (1 - w) the optimiser's plus w constant acceleration's; a STOP path
    stays behind the optimiser's own stop, and constant acceleration's gain is capped at the
    speed limit (a vehicle accelerating at 3 m/s^2 would gain 9 m/s in 3 s)."""
    from yieldpred_ros.core.trajectory.baseline import constant_acceleration

    st0 = next(s for s in _states(scene, 20.0) if s.speed_mps > 3.0)
    ap = scene.map.find(st0.intersection_id, st0.direction, st0.movement)
    assert ap is not None
    v0 = ap.speed_limit_mps - 1.0
    st = dataclasses.replace(st0, distance_to_stop_bar_m=20.0, accel_mps2=3.0, speed_mps=v0)
    n, dt = 30, 0.1
    t = dt * np.arange(1, n + 1)
    s0 = -st.distance_to_stop_bar_m
    opt_s = s0 + np.minimum(st.speed_mps * t, 18.0)  # stops 2 m before the bar
    opt_l, opt_v, opt_a = np.full(n, st.lateral_offset_m), np.full(n, st.speed_mps), np.zeros(n)
    off = TrajectoryPredictor(
        TrajectoryWeights.default(), scene.map, PredictorConfig(ca_blend=0.0, ca_blend_stop=0.0)
    )
    for mode in (Intention.PASS, Intention.STOP):
        got = off._combined(st, ap, mode, opt_s, opt_l, opt_v, opt_a)
        for out, want in zip(got, (opt_s, opt_l, opt_v, opt_a), strict=True):
            np.testing.assert_array_equal(out, want)
    w = 0.3
    on = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, PredictorConfig(ca_blend=w))
    s, _, v, a = on._combined(st, ap, Intention.PASS, opt_s, opt_l, opt_v, opt_a)
    a_cap = 1.0 / (n * dt)  # from speed_limit - 1 to the limit in the horizon
    ca_s, _, _ = constant_acceleration(s0, st.lateral_offset_m, v0, a_cap, st.heading_rel_rad, n, dt)
    np.testing.assert_allclose(s, (1 - w) * opt_s + w * ca_s)
    assert v.max() <= ap.speed_limit_mps + 1e-9
    np.testing.assert_allclose(a, w * 1.0 / (n * dt))  # the capped acceleration, combined too
    s_stop, _, _, _ = on._combined(st, ap, Intention.STOP, opt_s, opt_l, opt_v, opt_a)
    assert s_stop.max() <= opt_s.max() + 1e-12 and np.all(np.diff(s_stop) >= -1e-12)
    assert s_stop.max() < s.max()  # the PASS combination went further
    # the STOP mode has its own weight (ca_blend_stop); short of the optimiser's stop it is
    # the same combination at that weight
    ws = 0.7
    stop_only = TrajectoryPredictor(
        TrajectoryWeights.default(), scene.map, PredictorConfig(ca_blend=0.0, ca_blend_stop=ws)
    )
    s_pass, _, _, _ = stop_only._combined(st, ap, Intention.PASS, opt_s, opt_l, opt_v, opt_a)
    np.testing.assert_array_equal(s_pass, opt_s)
    s_ws, _, _, _ = stop_only._combined(st, ap, Intention.STOP, opt_s, opt_l, opt_v, opt_a)
    short = (1 - ws) * opt_s + ws * ca_s < opt_s.max()
    assert short[:5].all()
    np.testing.assert_allclose(s_ws[short], ((1 - ws) * opt_s + ws * ca_s)[short])


def test_traj_ca_blend_runs_pass_paths_on_the_speed_trend_and_stop_paths_on_the_reported_accel(
    scene: SyntheticScene,
) -> None:
    """ca_blend_accel "speed_trend_pass" (the default): a PASS path's constant-acceleration part
    uses the slope of the vehicle's own observed speeds, a STOP path's the reported
    acceleration (braking shows there first); without a second of history, the reported one."""
    from yieldpred_ros.core.trajectory.baseline import constant_acceleration

    st0 = next(s for s in _states(scene, 20.0) if s.speed_mps > 3.0)
    ap = scene.map.find(st0.intersection_id, st0.direction, st0.movement)
    assert ap is not None
    n, dt, w = 30, 0.1, 0.4
    v_now = ap.speed_limit_mps - 4.0  # room to accelerate at 1 m/s^2 for 3 s under the limit
    # observed: speeds rising at 1 m/s^2 over the last second; reported now: braking at 2 m/s^2
    hist = [
        dataclasses.replace(st0, stamp_s=st0.stamp_s - 1.0 + 0.1 * k, speed_mps=v_now - 1.0 + 0.1 * k)
        for k in range(11)
    ]
    st = dataclasses.replace(hist[-1], accel_mps2=-2.0, distance_to_stop_bar_m=80.0)
    opt_s = -st.distance_to_stop_bar_m + st.speed_mps * dt * np.arange(1, n + 1)
    opt_l, opt_v, opt_a = np.full(n, st.lateral_offset_m), np.full(n, st.speed_mps), np.zeros(n)

    def combined(how: str, mode: Intention, observe: bool) -> np.ndarray:
        cfg = PredictorConfig(ca_blend=w, ca_blend_stop=w, ca_blend_accel=how)
        pred = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, cfg)
        if observe:
            for h in hist:
                pred.observe([h])
        return pred._combined(st, ap, mode, opt_s, opt_l, opt_v, opt_a)[0]

    def expect(a: float) -> np.ndarray:
        ca_s, _, _ = constant_acceleration(
            -st.distance_to_stop_bar_m, st.lateral_offset_m, st.speed_mps, a, st.heading_rel_rad, n, dt
        )
        return (1 - w) * opt_s + w * ca_s

    np.testing.assert_allclose(combined("speed_trend_pass", Intention.PASS, True), expect(1.0), atol=1e-9)
    np.testing.assert_allclose(combined("speed_trend_pass", Intention.STOP, True)[:5], expect(-2.0)[:5])
    np.testing.assert_allclose(combined("reported", Intention.PASS, True), expect(-2.0))
    np.testing.assert_allclose(combined("blend", Intention.PASS, True), expect(-0.5), atol=1e-9)
    np.testing.assert_allclose(combined("speed_trend_pass", Intention.PASS, False), expect(-2.0))
    with pytest.raises(ValueError, match="ca_blend_accel must be one of"):
        TrajectoryPredictor(TrajectoryWeights.default(), scene.map, PredictorConfig(ca_blend_accel="smooth"))
    with pytest.raises(ValueError, match="initial_accel must be one of"):
        TrajectoryPredictor(TrajectoryWeights.default(), scene.map, PredictorConfig(initial_accel="trend"))


def test_traj_a_queue_head_launching_on_green_is_predicted_to_go(scene: SyntheticScene) -> None:
    """Standing at the bar for the last 1.6 s, now pulling away at 2.5 m/s^2: its speed trend
    is still flat and its highest recent speed 0, so without ``launch_reference`` its target is
    that 0 m/s; without ``launch_blend`` constant acceleration is not combined (it is slower
    than ``CA_BLEND_MIN_SPEED_MPS``). The development replays' queue heads went ~11 m in 3 s.
    The shipped weights (learned with the observed reference)."""
    hist = [dataclasses.replace(st, speed_mps=0.0, accel_mps2=0.0, distance_to_stop_bar_m=1.0)
            for st in _cruiser(scene, 0.0, 0.0, 50.0)]  # fmt: skip
    hist[-1] = dataclasses.replace(hist[-1], speed_mps=0.2, accel_mps2=2.5)

    from pathlib import Path

    shipped = TrajectoryWeights.load(Path(__file__).resolve().parents[2] / "config/models/trajectory.json")
    assert shipped.reference.kind == "observed"

    def travelled(**over: object) -> float:
        cfg = dataclasses.replace(PredictorConfig(), update_lambda=False, **over)
        pred = TrajectoryPredictor(shipped, scene.map, cfg)
        for st in hist:
            pred.observe([st])
        (tj,) = pred.predict([hist[-1]], {}, 50.0)
        assert tj.mode == Intention.PASS and not tj.fallback, tj.status
        return float(hist[-1].distance_to_stop_bar_m - tj.distance_to_stop_bar_m[-1])

    default = travelled()
    neither = travelled(launch_reference=False, launch_blend=False)
    reference_only = travelled(launch_blend=False)
    blend_only = travelled(launch_reference=False)
    assert PredictorConfig().launch_reference and PredictorConfig().launch_blend
    assert neither < 3.0  # the old prediction: ~2 m
    assert reference_only > 10.0 and default > 10.0  # constant acceleration alone: 11.3 m
    assert neither < blend_only < default
    # a standing vehicle not accelerating is not launched
    hist[-1] = dataclasses.replace(hist[-1], speed_mps=0.0, accel_mps2=0.1)
    assert travelled() == pytest.approx(travelled(launch_reference=False, launch_blend=False), abs=1e-6)


def test_traj_past_the_bar_a_moving_vehicle_keeps_its_heading(scene: SyntheticScene) -> None:
    """Inside the junction the approach's axis is not the road (a turning vehicle): the solved
    path keeps its step lengths but runs along the vehicle's heading; before the bar, and with
    ``past_bar_heading`` off, the path is the optimiser's (steering back to the axis)."""
    t = next(
        ts
        for ts in np.arange(5.0, 75.0, 0.5)
        if any(s.distance_to_stop_bar_m < -2.0 and s.speed_mps > 3.0 for s in _states(scene, ts))
    )
    psi0 = 0.25
    states = [
        dataclasses.replace(s, heading_rel_rad=psi0) if s.distance_to_stop_bar_m < 0 else s
        for s in _states(scene, t)
    ]
    past = next(s for s in states if s.distance_to_stop_bar_m < -2.0 and s.speed_mps > 3.0)
    ap = scene.map.find(past.intersection_id, past.direction, past.movement)

    def run(on: bool) -> dict[tuple[int, int], object]:
        pred = TrajectoryPredictor(
            TrajectoryWeights.default(), scene.map, PredictorConfig(past_bar_heading=on, update_lambda=False)
        )
        return {(tj.vehicle_id, int(tj.mode)): tj for tj in pred.predict(states, {}, t)}

    on, off = run(True), run(False)
    assert on.keys() == off.keys()
    # moved: the moving vehicles past the bar, and (through the leader's path) their followers
    moved = {s.vehicle_id for s in states if s.distance_to_stop_bar_m < 0.0 and s.speed_mps >= 0.3}
    for _ in states:
        moved |= {s.vehicle_id for s in states if s.has_leader and s.leader_id in moved}
    assert len(moved) < len(states)
    for key, tj in on.items():
        if key[0] not in moved:
            assert np.array_equal(tj.x_m, off[key].x_m) and np.array_equal(tj.y_m, off[key].y_m)
    tj, ref = on[(past.vehicle_id, int(Intention.PASS))], off[(past.vehicle_id, int(Intention.PASS))]
    assert not tj.fallback and not ref.fallback
    np.testing.assert_allclose(tj.heading_rad - ap.heading_rad, psi0, atol=1e-12)
    assert abs(ref.heading_rad[-1] - ap.heading_rad) < psi0  # the optimiser steers back to the axis

    def front(traj: object) -> tuple[np.ndarray, np.ndarray]:
        s_c, l_c = ap.to_road(traj.x_m, traj.y_m)
        psi = traj.heading_rad - ap.heading_rad
        half = past.length_m / 2
        return s_c + half * np.cos(psi), l_c + half * np.sin(psi)

    s_on, l_on = front(tj)
    s_off, l_off = front(ref)
    x0, y0 = -past.distance_to_stop_bar_m, past.lateral_offset_m
    np.testing.assert_allclose(l_on - y0, math.tan(psi0) * (s_on - x0), atol=1e-6)

    def steps(s: np.ndarray, lat: np.ndarray) -> np.ndarray:
        return np.hypot(np.diff(s, prepend=x0), np.diff(lat, prepend=y0))

    np.testing.assert_allclose(steps(s_on, l_on), steps(s_off, l_off), atol=1e-6)


def test_traj_a_slow_vehicle_before_the_bar_points_along_its_approach(scene: SyntheticScene) -> None:
    """A heading measured from the motion of a near-standing vehicle is noise: below
    ``align_below_mps`` (before the bar) its path and the front-to-centre offset of its points
    run along the approach; a faster one keeps its heading, and 0 keeps it for all (as before)."""
    t = 20.0
    base = [s for s in _states(scene, t) if s.distance_to_stop_bar_m > 5.0 and not s.has_leader]
    assert base
    st = dataclasses.replace(base[0], heading_rel_rad=0.3)
    ap = scene.map.find(st.intersection_id, st.direction, st.movement)

    def heading(speed: float, align: float) -> np.ndarray:
        cfg = PredictorConfig(align_below_mps=align, update_lambda=False)
        pred = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, cfg)
        out = pred.predict([dataclasses.replace(st, speed_mps=speed)], {}, t)
        assert out and not any(tj.fallback for tj in out)
        return np.concatenate([tj.heading_rad - ap.heading_rad for tj in out])

    assert np.abs(heading(0.5, 1.0)).max() < 1e-6
    assert heading(0.5, 0.0)[0] > 0.1
    assert heading(5.0, 1.0)[0] > 0.1


def test_traj_align_past_bar_extends_the_alignment_into_the_junction(scene: SyntheticScene) -> None:
    """``align_past_bar`` (a tracker whose headings are noise): past the bar a vehicle under
    ``align_below_mps`` points along its approach too; without it, it keeps its heading there.
    It contradicts ``past_bar_heading`` and is refused with it."""
    t = next(
        ts
        for ts in np.arange(5.0, 75.0, 0.5)
        if any(s.distance_to_stop_bar_m < -2.0 and s.speed_mps > 3.0 for s in _states(scene, ts))
    )
    past = next(s for s in _states(scene, t) if s.distance_to_stop_bar_m < -2.0 and s.speed_mps > 3.0)
    st = dataclasses.replace(past, heading_rel_rad=0.3, leader_id=-1)
    ap = scene.map.find(st.intersection_id, st.direction, st.movement)

    def first_heading(**kw: object) -> float:
        cfg = PredictorConfig(update_lambda=False, **kw)  # type: ignore[arg-type]
        out = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, cfg).predict([st], {}, t)
        assert out and not any(tj.fallback for tj in out)
        return float(out[0].heading_rad[0] - ap.heading_rad)

    assert first_heading(align_below_mps=50.0) > 0.1  # before the bar only: the heading stays
    assert abs(first_heading(align_below_mps=50.0, align_past_bar=True)) < 1e-6
    assert first_heading(align_below_mps=1.0, align_past_bar=True) > 0.1  # faster than the threshold
    both = PredictorConfig(align_past_bar=True, past_bar_heading=True)
    with pytest.raises(ValueError, match="contradict"):
        TrajectoryPredictor(TrajectoryWeights.default(), scene.map, both)


def test_traj_reference_smoothing_takes_the_highest_mean_not_the_highest_noise_sample() -> None:
    """``reference_smoothing_s``: with speeds alternating 10 +- 1 m/s the highest sample is 11,
    the highest 1 s trailing mean ~10; the mean is causal (a speed never sees later ones)."""
    from yieldpred_ros.core.trajectory.reference import ReferenceSpeedConfig, reference_speed, trailing_mean

    t = np.round(np.arange(0.0, 6.0, 0.1), 10)
    v = 10.0 + np.where(np.arange(len(t)) % 2 == 0, 1.0, -1.0)
    cfg = ReferenceSpeedConfig()
    raw = reference_speed(t, v, float(t[-1]), 30.0, cfg)
    smooth = reference_speed(t, trailing_mean(t, v, 1.0), float(t[-1]), 30.0, cfg)
    assert raw == pytest.approx(11.0) and abs(smooth - 10.0) < 0.2
    w = trailing_mean(t, v, 1.0)
    np.testing.assert_allclose(w[0], v[0])  # only itself so far
    np.testing.assert_allclose(w[3], v[:4].mean())
    np.testing.assert_allclose(trailing_mean(t, v, 0.0), v)
