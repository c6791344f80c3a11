"""Published modes and their probabilities (core.modes) and the predictor's use of
the red-light model's stopping term: a vehicle that cannot stop before the bar is published
passing, one that can keeps the intention's probabilities."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from yieldpred_ros.core.modes import intention_modes, pass_probability, with_cannot_stop
from yieldpred_ros.core.red_light import RedLightParams, p_no_stop
from yieldpred_ros.core.trajectory.predictor import PredictorConfig, TrajectoryPredictor
from yieldpred_ros.core.trajectory.synthetic import simulate_scene
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import ApproachState, Intention, IntentionEstimate, IntentionSource, PhaseState

R, Y = PhaseState.STOP_AND_REMAIN, PhaseState.PROTECTED_CLEARANCE
P, S = Intention.PASS, Intention.STOP


def on(phase: PhaseState, d: float, v: float, vid: int = 1) -> ApproachState:
    return ApproachState(
        stamp_s=20.0, vehicle_id=vid, intersection_id=1, direction=1, movement=1, lane=1,
        x_m=-d, y_m=0.0, distance_to_stop_bar_m=d, lateral_offset_m=0.0, speed_mps=v, accel_mps2=0.0,
        heading_rel_rad=0.0, length_m=4.5, leader_id=-1, gap_m=math.nan, leader_speed_mps=math.nan,
        relative_speed_mps=math.nan, signal_group=11, phase=phase, phase_elapsed_s=1.0,
        phase_remaining_s=2.0 if phase.is_yellow else 30.0,
        yellow_elapsed_s=1.0 if phase.is_yellow else math.nan,
        yellow_remaining_s=2.0 if phase.is_yellow else math.nan,
        time_to_intersection_s=d / max(v, 0.5), speed_limit_mps=15.6,
    )  # fmt: skip


def rule(st: ApproachState, p_pass: float) -> IntentionEstimate:
    return IntentionEstimate(st.vehicle_id, st.stamp_s, p_pass, 1.0 - p_pass, IntentionSource.RULE, "")


def test_traj_modes_move_the_share_that_cannot_stop_to_pass() -> None:
    assert with_cannot_stop([(P, 0.2), (S, 0.8)], 0.5) == [(P, pytest.approx(0.6)), (S, pytest.approx(0.4))]
    # on red with no PASS hypothesis: added only above the floor
    assert with_cannot_stop([(S, 1.0)], 0.01) == [(S, 1.0)]
    assert with_cannot_stop([(S, 1.0)], 0.8) == [(P, pytest.approx(0.8)), (S, pytest.approx(0.2))]
    # nothing to move: green, past the bar, no stopping share
    assert with_cannot_stop([(P, 1.0)], 0.9) == [(P, 1.0)]
    assert with_cannot_stop([(P, 0.3), (S, 0.7)], 0.0) == [(P, 0.3), (S, 0.7)]
    assert pass_probability([(S, 1.0)]) == 0.0


def test_traj_predictor_publishes_a_red_runner_that_cannot_stop_as_passing() -> None:
    params = RedLightParams()  # the documented prior: 50 % at 4.5 m/s^2 required
    runner = on(R, 12.0, 15.0, vid=1)  # needs 9.4 m/s^2: cannot stop
    calm = on(R, 90.0, 10.0, vid=2)  # needs 0.6 m/s^2
    assert p_no_stop(runner, params) > 0.9 and p_no_stop(calm, params) < 0.01
    ests = {1: rule(runner, 0.0), 2: rule(calm, 0.0)}
    assert intention_modes(runner, ests[1]) == [(S, 1.0)]
    scene = simulate_scene(5, duration_s=20.0)
    with_physics = TrajectoryPredictor(TrajectoryWeights.default(), scene.map, stopping=params)
    assert dict(with_physics.modes_for(runner, ests[1]))[P] == pytest.approx(p_no_stop(runner, params))
    assert with_physics.modes_for(calm, ests[2]) == [(S, 1.0)]
    # the paper's probabilities: no stopping model, or the correction switched off
    plain = TrajectoryPredictor(TrajectoryWeights.default(), scene.map)
    off = TrajectoryPredictor(
        TrajectoryWeights.default(), scene.map, replace(PredictorConfig(), cannot_stop_passes=False),
        stopping=params,
    )  # fmt: skip
    assert plain.modes_for(runner, ests[1]) == off.modes_for(runner, ests[1]) == [(S, 1.0)]
    # and it is predicted: both modes come out, the PASS one most likely, driving on past the bar
    out = with_physics.predict([runner], ests, runner.stamp_s)
    modes = {t.mode: t for t in out}
    assert set(modes) == {P, S} and modes[P].probability > modes[S].probability
    assert modes[P].distance_to_stop_bar_m[-1] < -20.0 and modes[P].speed_mps[-1] > 14.0
    assert abs(modes[S].speed_mps[-1]) < 0.1  # the STOP hypothesis brakes to a stand
    # yellow: the intention's own PASS share is kept and topped up
    y = on(Y, 12.0, 15.0)
    est_y = IntentionEstimate(1, y.stamp_s, 0.3, 0.7, IntentionSource.LEARNED, "")
    p_y = dict(with_physics.modes_for(y, est_y))[P]
    assert p_y == pytest.approx(0.3 + 0.7 * p_no_stop(y, params))
