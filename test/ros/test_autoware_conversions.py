"""Autoware conversions: what a CAV reads from PredictedObjects, what a tracker's TrackedObjects
and traffic lights become, and the map's geo-reference through both message backends.

Serialised with rclpy (the nodes' classes from the package make setup builds) and read back with
a typestore built only from Autoware's reference definitions: the bytes are what Autoware reads.
"""

from __future__ import annotations

import math
import uuid

import numpy as np
import pytest
from autoware_reference import PKG, reference_typestore

from yieldpred_ros import conversions as conv
from yieldpred_ros.conversions import autoware as awc
from yieldpred_ros.core.geometry import Approach, GeoReference, IntersectionMap
from yieldpred_ros.core.types import (
    ApproachState,
    Intention,
    ObjectClass,
    PhaseState,
    PredictedTrajectory,
    TrackedObject,
    TrackedObjectFrame,
)
from yieldpred_ros.typestore import yieldpred_typestore

STAMP = 1_113_433_200.5


def _state(vehicle_id: int, x: float, length: float = 4.5) -> ApproachState:
    nan = math.nan
    return ApproachState(
        STAMP, vehicle_id, 1, 1, 1, 2, x, 1.8, -x - 2.25, 0.0, 12.0, -0.5, 0.0, length,
        -1, nan, nan, nan, 11, PhaseState.PROTECTED_CLEARANCE, 1.0, 2.0, 1.0, 2.0, 3.0, 15.6,
    )  # fmt: skip


def _mode(vehicle_id: int, mode: Intention, probability: float, x0: float, v: float) -> PredictedTrajectory:
    t = 0.1 * np.arange(1, 31, dtype=np.float64)
    return PredictedTrajectory(
        vehicle_id=vehicle_id,
        stamp_s=STAMP,
        mode=mode,
        probability=probability,
        driver_lambda=0.5,
        dt_s=0.1,
        t_s=t,
        x_m=x0 + v * t,
        y_m=np.full_like(t, 1.8),
        distance_to_stop_bar_m=-(x0 + v * t) - 2.25,
        speed_mps=np.full_like(t, v),
        accel_mps2=np.zeros_like(t),
        heading_rad=np.zeros_like(t),
    )


def _cav_reads(msg: object, name: str) -> object:
    """rclpy's bytes, deserialised by the Autoware-side typestore."""
    from rclpy.serialization import serialize_message

    return reference_typestore().deserialize_cdr(serialize_message(msg), PKG + name)


@pytest.fixture(scope="module")
def aw() -> conv.MessageTypes:
    return awc.rclpy_namespace()


def test_predicted_objects_carry_both_modes_as_paths(aw: conv.MessageTypes) -> None:
    states = [_state(7, -30.0), _state(8, -45.0, length=12.0), _state(9, -60.0)]
    preds = [
        _mode(7, Intention.STOP, 0.25, -30.0, 6.0),
        _mode(7, Intention.PASS, 0.75, -30.0, 12.0),
        _mode(8, Intention.STOP, 1.0, -45.0, 4.0),
    ]  # vehicle 9 has no prediction this cycle
    msg = _cav_reads(
        awc.predicted_objects_to_msg(STAMP, states, preds, aw, "map", namespace="/rsu1"), "PredictedObjects"
    )
    assert msg.header.frame_id == "map"  # type: ignore[attr-defined]
    assert conv.time_from_msg(msg.header.stamp) == pytest.approx(STAMP, abs=1e-6)  # type: ignore[attr-defined]
    objs = msg.objects  # type: ignore[attr-defined]
    assert len(objs) == 2
    car, truck = objs
    assert bytes(car.object_id.uuid) == uuid.uuid5(awc.UUID_NAMESPACE, "rsu1/7").bytes
    assert [c.label for c in car.classification] == [awc.LABEL_CAR]
    assert [c.label for c in truck.classification] == [awc.LABEL_TRUCK]
    assert truck.shape.dimensions.x == 12.0
    paths = car.kinematics.predicted_paths
    assert [round(float(p.confidence), 6) for p in paths] == [0.75, 0.25]  # most likely first
    assert sum(float(p.confidence) for p in paths) == pytest.approx(1.0, abs=1e-6)
    for p, v in zip(paths, (12.0, 6.0), strict=True):
        assert (p.time_step.sec, p.time_step.nanosec) == (0, 100_000_000)
        assert len(p.path) == 31  # the current pose, then 3 s every 0.1 s
        xs = [q.position.x for q in p.path]
        assert xs[0] == -30.0
        assert xs[10] == pytest.approx(-30.0 + v * 1.0)
        assert xs[30] == pytest.approx(-30.0 + v * 3.0)
    kin = car.kinematics
    assert kin.initial_pose_with_covariance.pose.position.x == -30.0
    assert kin.initial_twist_with_covariance.twist.linear.x == 12.0
    assert kin.initial_acceleration_with_covariance.accel.linear.x == -0.5
    cov = np.asarray(kin.initial_pose_with_covariance.covariance).reshape(6, 6)
    assert cov[0, 0] == cov[1, 1] == pytest.approx(0.25) and cov[0, 1] == 0.0
    q = kin.initial_pose_with_covariance.pose.orientation
    assert (q.z, q.w) == (0.0, 1.0)  # heading east


def test_uuid_is_stable_per_vehicle_and_differs_between_roadside_units() -> None:
    assert awc.vehicle_uuid(7, "/rsu1") == awc.vehicle_uuid(7, "rsu1")
    assert awc.vehicle_uuid(7, "/rsu1") != awc.vehicle_uuid(7, "/rsu2")
    assert awc.vehicle_uuid(7, "/rsu1") != awc.vehicle_uuid(8, "/rsu1")


def _frame() -> TrackedObjectFrame:
    return TrackedObjectFrame(
        STAMP,
        (
            TrackedObject(0x01020304, -20.0, 1.8, 0.3, 11.0, -1.5, 4.6, 1.9, ObjectClass.CAR),
            TrackedObject(5, -40.0, -1.8, math.pi / 2, 8.0, math.nan, 11.0, 2.5, ObjectClass.TRUCK),
        ),
    )


@pytest.mark.parametrize("backend", ["rclpy", "rosbags"])
def test_tracked_objects_read_back(aw: conv.MessageTypes, backend: str) -> None:
    if backend == "rclpy":
        from rclpy.serialization import deserialize_message, serialize_message

        msg = aw.TrackedObjects
        back = deserialize_message(serialize_message(awc.tracked_objects_to_msg(_frame(), aw, "rsu")), msg)
    else:
        store = yieldpred_typestore()
        types = awc.typestore_namespace(store)
        raw = store.serialize_cdr(awc.tracked_objects_to_msg(_frame(), types, "rsu"), PKG + "TrackedObjects")
        back = reference_typestore().deserialize_cdr(raw, PKG + "TrackedObjects")
    frame, frame_id = awc.tracked_frame_from_autoware(back)
    assert frame_id == "rsu"
    assert frame.stamp_s == pytest.approx(STAMP, abs=1e-6)
    a, b = frame.objects
    assert a.object_id == 0x01020304  # the UUID's first four bytes
    assert (a.x_m, a.y_m, a.speed_mps, a.accel_mps2) == (-20.0, 1.8, 11.0, -1.5)
    assert a.heading_rad == pytest.approx(0.3)
    assert (a.length_m, a.width_m, a.object_class) == (4.6, 1.9, ObjectClass.CAR)
    assert b.heading_rad == pytest.approx(math.pi / 2)
    assert math.isnan(b.accel_mps2), "an unset acceleration (0 with 0 covariance) is unknown"
    assert b.object_class == ObjectClass.TRUCK


def test_orientation_availability_is_respected(aw: conv.MessageTypes) -> None:
    msg = awc.tracked_objects_to_msg(_frame(), aw)
    sign_unknown, unavailable = msg.objects
    sign_unknown.kinematics.orientation_availability = awc.ORIENTATION_SIGN_UNKNOWN
    sign_unknown.kinematics.twist_with_covariance.twist.linear.x = -11.0  # moving backwards along it
    unavailable.kinematics.orientation_availability = awc.ORIENTATION_UNAVAILABLE
    a, b = awc.tracked_frame_from_autoware(msg)[0].objects
    assert a.heading_rad == pytest.approx(0.3 - math.pi)
    assert a.speed_mps == 11.0
    assert math.isnan(b.heading_rad)


TL_MAP = IntersectionMap(
    (
        Approach(1, 1, 1, ((0.0, 5.4), (0.0, -5.4)), 15.6, traffic_light_group_id=5001),
        Approach(1, 3, 1, ((20.0, -5.4), (20.0, 5.4)), 15.6, traffic_light_group_id=5001),
        Approach(1, 2, 1, ((5.4, -20.0), (-5.4, -20.0)), 15.6, traffic_light_group_id=5002),
    )
)


def test_traffic_lights_become_spat_with_elapsed_time_from_the_change(aw: conv.MessageTypes) -> None:
    spat = awc.TrafficLightSpat(TL_MAP)
    G, Y, R = (
        PhaseState.PROTECTED_MOVEMENT_ALLOWED,
        PhaseState.PROTECTED_CLEARANCE,
        PhaseState.STOP_AND_REMAIN,
    )
    seq = [(100.0, G, R), (100.1, G, R), (100.2, Y, R), (100.3, Y, R), (101.0, Y, G)]
    out = [spat.convert(awc.traffic_lights_to_msg(t, {5001: a, 5002: b, 777: G}, aw)) for t, a, b in seq]
    assert all(len(snaps) == 1 and snaps[0].intersection_id == 1 for snaps in out)
    by_group = [{m.signal_group: m for m in snaps[0].movements} for snaps in out]
    assert set(by_group[0]) == {11, 31, 21}
    assert math.isnan(by_group[1][11].time_since_phase_start_s), "the green's start was not seen"
    assert by_group[2][11].phase == Y and by_group[2][11].time_since_phase_start_s == 0.0
    assert by_group[4][31].time_since_phase_start_s == pytest.approx(0.8)
    assert by_group[4][21].phase == G and by_group[4][21].time_since_phase_start_s == 0.0
    assert math.isnan(by_group[3][21].time_since_phase_start_s)
    assert spat.unknown_groups == {777}


def test_traffic_light_predictions_give_the_time_to_change(aw: conv.MessageTypes) -> None:
    msg = awc.traffic_lights_to_msg(50.0, {5001: PhaseState.PROTECTED_CLEARANCE}, aw)
    amber = aw.TrafficLightElement(color=awc.AMBER, shape=awc.CIRCLE, status=awc.SOLID_ON, confidence=1.0)
    red = aw.TrafficLightElement(color=awc.RED, shape=awc.CIRCLE, status=awc.SOLID_ON, confidence=1.0)
    msg.traffic_light_groups[0].predictions = [
        aw.PredictedTrafficLightState(
            predicted_stamp=conv.time_to_msg(t, aw),
            simultaneous_elements=[e],
            reliability=1.0,
            information_source="V2I",
        )
        for t, e in ((51.0, amber), (52.5, red))
    ]
    (snap,) = awc.TrafficLightSpat(TL_MAP).convert(_cav_reads(msg, "TrafficLightGroupArray"))
    assert {m.signal_group: m.likely_time_to_end_s for m in snap.movements} == {11: 2.5, 31: 2.5}


@pytest.mark.parametrize(
    ("lamps", "phase"),
    [
        ([(awc.GREEN, awc.CIRCLE, awc.SOLID_ON)], PhaseState.PROTECTED_MOVEMENT_ALLOWED),
        ([(awc.AMBER, awc.CIRCLE, awc.SOLID_ON)], PhaseState.PROTECTED_CLEARANCE),
        (
            [(awc.RED, awc.CIRCLE, awc.SOLID_ON), (awc.GREEN, awc.LEFT_ARROW, awc.SOLID_ON)],
            PhaseState.STOP_AND_REMAIN,
        ),
        ([(awc.RED, awc.CIRCLE, awc.FLASHING)], PhaseState.STOP_THEN_PROCEED),
        ([(awc.AMBER, awc.CIRCLE, awc.FLASHING)], PhaseState.CAUTION_CONFLICTING_TRAFFIC),
        ([(awc.GREEN, awc.CIRCLE, awc.SOLID_OFF)], PhaseState.UNAVAILABLE),
        ([], PhaseState.UNAVAILABLE),
        ([(awc.GREEN, awc.UP_ARROW, awc.SOLID_ON)], PhaseState.PROTECTED_MOVEMENT_ALLOWED),
    ],
)
def test_phase_of_lamps(aw: conv.MessageTypes, lamps: list[tuple[int, int, int]], phase: PhaseState) -> None:
    elements = [aw.TrafficLightElement(color=c, shape=s, status=st, confidence=1.0) for c, s, st in lamps]
    assert awc.phase_of(elements) == phase


@pytest.mark.parametrize("backend", ["rclpy", "rosbags"])
def test_map_geo_reference_and_light_groups_round_trip(backend: str) -> None:
    imap = IntersectionMap(TL_MAP.approaches, "rsu_map", GeoReference(34.1393, -118.3614, 180.5, 0.2))
    bare = IntersectionMap(TL_MAP.approaches)
    if backend == "rclpy":
        from rclpy.serialization import deserialize_message, serialize_message

        types = conv.rclpy_namespace()

        def through(m: object) -> object:
            return deserialize_message(serialize_message(m), type(m))
    else:
        store = yieldpred_typestore()
        types = conv.typestore_namespace(store)

        def through(m: object) -> object:
            name = "yieldpred_msgs/msg/IntersectionMap"
            return store.deserialize_cdr(store.serialize_cdr(m, name), name)

    back = conv.map_from_msg(through(conv.map_to_msg(imap, types)))
    assert back.geo_reference == imap.geo_reference
    assert back.frame_id == "rsu_map"
    assert back.traffic_light_groups() == {5001: ((1, 11), (1, 31)), 5002: ((1, 21),)}
    msg = through(conv.map_to_msg(bare, types))
    assert not msg.geo_reference.valid  # type: ignore[attr-defined]
    assert conv.map_from_msg(msg).geo_reference is None


def test_bulk_cdr_equals_rclpy_serialisation(aw: conv.MessageTypes) -> None:
    """Same content as rclpy's bytes (rclpy leaves padding bytes uninitialised, so the check
    re-serialises both through the reference typestore, which zeroes padding as we do)."""
    from rclpy.serialization import serialize_message

    ref = reference_typestore()
    name = PKG + "PredictedObjects"

    def canonical(data: bytes) -> bytes:
        return bytes(ref.serialize_cdr(ref.deserialize_cdr(data, name), name))

    states = [_state(7, -30.0), _state(8, -45.0, length=12.0), _state(9, -60.0)]
    preds = [
        _mode(7, Intention.STOP, 0.25, -30.0, 6.0),
        _mode(7, Intention.PASS, 0.75, -30.0, 12.0),
        _mode(8, Intention.STOP, 1.0, -45.0, 4.0),
    ]
    preds[2].heading_rad[:] = 0.7  # a turned vehicle: non-trivial quaternions
    for stamp, frame in ((STAMP, "map"), (12.3, "rsu_frame_x"), (STAMP, "")):
        ours = awc.predicted_objects_to_cdr(stamp, states, preds, frame, "/rsu1")
        expected = serialize_message(awc.predicted_objects_to_msg(stamp, states, preds, aw, frame, "/rsu1"))
        assert len(ours) == len(expected)
        assert canonical(ours) == ours
        assert canonical(expected) == ours
    empty = serialize_message(awc.predicted_objects_to_msg(STAMP, states, [], aw))
    assert awc.predicted_objects_to_cdr(STAMP, states, []) == canonical(empty)


def test_bulk_tracked_objects_reader_equals_the_message_path(aw: conv.MessageTypes) -> None:
    from rclpy.serialization import deserialize_message, serialize_message

    msg = awc.tracked_objects_to_msg(_frame(), aw, "rsu_lidar")
    a, b = msg.objects
    a.classification = [
        aw.ObjectClassification(label=awc.LABEL_CAR, probability=0.3),
        aw.ObjectClassification(label=awc.LABEL_BUS, probability=0.7),
    ]
    b.classification = []
    b.shape.type = awc.SHAPE_POLYGON
    b.shape.dimensions = aw.Vector3(x=0.0, y=0.0, z=2.0)
    b.shape.footprint.points = [
        aw.Point32(x=x, y=y, z=0.0) for x, y in ((-5.0, -1.0), (6.0, -1.0), (6.0, 1.5), (-5.0, 1.5))
    ]
    b.kinematics.orientation_availability = awc.ORIENTATION_SIGN_UNKNOWN
    b.kinematics.twist_with_covariance.twist.linear.x = -8.0
    data = serialize_message(msg)
    expected = awc.tracked_frame_from_autoware(deserialize_message(data, aw.TrackedObjects))
    got = awc.tracked_frame_from_autoware_cdr(data)
    assert got[1] == expected[1] == "rsu_lidar"
    assert got[0].stamp_s == expected[0].stamp_s
    for g, e in zip(got[0].objects, expected[0].objects, strict=True):
        for field in (
            "object_id",
            "x_m",
            "y_m",
            "heading_rad",
            "speed_mps",
            "accel_mps2",
            "length_m",
            "width_m",
        ):
            gv, ev = getattr(g, field), getattr(e, field)
            assert gv == pytest.approx(ev, nan_ok=True), field
        assert g.object_class == e.object_class
    assert [o.object_class for o in got[0].objects] == [ObjectClass.TRUCK, ObjectClass.UNKNOWN]
    assert (got[0].objects[1].length_m, got[0].objects[1].width_m) == (11.0, 2.5)
    assert awc.tracked_frame_from_autoware_cdr(serialize_message(aw.TrackedObjects()))[0].objects == ()
    for cut in (10, 40, len(data) - 3):
        with pytest.raises(ValueError, match="TrackedObjects CDR"):
            awc.tracked_frame_from_autoware_cdr(data[:cut])


def test_initial_pose_covariance_comes_from_the_uncertainty_model(aw: conv.MessageTypes) -> None:
    """The x/y block of initial_pose_with_covariance is the most likely mode's h = 0 covariance
    (the rest stays nominal); both writers agree, and Autoware's definitions read it."""
    import dataclasses

    from rclpy.serialization import serialize_message

    c0 = np.array([[0.09, 0.02], [0.02, 0.04]])
    states = [_state(7, -30.0), _state(9, -60.0)]
    preds = [
        dataclasses.replace(_mode(7, Intention.PASS, 0.75, -30.0, 12.0), initial_position_cov=c0),
        dataclasses.replace(_mode(7, Intention.STOP, 0.25, -30.0, 6.0), initial_position_cov=c0 * 9),
        _mode(9, Intention.STOP, 1.0, -60.0, 4.0),  # no model: the nominal diagonal
    ]
    ours = awc.predicted_objects_to_cdr(STAMP, states, preds, "map")
    msg = awc.predicted_objects_to_msg(STAMP, states, preds, aw, "map")
    read = reference_typestore().deserialize_cdr(ours, PKG + "PredictedObjects")
    ref = reference_typestore().deserialize_cdr(serialize_message(msg), PKG + "PredictedObjects")
    for objects in (read.objects, ref.objects):
        cov = np.asarray(objects[0].kinematics.initial_pose_with_covariance.covariance).reshape(6, 6)
        np.testing.assert_array_equal(cov[:2, :2], c0)
        assert cov[5, 5] == awc.KinematicsSigma().yaw_rad ** 2
        nominal = np.asarray(objects[1].kinematics.initial_pose_with_covariance.covariance).reshape(6, 6)
        assert nominal[0, 0] == nominal[1, 1] == awc.KinematicsSigma().position_m ** 2 and nominal[0, 1] == 0
