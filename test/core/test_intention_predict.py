"""Online answers: rules by signal state and every bad-input path of the hot path."""

from __future__ import annotations

import math

import numpy as np
from intention_fixtures import trained_model, yellow_state

from yieldpred_ros.core.types import Intention, IntentionSource, PhaseState


def _one(**kw: object):  # type: ignore[no-untyped-def]
    (est,) = trained_model().predict([yellow_state(**kw)])
    return est


def test_yellow_state_is_learned_with_complementary_probabilities() -> None:
    est = _one()
    assert est.source == IntentionSource.LEARNED
    assert est.reason == ""
    assert 0.0 <= est.p_pass <= 1.0
    assert est.p_pass + est.p_stop == 1.0
    assert est.speed_mps == 12.0 and est.time_to_intersection_s == 40.0 / 12.0


def test_close_fast_vehicle_passes_far_slow_braking_vehicle_stops() -> None:
    near = _one(distance_to_stop_bar_m=8.0, speed_mps=15.0, accel_mps2=0.5, time_to_intersection_s=8 / 15)
    far = _one(
        distance_to_stop_bar_m=80.0,
        speed_mps=10.0,
        accel_mps2=-2.5,
        time_to_intersection_s=8.0,
        yellow_elapsed_s=2.5,
        yellow_remaining_s=1.0,
    )
    assert near.most_likely == Intention.PASS and near.p_pass > 0.9
    assert far.most_likely == Intention.STOP and far.p_stop > 0.9


def test_green_is_rule_pass() -> None:
    est = _one(phase=PhaseState.PROTECTED_MOVEMENT_ALLOWED, yellow_elapsed_s=math.nan)
    assert (est.source, est.p_pass, est.reason) == (IntentionSource.RULE, 1.0, "green")


def test_red_is_rule_stop() -> None:
    est = _one(phase=PhaseState.STOP_AND_REMAIN, yellow_elapsed_s=math.nan)
    assert (est.source, est.p_stop, est.reason) == (IntentionSource.RULE, 1.0, "red")


def test_red_past_the_bar_is_rule_pass() -> None:
    est = _one(phase=PhaseState.STOP_AND_REMAIN, distance_to_stop_bar_m=-3.0)
    assert (est.source, est.p_pass, est.reason) == (IntentionSource.RULE, 1.0, "past stop bar")


def test_yellow_past_the_bar_is_rule_pass() -> None:
    est = _one(distance_to_stop_bar_m=-0.5)
    assert (est.source, est.p_pass) == (IntentionSource.RULE, 1.0)


def test_no_signal_state_is_none_with_reason() -> None:
    est = _one(phase=PhaseState.UNAVAILABLE)
    assert est.source == IntentionSource.NONE
    assert est.reason == "no signal state"
    assert math.isnan(est.p_pass) and math.isnan(est.p_stop)
    assert est.most_likely == Intention.UNKNOWN


def test_nan_speed_is_none_with_reason() -> None:
    est = _one(speed_mps=math.nan)
    assert (est.source, est.reason) == (IntentionSource.NONE, "non-finite speed")


def test_inf_acceleration_is_none_with_reason() -> None:
    est = _one(accel_mps2=math.inf)
    assert (est.source, est.reason) == (IntentionSource.NONE, "non-finite acceleration")


def test_nan_distance_is_none_with_reason() -> None:
    est = _one(distance_to_stop_bar_m=math.nan)
    assert (est.source, est.reason) == (IntentionSource.NONE, "non-finite distance")


def test_inf_relative_speed_is_none_but_nan_means_no_leader() -> None:
    bad = _one(relative_speed_mps=math.inf, leader_id=3, gap_m=20.0)
    assert (bad.source, bad.reason) == (IntentionSource.NONE, "non-finite relative speed")
    no_leader = _one(relative_speed_mps=math.nan)
    assert no_leader.source == IntentionSource.LEARNED


def test_far_leader_counts_as_no_leader() -> None:
    model = trained_model()
    far = _one(relative_speed_mps=-4.0, leader_id=3, gap_m=model.max_leader_gap_m + 10.0)
    none = _one()
    assert far.p_pass == none.p_pass
    near = _one(relative_speed_mps=-4.0, leader_id=3, gap_m=10.0)
    assert near.p_pass != none.p_pass


def test_out_of_range_evidence_is_clipped_counted_and_finite() -> None:
    model = trained_model()
    states = [yellow_state(speed_mps=80.0, time_to_intersection_s=0.5), yellow_state()]
    out = model.predict_arrays(
        {
            "phase": np.array([int(s.phase) for s in states]),
            **{
                name: np.array([getattr(s, name) for s in states])
                for name in (
                    "stamp_s",
                    "distance_to_stop_bar_m",
                    "speed_mps",
                    "accel_mps2",
                    "gap_m",
                    "relative_speed_mps",
                    "yellow_elapsed_s",
                    "yellow_remaining_s",
                    "time_to_intersection_s",
                    "speed_limit_mps",
                )
            },
        }
    )
    assert out.n_clipped == 1 and bool(out.clipped[0])
    assert out.reason[0] == ""
    assert np.all(np.isfinite(out.p_pass))


def test_mixed_batch_never_raises_and_only_none_is_nan() -> None:
    states = [
        yellow_state(vehicle_id=k, speed_mps=v, phase=ph, distance_to_stop_bar_m=d)
        for k, (v, ph, d) in enumerate(
            [
                (12.0, PhaseState.PROTECTED_CLEARANCE, 30.0),
                (math.nan, PhaseState.PROTECTED_CLEARANCE, 30.0),
                (12.0, PhaseState.UNAVAILABLE, 30.0),
                (12.0, PhaseState.DARK, 30.0),
                (12.0, PhaseState.PROTECTED_MOVEMENT_ALLOWED, -2.0),
                (-1.0, PhaseState.PROTECTED_CLEARANCE, 1e6),
            ]
        )
    ]
    ests = trained_model().predict(states)
    assert [e.vehicle_id for e in ests] == list(range(6))
    for e in ests:
        assert (e.source == IntentionSource.NONE) == math.isnan(e.p_pass)
    assert ests[3].reason == "signal dark"


def test_empty_input_gives_empty_output() -> None:
    assert trained_model().predict([]) == []
