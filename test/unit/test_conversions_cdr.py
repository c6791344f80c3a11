"""The bulk CDR paths of the 10 Hz topics give exactly what the per-message paths give.

The nodes publish ``approach_states_to_cdr`` / ``intentions_to_cdr`` bytes and read raw
``tracked_frame_from_cdr`` / ``approach_states_columns_from_cdr``; every other reader (the
trajectory node, recorders, CAVs) deserialises those bytes normally. So: the bytes must equal
rosbags' serialisation of the message the ``*_to_msg`` function builds, and decoding must give
the numbers ``*_from_msg`` gives -- on a frame with every kind of vehicle (yellow, green, red,
past the bar, off the map, malformed, odd object classes) and header lengths that shift the
alignment of every element.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from yieldpred_ros import cdr
from yieldpred_ros import conversions as conv
from yieldpred_ros.core.association import ApproachAssociator
from yieldpred_ros.core.geometry import Approach, IntersectionMap
from yieldpred_ros.core.intention import load_model
from yieldpred_ros.core.types import (
    MovementState,
    PhaseState,
    SpatSnapshot,
    TrackedObject,
    TrackedObjectFrame,
)
from yieldpred_ros.typestore import yieldpred_typestore

MODEL = Path(__file__).resolve().parents[2] / "config" / "models" / "intention.json"
STAMP = 1118846980.3
STORE = yieldpred_typestore()
TYPES = conv.typestore_namespace(STORE)
FRAME_IDS = ["", "m", "map", "abc", "abcdefg"]  # shift every later field through 0..7 mod 8


def _map() -> IntersectionMap:
    return IntersectionMap(
        (
            Approach(1, 1, 1, ((0.0, 5.4), (0.0, -5.4)), 15.6, lane_count=3, upstream_length_m=200.0),
            Approach(1, 3, 1, ((30.0, -5.4), (30.0, 5.4)), 15.6, lane_count=3, upstream_length_m=200.0),
        )
    )


def _spat(stamp: float, phase: PhaseState) -> SpatSnapshot:
    return SpatSnapshot(
        stamp,
        1,
        (MovementState(11, phase, 1.0, 2.5, 2.5), MovementState(31, PhaseState.STOP_AND_REMAIN, 4.0)),
    )


def _frame(n: int) -> TrackedObjectFrame:
    rng = np.random.default_rng(n)
    objs = []
    for k in range(n):
        lane = k % 3
        objs.append(
            TrackedObject(
                k + 1,
                float(-150.0 + 160.0 * rng.random()),  # some past the bar
                3.6 - 3.6 * lane,
                float(rng.normal(0.0, 0.05)),
                float(rng.uniform(0.0, 15.0)),
                float(rng.normal(0.0, 1.0)),
                float(rng.uniform(3.5, 12.0)),  # not exact in float32
                1.8,
                int(k % 5),  # 4 is no ObjectClass
                int(k % 4),
            )
        )
    if n > 6:
        objs[1] = TrackedObject(900, math.nan, 0.0, 0.0, 5.0, 0.0, 4.5, 1.8)
        objs[2] = TrackedObject(901, 60.0, 3.6, math.pi, 8.0, 0.0, 4.5, 1.8)  # westbound
        objs[3] = TrackedObject(902, -20.0, 50.0, 0.0, 8.0, 0.0, 4.5, 1.8)  # off the map
        objs[4] = TrackedObject(2**32 - 1, -30.0, 0.0, 0.0, 8.0, 0.0, 4.5, 1.8)
    return TrackedObjectFrame(STAMP, tuple(objs))


def _same(a: object, b: object) -> bool:
    return repr(a) == repr(b)  # float repr is exact, and nan == nan


@pytest.mark.parametrize("frame_id", FRAME_IDS)
@pytest.mark.parametrize("n", [0, 1, 2, 3, 40])
def test_tracked_frame_from_cdr(n: int, frame_id: str) -> None:
    frame = _frame(n)
    data = bytes(
        STORE.serialize_cdr(
            conv.tracked_frame_to_msg(frame, TYPES, frame_id), TYPES.TrackedObjectArray.__msgtype__
        )
    )
    ref = conv.tracked_frame_from_msg(STORE.deserialize_cdr(data, TYPES.TrackedObjectArray.__msgtype__))
    assert _same(conv.tracked_frame_from_cdr(data), ref)


@pytest.mark.parametrize("frame_id", FRAME_IDS)
@pytest.mark.parametrize("n", [0, 1, 2, 3, 40])
@pytest.mark.parametrize(
    "phase", [PhaseState.PROTECTED_CLEARANCE, PhaseState.PROTECTED_MOVEMENT_ALLOWED, None]
)
def test_states_and_intentions_cdr(n: int, frame_id: str, phase: PhaseState | None) -> None:
    """Learned, rule and no-answer (no SPaT) intentions; vehicles with and without leaders."""
    model = load_model(MODEL)
    spat = {} if phase is None else {1: _spat(STAMP - 0.05, phase)}
    assoc = ApproachAssociator(_map()).associate_columns(_frame(n), spat)
    states = assoc.states()
    name = TYPES.ApproachStateArray.__msgtype__
    ref = STORE.serialize_cdr(
        conv.approach_states_to_msg(STAMP, states, TYPES, assoc.unassociated_ids, frame_id), name
    )
    data = conv.approach_states_to_cdr(STAMP, assoc.columns, assoc.unassociated_ids, frame_id)
    assert data == bytes(ref)

    stamp, ref_states = conv.approach_states_from_msg(STORE.deserialize_cdr(data, name))
    got_stamp, columns = conv.approach_states_columns_from_cdr(data)
    assert got_stamp == stamp
    expected = conv.state_columns(ref_states)
    assert sorted(columns) == sorted(expected)
    for key, col in expected.items():
        np.testing.assert_array_equal(columns[key], col, err_msg=key)
        assert columns[key].dtype == col.dtype, key

    version = "bn-0123456789ab"[: n % 16]
    estimates = model.predict(ref_states)
    name = TYPES.IntentionArray.__msgtype__
    ref = STORE.serialize_cdr(conv.intentions_to_msg(stamp, estimates, TYPES, version, frame_id), name)
    out = model.predict_arrays(columns, columns["vehicle_id"])
    data = conv.intentions_to_cdr(
        stamp, columns["vehicle_id"], columns, out.p_pass, out.source, out.reason, version, frame_id
    )
    assert data == bytes(ref)

    # the trajectory node's readers of the same two messages
    states_back = conv.approach_states_from_cdr(
        conv.approach_states_to_cdr(STAMP, assoc.columns, assoc.unassociated_ids, frame_id)
    )
    assert repr(states_back) == repr((stamp, ref_states))  # repr: NaN fields compare equal
    assert repr(conv.intentions_from_cdr(data)) == repr(
        conv.intentions_from_msg(STORE.deserialize_cdr(data, name))
    )


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_intentions_from_cdr_reads_any_reason(frame_id: str) -> None:
    """Reasons of every length mod 8, non-ASCII, every source."""
    from yieldpred_ros.core.types import IntentionEstimate, IntentionSource

    estimates = [
        IntentionEstimate(
            vehicle_id=k + 7,
            stamp_s=STAMP,
            p_pass=k / 12.0,
            p_stop=1.0 - k / 12.0,
            source=IntentionSource(k % 3),
            reason="é" * (k % 3) + "x" * k,
            yellow_elapsed_s=0.1 * k,
            time_to_intersection_s=math.nan if k == 4 else 2.0 + k,
            relative_speed_mps=-1.0,
            speed_mps=10.0 + k,
            accel_mps2=-0.5 * k,
        )
        for k in range(11)
    ]
    name = TYPES.IntentionArray.__msgtype__
    data = bytes(STORE.serialize_cdr(conv.intentions_to_msg(STAMP, estimates, TYPES, "v9", frame_id), name))
    got = conv.intentions_from_cdr(data)
    assert repr(got) == repr(conv.intentions_from_msg(STORE.deserialize_cdr(data, name)))
    assert [e.reason for e in got[2]] == [e.reason for e in estimates]
    for cut in (0, 10, len(data) // 2, len(data) - 1):
        with pytest.raises(ValueError):
            conv.intentions_from_cdr(data[:cut])


def test_rclpy_reads_what_the_nodes_publish() -> None:
    """Fast DDS leaves padding unset, so compare what rclpy decodes, not bytes."""
    from rclpy import serialization  # a hard dependency: missing must fail, not skip

    rt = conv.rclpy_namespace()
    assoc = ApproachAssociator(_map()).associate_columns(
        _frame(40), {1: _spat(STAMP, PhaseState.PROTECTED_CLEARANCE)}
    )
    data = conv.approach_states_to_cdr(STAMP, assoc.columns, assoc.unassociated_ids, "map")
    ref = conv.approach_states_to_msg(STAMP, assoc.states(), rt, assoc.unassociated_ids, "map")
    raw = serialization.serialize_message(ref)
    back = serialization.deserialize_message(data, rt.ApproachStateArray)
    assert _same(back, serialization.deserialize_message(raw, rt.ApproachStateArray))
    assert _same(conv.approach_states_columns_from_cdr(raw), conv.approach_states_columns_from_cdr(data))


@pytest.mark.parametrize("cut", [0, 3, 10, 30, 200])
def test_truncated_input_raises_value_error(cut: int) -> None:
    frame = _frame(10)
    data = bytes(
        STORE.serialize_cdr(conv.tracked_frame_to_msg(frame, TYPES), TYPES.TrackedObjectArray.__msgtype__)
    )
    with pytest.raises(ValueError):
        conv.tracked_frame_from_cdr(data[:cut])


def test_big_endian_is_not_plain_le() -> None:
    assert cdr.is_plain_le(b"\x00\x01\x00\x00")
    assert not cdr.is_plain_le(b"\x00\x00\x00\x00")


def test_bogus_count_raises_value_error() -> None:
    data = bytearray(conv.approach_states_to_cdr(STAMP, conv.state_columns([]), (), "map"))
    data[4 + 8 + 4 + 4 : 4 + 8 + 4 + 4 + 4] = b"\xff\xff\xff\xff"  # after stamp and "map\0"
    with pytest.raises(ValueError, match="does not fit"):
        conv.approach_states_columns_from_cdr(bytes(data))


def test_layouts_come_from_the_msg_definitions() -> None:
    """The bulk paths' element layouts are read from the typestore (the .msg files colcon
    builds), so a field added to a .msg reaches them; nested messages and fixed arrays flatten,
    and a type without a fixed size is refused naming the field."""
    from yieldpred_ros.typestore import yieldpred_typestore

    store = yieldpred_typestore()
    fields = dict(conv.APPROACH_STATE_FIELDS)
    assert fields["position.x"] == "<f8" and fields["has_leader"] == "?"
    assert fields["intersection_id"] == "<u2"
    assert [n for n, _ in conv.TRACKED_OBJECT_FIELDS][:3] == ["id", "object_class", "position.x"]
    cov = cdr.fields_of(store, "geometry_msgs/msg/PoseWithCovariance")
    assert len(cov) == 7 + 36 and cov[-1] == ("covariance[35]", "<f8")
    with pytest.raises(ValueError, match="frame_id is a string"):
        cdr.fields_of(store, "std_msgs/msg/Header")


def _predictions() -> list:  # type: ignore[type-arg]
    """Trajectories of every kind: both modes, fallbacks (odd status lengths), with and without
    covariances, points with NaN, an id beyond uint32 (clipped as the message path clips)."""
    import dataclasses

    from yieldpred_ros.core.trajectory.predictor import PredictorConfig, TrajectoryPredictor
    from yieldpred_ros.core.trajectory.synthetic import simulate_scene
    from yieldpred_ros.core.trajectory.uncertainty import UncertaintyModel
    from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights

    models = MODEL.parent
    sc = simulate_scene(9, duration_s=120.0)
    ep = sc.episodes[0]
    t = ep.yellow_start_s + 0.5
    states = [tr.state(r) for tr in sc.tracks if (r := tr.index_at(t)) is not None]
    pred = TrajectoryPredictor(
        TrajectoryWeights.load(models / "trajectory.json"),
        sc.map,
        PredictorConfig(cycle_budget_s=1e3, lambda_budget_s=1e3),
        uncertainty=UncertaintyModel.load(models / "trajectory_uncertainty.json"),
    )
    out = pred.predict(states, {}, t)
    out += pred.fallback_all(states[:3], {}, t, "x" * 5)
    out[0] = dataclasses.replace(out[0], vehicle_id=2**33, status="")
    out[1] = dataclasses.replace(out[1], position_cov=None, x_m=np.full(len(out[1].t_s), math.nan))
    return out


@pytest.mark.parametrize("frame_id", FRAME_IDS)
@pytest.mark.parametrize("k", [0, 1, 2, 7, None])
def test_trajectories_cdr(frame_id: str, k: int | None) -> None:
    preds = _predictions()
    preds = preds if k is None else preds[:k]
    assert k is not None or len(preds) > 10
    name = TYPES.PredictedTrajectoryArray.__msgtype__
    ref = STORE.serialize_cdr(conv.trajectories_to_msg(STAMP, preds, TYPES, frame_id), name)
    assert conv.trajectories_to_cdr(STAMP, preds, frame_id) == bytes(ref)
    # the probe's reader (tools/soak.py) steps through the same bytes, padding and all
    assert conv.trajectory_counts_from_cdr(bytes(ref)) == (len(preds), sum(p.fallback for p in preds))
    assert conv.header_stamp_from_cdr(bytes(ref)) == pytest.approx(STAMP, abs=1e-6)
    if preds:
        with pytest.raises(ValueError, match=r"does not fit|truncated"):
            conv.trajectory_counts_from_cdr(bytes(ref)[:-8])


def test_rclpy_reads_the_trajectory_bytes() -> None:
    from rclpy import serialization

    rt = conv.rclpy_namespace()
    preds = _predictions()
    back = serialization.deserialize_message(
        conv.trajectories_to_cdr(STAMP, preds, "map"), rt.PredictedTrajectoryArray
    )
    ref = serialization.deserialize_message(
        serialization.serialize_message(conv.trajectories_to_msg(STAMP, preds, rt, "map")),
        rt.PredictedTrajectoryArray,
    )
    assert _same(back, ref)


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_message_plan_writes_what_rosbags_serialises(frame_id: str) -> None:
    """``cdr.MessagePlan`` (the markers' writer) against rosbags, byte for byte (both pad with
    zeros): nested messages with strings, sequences of messages, of fixed-size structs and of
    primitives, defaults for what is not given, and every alignment phase."""
    T = STORE.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    head = Header(stamp=Time(sec=7, nanosec=9), frame_id=frame_id)
    kv = T["diagnostic_msgs/msg/KeyValue"]
    Status = T["diagnostic_msgs/msg/DiagnosticStatus"]
    statuses = [
        Status(level=1, name="n" * k, message="m", hardware_id="", values=[kv(key="a" * k, value="b")] * k)
        for k in range(4)
    ]
    ref = STORE.serialize_cdr(
        T["diagnostic_msgs/msg/DiagnosticArray"](header=head, status=statuses),
        "diagnostic_msgs/msg/DiagnosticArray",
    )
    plan = cdr.MessagePlan(STORE, "diagnostic_msgs/msg/DiagnosticArray")
    w = cdr.Writer()
    flat_status = [
        {
            "level": s.level,
            "name": s.name,
            "message": s.message,
            "values": [{"key": v.key, "value": v.value} for v in s.values],
        }
        for s in statuses
    ]
    plan.encode(
        w,
        {
            "header.stamp.sec": 7,
            "header.stamp.nanosec": 9,
            "header.frame_id": frame_id,
            "status": flat_status,
        },
    )
    assert w.getvalue() == bytes(ref)

    img = T["sensor_msgs/msg/CompressedImage"](header=head, format="png", data=np.arange(5, dtype=np.uint8))
    ref = STORE.serialize_cdr(img, "sensor_msgs/msg/CompressedImage")
    w = cdr.Writer()
    cdr.MessagePlan(STORE, "sensor_msgs/msg/CompressedImage").encode(
        w,
        {
            "header.frame_id": frame_id,
            "header.stamp.sec": 7,
            "header.stamp.nanosec": 9,
            "format": "png",
            "data": np.arange(5),
        },
    )
    assert w.getvalue() == bytes(ref)

    # a Marker: points and colours as columns, everything after them left to the defaults
    Marker = T["visualization_msgs/msg/Marker"]
    pts = [T["geometry_msgs/msg/Point"](x=float(i), y=-float(i), z=0.0) for i in range(3)]
    cols = [T["std_msgs/msg/ColorRGBA"](r=0.5, g=0.25, b=0.0, a=1.0)] * 2
    Pose, Quat, Point = (
        T["geometry_msgs/msg/Pose"],
        T["geometry_msgs/msg/Quaternion"],
        T["geometry_msgs/msg/Point"],
    )
    Vec, Rgba, Dur = (
        T["geometry_msgs/msg/Vector3"],
        T["std_msgs/msg/ColorRGBA"],
        T["builtin_interfaces/msg/Duration"],
    )
    Img, Mesh = T["sensor_msgs/msg/CompressedImage"], T["visualization_msgs/msg/MeshFile"]
    none = np.zeros(0, np.uint8)
    m = Marker(
        header=head, ns="pass" + frame_id, id=3, type=4, action=0,
        pose=Pose(position=Point(x=1.0, y=2.0, z=0.0), orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)),
        scale=Vec(x=0.4, y=0.0, z=0.0), color=Rgba(r=0.1, g=0.8, b=0.2, a=0.5),
        lifetime=Dur(sec=0, nanosec=0), frame_locked=False, points=pts, colors=cols, texture_resource="",
        texture=Img(header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""), format="", data=none),
        uv_coordinates=[], text="", mesh_resource="", mesh_file=Mesh(filename="", data=none),
        mesh_use_embedded_materials=False,
    )  # fmt: skip
    ref = STORE.serialize_cdr(
        T["visualization_msgs/msg/MarkerArray"](markers=[m, m]), "visualization_msgs/msg/MarkerArray"
    )
    plan = cdr.MessagePlan(STORE, "visualization_msgs/msg/Marker", {"pose.orientation.w": 1.0})
    values = {
        "header.stamp.sec": 7, "header.stamp.nanosec": 9, "header.frame_id": frame_id,
        "ns": "pass" + frame_id, "id": 3, "type": 4,
        "pose.position.x": 1.0, "pose.position.y": 2.0, "scale.x": 0.4,
        "color.r": 0.1, "color.g": 0.8, "color.b": 0.2, "color.a": 0.5,
        "points": {"x": np.arange(3.0), "y": -np.arange(3.0)},
        "colors": {"r": np.full(2, 0.5), "g": np.full(2, 0.25), "a": np.ones(2)},
    }  # fmt: skip
    w = cdr.Writer()
    w.uint32(2)
    plan.encode(w, values)
    plan.encode(w, values)  # the second at the first's end: another phase for most frame ids
    assert w.getvalue() == bytes(ref)
    with pytest.raises(KeyError):
        plan.encode(cdr.Writer(), {"no_such_field": 1})
    with pytest.raises(KeyError):
        cdr.MessagePlan(STORE, "visualization_msgs/msg/Marker", {"pose.w": 1.0})
