"""A turning vehicle's path through the junction from the map's own approaches (``turns``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from yieldpred_ros.core.geometry import Approach, IntersectionMap, wrap_angle
from yieldpred_ros.core.trajectory.predictor import PredictorConfig, TrajectoryPredictor
from yieldpred_ros.core.trajectory.synthetic import simulate_scene, synthetic_approach
from yieldpred_ros.core.trajectory.turns import (
    TURN_LATERAL_ACCEL_MPS2,
    along_curve,
    exit_approach,
    turn_curve,
)
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import ApproachState, Intention

# a four-way junction east of the synthetic eastbound approach's bar (x = 0): northbound traffic
# crosses it on the east half (bar at y = -10), southbound on the west half (bar at y = +10)
EB = synthetic_approach()
NB = Approach(1, 2, 1, ((17.0, -10.0), (10.0, -10.0)), 15.6, lane_count=2)
SB = Approach(1, 4, 1, ((3.0, 10.0), (10.0, 10.0)), 15.6, lane_count=2)
OTHER = Approach(2, 2, 1, ((117.0, -10.0), (110.0, -10.0)), 15.6, lane_count=2)  # another junction
FOUR_WAY = IntersectionMap((EB, NB, SB, OTHER))


def test_the_exit_is_the_approach_a_quarter_turn_that_way_at_the_same_junction() -> None:
    assert exit_approach(FOUR_WAY, EB, +0.3) is NB
    assert exit_approach(FOUR_WAY, EB, -0.3) is SB
    assert exit_approach(IntersectionMap((EB, OTHER)), EB, +0.3) is None  # only another junction's


def test_a_left_turn_leaves_along_the_heading_and_ends_on_the_departure_axis() -> None:
    s0, l0, psi0 = 3.0, -1.8, 0.4
    curve = turn_curve(EB, NB, s0, l0, psi0)
    assert curve is not None
    s, lat, arc = curve
    assert (s[0], lat[0]) == pytest.approx((s0, l0))
    assert math.atan2(lat[1] - lat[0], s[1] - s[0]) == pytest.approx(psi0, abs=5e-3)
    assert np.all(np.diff(arc) > 0)
    # the straight run after the curve lies on NB's axis (l = 0 in its frame), heading north
    x, y = EB.to_map_array(s[-50:], lat[-50:])
    _, l_nb = NB.to_road_array(x, y)
    np.testing.assert_allclose(l_nb, 0.0, atol=1e-9)
    heading_out = math.atan2(y[-1] - y[-2], x[-1] - x[-2])
    assert wrap_angle(heading_out - NB.heading_rad) == pytest.approx(0.0, abs=1e-9)


def test_no_curve_when_the_heading_does_not_meet_the_departure_axis_ahead() -> None:
    assert turn_curve(EB, NB, 3.0, 0.0, math.pi / 2) is None  # parallel to it
    assert turn_curve(EB, NB, 30.0, 0.0, 0.3) is None  # already beyond it: the axis is behind


def test_the_speed_on_the_curve_is_held_to_the_lateral_acceleration() -> None:
    curve = turn_curve(EB, NB, 3.0, -1.8, 0.4)
    assert curve is not None
    dt, v0 = 0.1, 10.0
    steps = np.full(30, v0 * dt)
    s, lat, heading, v, a = along_curve(*curve, steps, v0, dt)
    assert v.min() < 0.8 * v0  # slowed for the curve
    assert np.all(np.diff(v, prepend=v0) >= -3.0 * dt - 1e-9)  # braking at most 3 m/s^2
    np.testing.assert_allclose(a, np.diff(v, prepend=v0) / dt)
    # where it slowed, it was at the cap sqrt(a_lat / curvature) of the point it left from
    travelled = np.hypot(np.diff(s, prepend=3.0), np.diff(lat, prepend=-1.8))
    np.testing.assert_allclose(travelled, v * dt, rtol=0.02, atol=0.01)
    assert heading[-1] > heading[0]  # turning left
    # slow enough for the curve: the steps as they were
    _, _, _, v_slow, _ = along_curve(*curve, np.full(30, 0.2), 2.0, dt, TURN_LATERAL_ACCEL_MPS2)
    np.testing.assert_allclose(v_slow, 2.0)


def test_the_predictor_turns_a_vehicle_past_the_bar_only_with_past_bar_turns() -> None:
    """A moving vehicle past the bar heading 0.4 rad left of its axis: with ``past_bar_turns`` (default)
    its path ends heading north, on the northbound departure road; without, along its heading
    (``past_bar_heading``) or the optimiser's; a small heading is not a turn, nor an aligned
    one."""
    scene = simulate_scene(5, duration_s=80.0)

    def states(t: float) -> list[ApproachState]:
        rows = ((tr, tr.index_at(t)) for tr in scene.tracks)
        return [tr.state(r) for tr, r in rows if r is not None]

    past = next(
        st
        for t in np.arange(5.0, 75.0, 0.5)
        for st in states(float(t))
        if -8.0 < st.distance_to_stop_bar_m < -1.0 and st.speed_mps > 3.0
    )
    st = dataclasses.replace(past, heading_rel_rad=0.4, leader_id=-1)

    def path(psi: float = 0.4, **kw: object) -> object:
        cfg = PredictorConfig(update_lambda=False, **kw)  # type: ignore[arg-type]
        pred = TrajectoryPredictor(TrajectoryWeights.default(), FOUR_WAY, cfg)
        out = pred.predict([dataclasses.replace(st, heading_rel_rad=psi)], {}, st.stamp_s)
        best = max(out, key=lambda tj: tj.probability)
        assert not best.fallback and best.mode == Intention.PASS
        return best

    turned, straight = path(), path(past_bar_turns=False, past_bar_heading=True)  # on by default
    assert wrap_angle(turned.heading_rad[-1] - NB.heading_rad) == pytest.approx(0.0, abs=0.15)
    assert wrap_angle(straight.heading_rad[-1] - EB.heading_rad) == pytest.approx(0.4, abs=1e-9)
    _, l_nb = NB.to_road_array(turned.x_m[-5:], turned.y_m[-5:])
    assert np.abs(l_nb).max() < 1.5  # on the departure road, about its axis
    # a heading under the threshold is not a turn: as past_bar_heading alone
    small_t = path(0.1, past_bar_heading=True)
    small_h = path(0.1, past_bar_turns=False, past_bar_heading=True)
    np.testing.assert_array_equal(small_t.x_m, small_h.x_m)
    # where the predictor aligns the vehicle with its approach (align_past_bar below
    # align_below_mps) it has no heading to turn by: as the alignment alone
    aligned = {"align_past_bar": True, "align_below_mps": 50.0}
    np.testing.assert_array_equal(path(**aligned).x_m, path(past_bar_turns=False, **aligned).x_m)
