"""ApproachAssociator: road-frame fields, candidate choice, leaders, signal timing, odd objects."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from yieldpred_ros.core.association import (
    ApproachAssociator,
    Association,
    AssociationConfig,
    associate,
    reason_category,
    time_to_intersection,
)
from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.geometry import Approach, IntersectionMap
from yieldpred_ros.core.types import (
    ApproachState,
    Direction,
    Movement,
    MovementState,
    PhaseState,
    SpatSnapshot,
    TrackedObject,
    TrackedObjectFrame,
)

L = 4.0  # vehicle length [m]


def eb(intersection_id: int, bar_x: float, movement: int = Movement.THROUGH) -> Approach:
    """Eastbound approach with its stop bar at x = bar_x, 3 lanes of 3.6 m centred on y = 0."""
    return Approach(intersection_id, Direction.EB, movement, ((bar_x, 5.4), (bar_x, -5.4)), 15.6)


def car(oid: int, front_x: float, y: float = 0.0, speed: float = 10.0, heading: float = 0.0,
        **kw: float) -> TrackedObject:
    """A car heading ``heading`` whose front bumper is at (front_x, y) when heading east."""
    return TrackedObject(oid, front_x - L / 2 * math.cos(heading), y - L / 2 * math.sin(heading),
                         heading, speed, kw.pop("accel", 0.0), kw.pop("length", L), 1.8, **kw)  # type: ignore[arg-type]


def spat(
    stamp: float, phase: PhaseState, since: float, to_end: float, iid: int = 1
) -> dict[int, SpatSnapshot]:
    return {iid: SpatSnapshot(stamp, iid, (MovementState(11, phase, since, to_end, to_end),))}


ONE = IntersectionMap((eb(1, 0.0),))
GREEN = spat(5.0, PhaseState.PROTECTED_MOVEMENT_ALLOWED, 10.0, 20.0)


def states_by_id(assoc: Association) -> dict[int, ApproachState]:
    return {s.vehicle_id: s for s in assoc.states}


def test_assoc_road_frame_fields_from_front_bumper() -> None:
    a = ApproachAssociator(ONE).associate(
        TrackedObjectFrame(5.0, (car(1, -30.0, y=3.6, speed=15.0, heading=0.1, accel=-1.5),)), GREEN
    )
    (s,) = a.states
    fx = -30.0 - L / 2 * math.cos(0.1) + L / 2 * math.cos(0.1)
    assert s.distance_to_stop_bar_m == pytest.approx(-fx)
    assert s.lane == 1  # y = 3.6 is the leftmost of three lanes for an eastbound driver
    assert s.lateral_offset_m == pytest.approx(3.6)
    assert s.heading_rel_rad == pytest.approx(0.1)
    assert s.speed_mps == 15.0
    assert s.accel_mps2 == -1.5
    assert s.speed_limit_mps == 15.6
    assert (s.intersection_id, s.direction, s.movement, s.signal_group) == (1, 1, 1, 11)
    assert s.time_to_intersection_s == pytest.approx(30.0 / 15.0)
    assert a.unassociated_ids == () and a.stale_spat == ()


def test_assoc_lane_hint_wins_over_geometry() -> None:
    frame = TrackedObjectFrame(5.0, (car(1, -30.0, y=3.6, lane_hint=2),))
    a = ApproachAssociator(ONE).associate(frame, GREEN)
    assert a.states[0].lane == 2


def test_assoc_tti_floor_cap_and_zero_past_bar() -> None:
    d = np.array([30.0, 5.0, 100.0, -3.0, 0.0])
    v = np.array([15.0, 0.2, 1.0, 10.0, 0.0])
    np.testing.assert_allclose(time_to_intersection(d, v, 0.5, 15.0), [2.0, 10.0, 15.0, 0.0, 0.0])
    a = ApproachAssociator(ONE).associate(
        TrackedObjectFrame(5.0, (car(1, -5.0, speed=0.2), car(2, -100.0, y=-3.6, speed=1.0),
                                 car(3, 4.0, speed=8.0))), GREEN
    )
    got = {s.vehicle_id: s.time_to_intersection_s for s in a.states}
    assert got == {1: pytest.approx(10.0), 2: 15.0, 3: 0.0}


def test_assoc_leader_gap_relative_speed_and_sort_order() -> None:
    frame = TrackedObjectFrame(5.0, (
        car(3, -50.0, speed=14.0),
        car(1, -30.0, speed=18.0),
        car(2, 2.0, speed=20.0),           # just past the bar: still the leader of car 1
        car(4, -49.0, y=3.6, speed=10.0),  # other lane: nobody's leader
        car(5, -140.0, speed=12.0),        # 86 m behind car 3: within 120 m
    ))
    a = ApproachAssociator(ONE).associate(frame, GREEN)
    assert [s.vehicle_id for s in a.states] == [4, 2, 1, 3, 5]  # lane 1, then lane 2 front to back
    by = states_by_id(a)
    assert by[1].leader_id == 2 and by[1].gap_m == pytest.approx((2.0 - L) - (-30.0))
    assert by[3].leader_id == 1
    assert by[3].gap_m == pytest.approx((-30.0 - L) - (-50.0))
    assert by[3].leader_speed_mps == 18.0 and by[3].relative_speed_mps == pytest.approx(4.0)
    assert by[5].leader_id == 3 and by[5].gap_m == pytest.approx(86.0)
    for vid in (2, 4):
        assert by[vid].leader_id == -1 and not by[vid].has_leader
        assert math.isnan(by[vid].gap_m) and math.isnan(by[vid].relative_speed_mps)


def test_assoc_turning_vehicle_past_the_bar_is_no_leader() -> None:
    """A left-turner waiting in the junction (past the bar, 0.17 rad off the approach) is not
    the leader of the through car behind it; the car ahead of the turner is. Upstream of the
    bar, or past it heading straight, a vehicle leads as before."""
    frame = TrackedObjectFrame(5.0, (
        car(1, 30.0, speed=12.0),                      # well through the junction, straight
        car(2, 5.0, y=0.5, speed=0.0, heading=0.17),   # waiting to turn left
        car(3, -20.0, speed=14.0),                     # through car approaching
        car(4, -40.0, speed=14.0),
    ))  # fmt: skip
    by = states_by_id(ApproachAssociator(ONE).associate(frame, GREEN))
    assert by[3].leader_id == 1 and by[3].gap_m == pytest.approx((30.0 - L) - (-20.0))
    assert by[4].leader_id == 3
    assert by[2].leader_id == 1  # the turner itself still sees the car ahead
    loose = AssociationConfig(turning_heading_rad=0.3)
    assert states_by_id(ApproachAssociator(ONE, loose).associate(frame, GREEN))[3].leader_id == 2


def test_assoc_leader_beyond_max_gap_is_ignored() -> None:
    frame = TrackedObjectFrame(5.0, (car(1, -5.0), car(2, -140.0)))
    a = ApproachAssociator(ONE, AssociationConfig(max_leader_gap_m=100.0)).associate(frame, GREEN)
    assert states_by_id(a)[2].leader_id == -1


def test_assoc_a_vehicle_beside_is_no_leader_but_a_small_overlap_is() -> None:
    """Overlapping by more than ``beside_overlap_m`` (1 m) the one ahead drives beside the
    follower (two lanes taken as one): the leader is the nearest one ahead that does not
    overlap, or none; a box overlap within 1 m (tracker error) keeps its negative gap."""
    def leaders(*cars: TrackedObject) -> dict[int, ApproachState]:
        return states_by_id(ApproachAssociator(ONE).associate(TrackedObjectFrame(5.0, cars), GREEN))

    by = leaders(car(1, -20.0), car(2, -21.0))
    assert by[2].leader_id == -1 and math.isnan(by[2].gap_m)
    by = leaders(car(3, -5.0), car(1, -20.0), car(2, -21.0))
    assert (by[1].leader_id, by[2].leader_id) == (3, 3)
    assert by[2].gap_m == pytest.approx(-5.0 - L - -21.0)
    by = leaders(car(1, -20.0), car(2, -23.5))
    assert by[2].leader_id == 1 and by[2].gap_m == pytest.approx((-20.0 - L) - -23.5)


def test_assoc_yellow_timing_is_aged_to_the_frame_stamp() -> None:
    snap = spat(9.8, PhaseState.PROTECTED_CLEARANCE, 1.0, 2.5)  # 0.2 s old
    a = ApproachAssociator(ONE).associate(TrackedObjectFrame(10.0, (car(1, -30.0),)), snap)
    (s,) = a.states
    assert s.phase == PhaseState.PROTECTED_CLEARANCE and s.in_yellow
    assert s.phase_elapsed_s == pytest.approx(1.2) and s.yellow_elapsed_s == pytest.approx(1.2)
    assert s.phase_remaining_s == pytest.approx(2.3) and s.yellow_remaining_s == pytest.approx(2.3)


def test_assoc_green_has_no_yellow_fields_and_unknown_end_is_nan() -> None:
    snap = spat(10.0, PhaseState.PROTECTED_MOVEMENT_ALLOWED, 4.0, math.nan)
    (s,) = ApproachAssociator(ONE).associate(TrackedObjectFrame(10.0, (car(1, -30.0),)), snap).states
    assert s.phase_elapsed_s == 4.0 and math.isnan(s.phase_remaining_s)
    assert math.isnan(s.yellow_elapsed_s) and math.isnan(s.yellow_remaining_s)


@pytest.mark.parametrize("snapshots", [{}, spat(8.5, PhaseState.PROTECTED_CLEARANCE, 1.0, 2.5)],
                         ids=["missing", "1.5 s old"])
def test_assoc_missing_or_stale_spat_is_unavailable(snapshots: dict[int, SpatSnapshot]) -> None:
    a = ApproachAssociator(ONE).associate(TrackedObjectFrame(10.0, (car(1, -30.0),)), snapshots)
    (s,) = a.states
    assert a.stale_spat == (1,)
    assert s.phase == PhaseState.UNAVAILABLE
    assert all(math.isnan(v) for v in (s.phase_elapsed_s, s.phase_remaining_s, s.yellow_elapsed_s))


def test_assoc_unassociated_objects_carry_reasons_and_never_raise() -> None:
    frame = TrackedObjectFrame(5.0, (
        car(1, -80.0, speed=10.0, heading=math.pi),  # westbound on an eastbound approach
        car(2, -500.0),                              # off the map
        car(3, math.nan),                            # NaN position
        car(4, -20.0, speed=-3.0),                   # reversing / broken tracker
        car(5, -20.0, length=0.0),                   # zero length
        TrackedObject(6, -20.0, 0.0, math.inf, 10.0, 0.0, L, 1.8),
        car(7, -20.0, accel=math.nan),
        car(8, -10.0),
    ))
    a = ApproachAssociator(ONE).associate(frame, GREEN)
    assert [s.vehicle_id for s in a.states] == [8]
    assert set(a.unassociated_ids) == {1, 2, 3, 4, 5, 6, 7} == set(a.reasons)
    assert a.reasons[1] == "heading off the approach (180 deg off I1-D1-M1, tolerance 60 deg, speed 10.0 m/s)"
    assert reason_category(a.reasons[2]) == "off the map"
    assert "no approach within 150 m" in a.reasons[2]
    assert reason_category(a.reasons[3]) == "non-finite position"
    assert a.reasons[4] == "negative speed (-3)"
    assert reason_category(a.reasons[5]) == "non-positive length"
    assert reason_category(a.reasons[6]) == "non-finite heading"
    assert reason_category(a.reasons[7]) == "non-finite acceleration"


def test_assoc_slow_vehicle_is_not_rejected_on_heading_and_small_negative_speed_clamps() -> None:
    frame = TrackedObjectFrame(5.0, (car(1, -10.0, speed=0.3, heading=math.pi / 2),
                                     car(2, -20.0, speed=-0.2)))
    by = states_by_id(ApproachAssociator(ONE).associate(frame, GREEN))
    assert set(by) == {1, 2}
    assert by[1].heading_rel_rad == pytest.approx(math.pi / 2)
    # its heading is noise: the bumper is half a length ahead of the centre along the road
    assert by[1].distance_to_stop_bar_m == pytest.approx(10.0 - L / 2)
    assert by[1].lateral_offset_m == pytest.approx(-L / 2)  # the centre's, not swung by the heading
    assert by[2].speed_mps == 0.0


def test_assoc_duplicate_ids_use_the_first_copy() -> None:
    a = ApproachAssociator(ONE).associate(TrackedObjectFrame(5.0, (car(1, -10.0), car(1, -60.0))), GREEN)
    assert [s.distance_to_stop_bar_m for s in a.states] == [pytest.approx(10.0)]
    assert a.duplicate_ids == (1,)


def test_assoc_successive_intersections_next_bar_ahead_wins() -> None:
    arterial = IntersectionMap((eb(1, 0.0), eb(2, 100.0)))
    frame = TrackedObjectFrame(5.0, (car(1, 10.0), car(2, -5.0)))
    by = states_by_id(ApproachAssociator(arterial).associate(frame, {}))
    assert by[1].intersection_id == 2 and by[1].distance_to_stop_bar_m == pytest.approx(90.0)
    assert by[2].intersection_id == 1 and by[2].distance_to_stop_bar_m == pytest.approx(5.0)


def test_assoc_past_every_bar_keeps_the_most_recently_passed() -> None:
    close = IntersectionMap((eb(1, 0.0), eb(2, 20.0)))
    (s,) = ApproachAssociator(close).associate(TrackedObjectFrame(5.0, (car(1, 25.0),)), {}).states
    assert s.intersection_id == 2 and s.distance_to_stop_bar_m == pytest.approx(-5.0)


def test_assoc_through_is_preferred_over_other_movements() -> None:
    two = IntersectionMap((eb(1, 0.0, Movement.LEFT), eb(1, 0.0)))
    (s,) = ApproachAssociator(two).associate(TrackedObjectFrame(5.0, (car(1, -30.0),)), {}).states
    assert s.movement == Movement.THROUGH


def test_assoc_lateral_margin_bounds_the_approach() -> None:
    frame = TrackedObjectFrame(5.0, (car(1, -30.0, y=6.2), car(2, -30.0, y=6.6)))
    a = ApproachAssociator(ONE, AssociationConfig(lateral_margin_m=1.0)).associate(frame, GREEN)
    assert [s.vehicle_id for s in a.states] == [1] and a.unassociated_ids == (2,)


def test_assoc_columns_match_states() -> None:
    frame = TrackedObjectFrame(5.0, (car(1, -30.0), car(2, -50.0, y=3.6), car(3, -500.0)))
    assoc = ApproachAssociator(ONE)
    cols = assoc.associate_columns(frame, GREEN)
    assert len(cols) == 2
    got = [dataclasses.astuple(s) for s in cols.states()]
    want = [dataclasses.astuple(s) for s in assoc.associate(frame, GREEN).states]
    assert len(got) == len(want) == 2
    for g, w in zip(got, want, strict=True):
        assert [str(v) for v in g] == [str(v) for v in w]  # str: NaN equals NaN


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("heading_tolerance_rad", 0.0, "heading_tolerance_rad"),
        ("tti_speed_floor_mps", 0.0, "tti_speed_floor_mps"),
        ("tti_cap_s", math.nan, "tti_cap_s"),
        ("max_leader_gap_m", -1.0, "max_leader_gap_m"),
        ("spat_staleness_s", -0.1, "spat_staleness_s"),
        ("lateral_margin_m", -1.0, "lateral_margin_m"),
    ],
)
def test_assoc_config_rejects_out_of_range(field: str, value: float, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        AssociationConfig(**{field: value})


def test_assoc_200_vehicles_16_approaches() -> None:
    # how fast is measured by `make bench` (tools/bench_nodes.py), not here: a timed assertion
    # failed a loaded CI run (5.1 ms against 5 ms)
    approaches = []
    for i in range(4):
        cx = 200.0 * i
        approaches += [
            Approach(i + 1, Direction.EB, 1, ((cx - 12, 11.0), (cx - 12, 0.2)), 15.6),
            Approach(i + 1, Direction.WB, 1, ((cx + 12, -11.0), (cx + 12, -0.2)), 15.6),
            Approach(i + 1, Direction.NB, 1, ((cx + 0.2, -12), (cx + 11, -12)), 11.0),
            Approach(i + 1, Direction.SB, 1, ((cx - 0.2, 12), (cx - 11, 12)), 11.0),
        ]
    big = IntersectionMap(tuple(approaches))
    rng = np.random.default_rng(1)
    ys = rng.uniform(-10, 10, 200)
    objs = tuple(  # eastbound north of y = 0, westbound south of it, as the map lays them out
        TrackedObject(k, float(rng.uniform(-150, 750)), float(ys[k]), 0.0 if ys[k] > 0 else math.pi,
                      float(rng.uniform(0, 16)), 0.0, 4.5, 1.8)
        for k in range(200)
    )
    frame = TrackedObjectFrame(10.0, objs)
    snaps = {i + 1: SpatSnapshot(10.0, i + 1, tuple(
        MovementState(10 * d + 1, PhaseState.PROTECTED_CLEARANCE, 1.0, 2.5, 2.5) for d in range(1, 5)))
        for i in range(4)}
    associator = ApproachAssociator(big)
    result = associator.associate(frame, snaps)
    assert len(result.states) > 150
    assert len(result.states) + len(result.unassociated_ids) == 200


def test_assoc_one_shot_function_matches_the_associator() -> None:
    frame = TrackedObjectFrame(5.0, (car(1, -30.0), car(2, -500.0)))
    got = associate(frame, GREEN, ONE)
    assert [s.vehicle_id for s in got.states] == [1] and got.unassociated_ids == (2,)
    assert got.states[0].distance_to_stop_bar_m == pytest.approx(30.0)
