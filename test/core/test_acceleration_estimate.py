"""AccelerationEstimator: trackers without acceleration keep their vehicles."""

from __future__ import annotations

import math

import pytest

from yieldpred_ros.core.acceleration import AccelerationConfig, AccelerationEstimator
from yieldpred_ros.core.association import ApproachAssociator
from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.geometry import Approach, IntersectionMap
from yieldpred_ros.core.types import (
    MovementState,
    PhaseState,
    SpatSnapshot,
    TrackedObject,
    TrackedObjectFrame,
)


def obj(oid: int, x: float, v: float, a: float = math.nan) -> TrackedObject:
    return TrackedObject(oid, x, 0.0, 0.0, v, a, 4.5, 1.8)


def frames(accel: float, n: int = 30, a_reported: float = math.nan) -> list[TrackedObjectFrame]:
    """One car braking at ``accel`` from 15 m/s, 10 Hz, acceleration not reported."""
    out = []
    for k in range(n):
        t = 0.1 * k
        out.append(TrackedObjectFrame(100.0 + t, (obj(1, -80.0 + 15.0 * t + 0.5 * accel * t * t,
                                                      15.0 + accel * t, a_reported),)))
    return out


def test_accel_estimate_converges_to_the_true_deceleration() -> None:
    est = AccelerationEstimator()
    got = [est.fill(f).objects[0].accel_mps2 for f in frames(-3.0)]
    assert got[0] == 0.0  # first sighting: nothing to difference yet
    assert all(math.isfinite(a) for a in got)
    assert got[-1] == pytest.approx(-3.0, abs=1e-6)
    assert est.n_estimated == len(got)


def test_accel_reported_values_pass_through_untouched() -> None:
    est = AccelerationEstimator()
    for f in frames(-3.0, a_reported=-2.5):
        assert est.fill(f) is f  # nothing to fill: the very same frame
    assert est.n_estimated == 0


def test_accel_gap_restarts_and_old_stamps_do_not_difference() -> None:
    est = AccelerationEstimator(AccelerationConfig(max_gap_s=0.5, smoothing=1.0))

    def a(t: float, x: float, v: float) -> float:
        return est.fill(TrackedObjectFrame(t, (obj(1, x, v),))).objects[0].accel_mps2

    a(10.0, 0.0, 10.0)
    assert a(10.1, 1.0, 10.5) == pytest.approx(5.0)
    assert a(10.1, 1.0, 99.0) == pytest.approx(5.0)  # same stamp again: not differenced
    assert a(12.0, 20.0, 8.0) == 0.0  # after a gap: restarts
    # a speed jump is clipped, and a non-finite speed is left for the association to reject
    jump = est.fill(TrackedObjectFrame(12.1, (obj(1, 21.0, 50.0), obj(2, 5.0, math.nan))))
    assert jump.objects[0].accel_mps2 == pytest.approx(10.0)
    assert math.isnan(jump.objects[1].accel_mps2)


def test_accel_forgets_objects_after_expiry() -> None:
    est = AccelerationEstimator(AccelerationConfig(expiry_s=1.0))
    est.fill(TrackedObjectFrame(1.0, (obj(1, 0.0, 10.0), obj(2, -20.0, 10.0))))
    est.fill(TrackedObjectFrame(3.0, (obj(2, 0.0, 10.0),)))
    assert len(est) == 1


@pytest.mark.parametrize("field", ["smoothing", "max_gap_s", "limit_mps2", "expiry_s"])
def test_accel_config_rejects_out_of_range(field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        AccelerationConfig(**{field: 0.0})


def test_accel_a_tracker_without_acceleration_keeps_its_vehicles() -> None:
    """Without the estimate the association rejects every object ("non-finite acceleration")."""
    ap = Approach(1, 1, 1, ((0.0, 5.4), (0.0, -5.4)), 15.6)
    assoc = ApproachAssociator(IntersectionMap((ap,)))
    green = PhaseState.PROTECTED_MOVEMENT_ALLOWED

    def spat(t: float) -> dict[int, SpatSnapshot]:
        return {1: SpatSnapshot(t, 1, (MovementState(11, green, 5.0, 20.0, 20.0),))}

    est = AccelerationEstimator()
    fs = frames(-3.0, n=10)
    assert len(assoc.associate(fs[0], spat(fs[0].stamp_s)).states) == 0
    for f in fs:
        states = assoc.associate(est.fill(f), spat(f.stamp_s)).states
        assert [s.vehicle_id for s in states] == [1]
    assert states[0].accel_mps2 == pytest.approx(-3.0, abs=0.01)
