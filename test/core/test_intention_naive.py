"""The naive reachability baseline: its distance formula and its answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from intention_fixtures import yellow_state

from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.intention import NaiveConfig, NaivePredictor, max_travel_distance
from yieldpred_ros.core.types import IntentionSource, PhaseState


def test_max_travel_distance_accelerates_then_holds() -> None:
    # 10 m/s, a=2 up to 14 m/s takes 2 s (24 m), then 1 s at 14 m/s: 38 m
    d = max_travel_distance(np.array([10.0]), np.array([3.0]), np.array([14.0]), 2.0)
    assert d[0] == pytest.approx(38.0)
    # already above v_max: holds its own speed
    d = max_travel_distance(np.array([20.0]), np.array([2.0]), np.array([14.0]), 2.0)
    assert d[0] == pytest.approx(40.0)
    # no time left: nothing
    assert max_travel_distance(np.array([10.0]), np.array([-1.0]), np.array([14.0]), 2.0)[0] == 0.0


def test_reachable_passes_unreachable_stops_marked_naive() -> None:
    naive = NaivePredictor()
    near, far = naive.predict(
        [yellow_state(distance_to_stop_bar_m=30.0), yellow_state(vehicle_id=8, distance_to_stop_bar_m=45.0)]
    )
    # v0 12, T 2.5, v_max 17.2: t_a 2.5 s -> 36.25 m
    assert (near.p_pass, near.source, near.reason) == (1.0, IntentionSource.RULE, "naive")
    assert (far.p_stop, far.reason) == (1.0, "naive")


def test_margin_makes_it_stricter() -> None:
    (est,) = NaivePredictor(NaiveConfig(margin_m=10.0)).predict([yellow_state(distance_to_stop_bar_m=30.0)])
    assert est.p_stop == 1.0


def test_same_rules_outside_yellow() -> None:
    green, unavailable, nan_speed = NaivePredictor().predict(
        [
            yellow_state(phase=PhaseState.PROTECTED_MOVEMENT_ALLOWED),
            yellow_state(phase=PhaseState.UNAVAILABLE),
            yellow_state(speed_mps=math.nan),
        ]
    )
    assert (green.p_pass, green.reason) == (1.0, "green")
    assert (unavailable.source, unavailable.reason) == (IntentionSource.NONE, "no signal state")
    assert (nan_speed.source, nan_speed.reason) == (IntentionSource.NONE, "non-finite speed")


def test_bad_a_max() -> None:
    with pytest.raises(ConfigError, match="a_max_mps2 must be > 0"):
        NaivePredictor(NaiveConfig(a_max_mps2=0.0))


def test_bad_speed_limit_factor() -> None:
    with pytest.raises(ConfigError, match="speed_limit_factor must be > 0"):
        NaivePredictor(NaiveConfig(speed_limit_factor=-1.0))
