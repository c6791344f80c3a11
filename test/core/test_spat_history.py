"""Frames get the SPaT stamped at or before them, whatever order the messages arrived in."""

from __future__ import annotations

from yieldpred_ros.core.spat_history import SpatHistory
from yieldpred_ros.core.types import MovementState, PhaseState, SpatSnapshot


def snap(t: float, iid: int = 1, phase: PhaseState = PhaseState.PROTECTED_MOVEMENT_ALLOWED) -> SpatSnapshot:
    return SpatSnapshot(t, iid, (MovementState(21, phase, 0.0),))


def test_newer_snapshots_do_not_leak_into_an_older_frame() -> None:
    h = SpatHistory()
    for t in (10.0, 10.1, 10.2, 10.3):  # a stall: four arrive before the frame of 10.1
        h.add(
            snap(
                t,
                phase=PhaseState.PROTECTED_CLEARANCE if t >= 10.2 else PhaseState.PROTECTED_MOVEMENT_ALLOWED,
            )
        )
    got = h.at(10.1)[1]
    assert got.stamp_s == 10.1 and got.movements[0].phase.is_green
    assert h.at(10.25)[1].stamp_s == 10.2


def test_out_of_order_arrival_and_several_intersections() -> None:
    h = SpatHistory()
    h.add(snap(10.2, 1))
    h.add(snap(10.0, 1))
    h.add(snap(10.1, 2))
    got = h.at(10.1)
    assert got[1].stamp_s == 10.0 and got[2].stamp_s == 10.1


def test_frame_older_than_everything_gets_the_earliest_and_old_snapshots_are_pruned() -> None:
    h = SpatHistory(horizon_s=1.0)
    for k in range(30):
        h.add(snap(10.0 + 0.1 * k))
    assert len(h) <= 11
    assert h.at(0.0)[1].stamp_s >= 11.8
    h.clear()
    assert len(h) == 0 and dict(h.at(12.0)) == {}


def test_covers_says_when_a_frame_need_not_wait_longer() -> None:
    h = SpatHistory()
    assert not h.covers(10.0)  # nothing heard yet: wait
    h.add(snap(10.0, 1))
    h.add(snap(9.9, 2))
    assert not h.covers(10.0)  # intersection 2's SPaT of 10.0 is still on its way
    h.add(snap(10.0, 2))
    assert h.covers(10.0) and not h.covers(10.1)


def test_covers_waits_for_every_expected_intersection() -> None:
    h = SpatHistory()
    h.add(snap(10.0, 1))
    assert h.covers(10.0) and not h.covers(10.0, expected=(1, 2))
    h.add(snap(10.0, 2))
    assert h.covers(10.0, expected=(1, 2))
