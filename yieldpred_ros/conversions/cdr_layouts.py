"""Bulk CDR paths of the 10 Hz topics: the same messages as :mod:`.messages`, read and written
as whole numpy arrays instead of one Python object per element.

Element layouts come from the rosbags typestore (the ``.msg`` files colcon builds), through
``cdr.fields_of``; ``test/unit/test_conversions_cdr.py`` checks every path against rclpy's own
(de)serialisation in both directions.
"""

from __future__ import annotations

import dataclasses
import math
import struct
from collections.abc import Mapping, Sequence

import numpy as np

from yieldpred_ros import cdr
from yieldpred_ros.conversions.messages import _YP, _object_class, _u8, _u32, stamp_parts
from yieldpred_ros.core.types import (
    ApproachState,
    Intention,
    IntentionEstimate,
    IntentionSource,
    PhaseState,
    PredictedTrajectory,
    TrackedObject,
    TrackedObjectFrame,
)

# --- bulk CDR paths of the 10 Hz topics (same messages, no per-element objects) -------------
#
# Each function below produces or reads exactly what its ``*_msg`` twin above does through
# rclpy's (de)serialisation (test/unit/test_conversions_cdr.py checks both directions); the
# nodes use them on raw subscriptions and byte publishes because building and reading one
# Python message object per vehicle dominated the 200-vehicle latency.


def _layout(typename: str) -> cdr.Fields:
    """Wire layout of one array element, from the same .msg definitions colcon builds."""
    from yieldpred_ros.typestore import yieldpred_typestore

    return cdr.fields_of(yieldpred_typestore(), typename)


TRACKED_OBJECT_FIELDS: cdr.Fields = _layout(_YP + "TrackedObject")
APPROACH_STATE_FIELDS: cdr.Fields = _layout(_YP + "ApproachState")
TRAJECTORY_POINT_FIELDS: cdr.Fields = _layout(_YP + "TrajectoryPoint")

#: ApproachState message field -> ApproachState (core) field, for the float fields
_STATE_FLOATS: dict[str, str] = {
    "position.x": "x_m",
    "position.y": "y_m",
    "distance_to_stop_bar": "distance_to_stop_bar_m",
    "lateral_offset": "lateral_offset_m",
    "speed": "speed_mps",
    "acceleration": "accel_mps2",
    "heading_relative": "heading_rel_rad",
    "length": "length_m",
    "gap": "gap_m",
    "leader_speed": "leader_speed_mps",
    "relative_speed": "relative_speed_mps",
    "phase_elapsed": "phase_elapsed_s",
    "phase_remaining": "phase_remaining_s",
    "yellow_elapsed": "yellow_elapsed_s",
    "yellow_remaining": "yellow_remaining_s",
    "time_to_intersection": "time_to_intersection_s",
    "speed_limit": "speed_limit_mps",
}
_STATE_INTS: dict[str, str] = {
    "vehicle_id": "vehicle_id",
    "intersection_id": "intersection_id",
    "direction": "direction",
    "movement": "movement",
    "lane": "lane",
    "signal_group": "signal_group",
}
_YELLOW = np.array([int(p) for p in PhaseState if p.is_yellow], dtype=np.int64)
_PHASES = np.array([int(p) for p in PhaseState], dtype=np.int64)
_OBJECT_CLASSES = tuple(_object_class(k) for k in range(256))


def _read_header(r: cdr.Reader) -> tuple[float, str]:
    sec, nanosec = r.int32(), r.uint32()
    return float(sec) + float(nanosec) * 1e-9, r.string()


def _write_header(w: cdr.Writer, stamp_s: float, frame_id: str) -> None:
    sec, nanosec = stamp_parts(stamp_s)
    w.int32(sec)
    w.uint32(nanosec)
    w.string(frame_id)


def _clip_u(values: np.ndarray, bits: int) -> np.ndarray:
    """``_u8``/``_u32`` on an array (int() of a float truncates toward zero, as astype does)."""
    ints = np.trunc(values) if values.dtype.kind == "f" else values
    out: np.ndarray = np.clip(ints, 0, 2**bits - 1).astype(np.int64)
    return out


def header_frame_id_from_cdr(data: bytes) -> str:
    """``header.frame_id`` of a serialised message that starts with a std_msgs/Header."""
    return _read_header(cdr.Reader(data))[1]


def header_stamp_from_cdr(data: bytes) -> float:
    """``header.stamp`` [s] of a serialised message that starts with a std_msgs/Header."""
    return _read_header(cdr.Reader(data))[0]


def tracked_frame_from_cdr(data: bytes) -> TrackedObjectFrame:
    """``tracked_frame_from_msg`` of a serialised TrackedObjectArray (ValueError if malformed)."""
    r = cdr.Reader(data)
    stamp_s, _frame_id = _read_header(r)
    c = r.struct_array(TRACKED_OBJECT_FIELDS)
    cols = [
        c["id"].tolist(),
        c["position.x"].tolist(),
        c["position.y"].tolist(),
        c["heading"].tolist(),
        c["speed"].tolist(),
        c["acceleration"].tolist(),
        c["length"].astype(np.float64).tolist(),
        c["width"].astype(np.float64).tolist(),
        [_OBJECT_CLASSES[k] for k in c["object_class"].tolist()],
        c["lane_hint"].tolist(),
    ]
    return TrackedObjectFrame(stamp_s=stamp_s, objects=tuple(map(TrackedObject, *cols)))


def approach_states_to_cdr(
    stamp_s: float,
    columns: Mapping[str, np.ndarray],
    unassociated_ids: Sequence[int] = (),
    frame_id: str = "map",
) -> bytes:
    """``approach_states_to_msg`` serialised, from columns keyed by ApproachState field names
    (``AssociationColumns.columns``; ``phase`` and ``leader_id`` as integers)."""
    n = int(np.shape(columns["vehicle_id"])[0])
    out: dict[str, np.ndarray] = {
        msg: np.asarray(columns[core], dtype=np.float64) for msg, core in _STATE_FLOATS.items()
    }
    out["position.z"] = np.zeros(n)
    for msg, core in _STATE_INTS.items():
        bits = 32 if msg == "vehicle_id" else 16 if msg == "intersection_id" else 8
        values = np.asarray(columns[core])
        out[msg] = values.astype(np.int64) if msg == "intersection_id" else _clip_u(values, bits)
    leader = np.asarray(columns["leader_id"], dtype=np.int64)
    out["has_leader"] = leader >= 0
    out["leader_id"] = np.where(leader >= 0, _clip_u(leader, 32), 0)
    phase = np.asarray(columns["phase"], dtype=np.int64)
    out["phase_state"] = _clip_u(phase, 8)
    out["in_yellow"] = np.isin(phase, _YELLOW)
    w = cdr.Writer()
    _write_header(w, stamp_s, frame_id)
    w.struct_array(APPROACH_STATE_FIELDS, out, n)
    w.uint32_array([_u32(i) for i in unassociated_ids])
    return w.getvalue()


def approach_states_columns_from_cdr(data: bytes) -> tuple[float, dict[str, np.ndarray]]:
    """A serialised ApproachStateArray as columns keyed by ApproachState field names: the same
    numbers ``approach_states_from_msg`` puts in its states (``phase`` an int64 PhaseState value,
    ``leader_id`` -1 without a leader, ``stamp_s`` the header stamp). ValueError if malformed."""
    r = cdr.Reader(data)
    stamp_s, _frame_id = _read_header(r)
    c = r.struct_array(APPROACH_STATE_FIELDS)
    n = int(c["vehicle_id"].shape[0])
    out: dict[str, np.ndarray] = {core: c[msg].astype(np.float64) for msg, core in _STATE_FLOATS.items()}
    out.update({core: c[msg].astype(np.int64) for msg, core in _STATE_INTS.items()})
    out["stamp_s"] = np.full(n, stamp_s)
    out["leader_id"] = np.where(c["has_leader"], c["leader_id"].astype(np.int64), -1)
    phase = c["phase_state"].astype(np.int64)
    out["phase"] = np.where(np.isin(phase, _PHASES), phase, int(PhaseState.UNAVAILABLE))
    return stamp_s, out


_STATE_FIELD_NAMES = tuple(f.name for f in dataclasses.fields(ApproachState))
_PHASE_OF = {int(p): p for p in PhaseState}


def approach_states_from_cdr(data: bytes) -> tuple[float, list[ApproachState]]:
    """``approach_states_from_msg(deserialize(data))`` without the per-element rclpy objects
    (the trajectory node's 10 Hz input: 7.5 ms through rclpy at 600 vehicles, ~1 ms so).
    ValueError if malformed."""
    stamp_s, c = approach_states_columns_from_cdr(data)
    cols = [
        [_PHASE_OF[v] for v in c["phase"].tolist()] if name == "phase" else c[name].tolist()
        for name in _STATE_FIELD_NAMES
    ]
    return stamp_s, [ApproachState(*row) for row in zip(*cols, strict=True)]


def state_columns(states: Sequence[ApproachState]) -> dict[str, np.ndarray]:
    """The columns ``approach_states_columns_from_cdr`` returns, from states."""
    out: dict[str, np.ndarray] = {
        core: np.array([getattr(s, core) for s in states], dtype=np.float64)
        for core in (*_STATE_FLOATS.values(), "stamp_s")
    }
    for core in (*_STATE_INTS.values(), "leader_id"):
        out[core] = np.array([getattr(s, core) for s in states], dtype=np.int64)
    out["phase"] = np.array([int(s.phase) for s in states], dtype=np.int64)
    return out


def _intention_pads(phase: int) -> tuple[int, int]:
    """The padding before p_pass and before the reason's length in an Intention element that
    starts ``phase`` bytes past an 8-byte boundary; the length sits ``22 + both`` bytes in."""
    pad1 = -(phase + 4 + 1) % 8  # after vehicle_id, most_likely
    pad2 = -(phase + 5 + pad1 + 16 + 1) % 4  # after p_pass, p_stop, source
    return pad1, pad2


def _intention_struct(phase: int, reason_len: int) -> struct.Struct:
    """One Intention element starting ``phase`` bytes past an 8-byte boundary (a 4-aligned
    start), with a reason of ``reason_len`` UTF-8 bytes."""
    key = (phase, reason_len)
    got = _INTENTION_STRUCTS.get(key)
    if got is None:
        pad1, pad2 = _intention_pads(phase)
        pos = phase + 22 + pad1 + pad2 + 4 + reason_len + 1  # length, bytes, NUL
        pad3 = -pos % 8
        got = struct.Struct(f"<IB{pad1}xddB{pad2}xI{reason_len + 1}s{pad3}x5d")
        if reason_len <= 256:  # the model's reasons; a read of odd lengths builds, not caches
            _INTENTION_STRUCTS[key] = got
    return got


_INTENTION_STRUCTS: dict[tuple[int, int], struct.Struct] = {}


def intentions_to_cdr(
    stamp_s: float,
    vehicle_id: np.ndarray,
    evidence: Mapping[str, np.ndarray],
    p_pass: np.ndarray,
    source: np.ndarray,
    reason: Sequence[str],
    model_version: str = "",
    frame_id: str = "map",
) -> bytes:
    """``intentions_to_msg(stamp_s, estimates_from_arrays(...))`` serialised, straight from the
    intention stage's arrays (``evidence`` keyed by ApproachState field names)."""
    src = np.asarray(source, dtype=np.int64)
    none = src == int(IntentionSource.NONE)
    pp = np.where(none, math.nan, np.asarray(p_pass, dtype=np.float64))
    ps = np.where(none, math.nan, 1.0 - pp)
    likely = np.where(
        none | ~np.isfinite(pp), int(Intention.UNKNOWN),
        np.where(pp >= ps, int(Intention.PASS), int(Intention.STOP)),
    )  # fmt: skip
    w = cdr.Writer()
    _write_header(w, stamp_s, frame_id)
    w.string(model_version)
    n = int(src.shape[0])
    w.uint32(n)
    rows = zip(
        _clip_u(np.asarray(vehicle_id), 32).tolist(),
        likely.tolist(),
        pp.tolist(),
        ps.tolist(),
        _clip_u(src, 8).tolist(),
        [s.encode("utf-8") for s in reason],
        *(np.asarray(evidence[name], dtype=np.float64).tolist() for name in _INTENTION_EVIDENCE),
        strict=True,
    )
    pos = w.position
    chunks = []
    for vid, ml, p, q, s, why, ye, tti, rv, v, a in rows:
        phase = (pos + 3) // 4 * 4 % 8
        pos = (pos + 3) // 4 * 4
        st = _intention_struct(phase, len(why))
        chunks.append(st.pack(vid, ml, p, q, s, len(why) + 1, why, ye, tti, rv, v, a))
        pos += st.size
    if chunks:
        w.raw(b"".join(chunks))
    return w.getvalue()


def intentions_from_cdr(data: bytes) -> tuple[float, str, list[IntentionEstimate]]:
    """``intentions_from_msg(deserialize(data))`` read element by element with ``struct``
    (the element holds a string, so no fixed layout). ValueError if malformed."""
    r = cdr.Reader(data)
    stamp_s, _frame_id = _read_header(r)
    version = r.string()
    n = r.uint32()
    out: list[IntentionEstimate] = []
    for _ in range(n):
        phase = r.align(4) % 8
        size = r.peek_uint32(22 + sum(_intention_pads(phase)))  # the reason's length, NUL too
        if size == 0:
            raise ValueError(f"CDR string of 0 bytes in intention {len(out)}")
        vid, _likely, p_pass, p_stop, source, _size, why, ye, tti, rv, v, a = r.unpack(
            _intention_struct(phase, size - 1)
        )
        out.append(
            IntentionEstimate(
                vehicle_id=vid,
                stamp_s=stamp_s,
                p_pass=p_pass,
                p_stop=p_stop,
                source=_SOURCES.get(source, IntentionSource.NONE),
                reason=why[:-1].decode("utf-8"),
                yellow_elapsed_s=ye,
                time_to_intersection_s=tti,
                relative_speed_mps=rv,
                speed_mps=v,
                accel_mps2=a,
            )
        )
    return stamp_s, version, out


_SOURCES = {int(s): s for s in IntentionSource}

#: evidence columns of an Intention message, in wire order
_INTENTION_EVIDENCE = (
    "yellow_elapsed_s",
    "time_to_intersection_s",
    "relative_speed_mps",
    "speed_mps",
    "accel_mps2",
)


# --- predicted trajectories (2 Hz, but ~340 trajectories x 30 points at 200 vehicles) ---------

#: TrajectoryPoint message field -> PredictedTrajectory array (None: the covariance terms)
_POINT_COLUMNS: dict[str, str | None] = {
    "t": "t_s",
    "x": "x_m",
    "y": "y_m",
    "distance_to_stop_bar": "distance_to_stop_bar_m",
    "speed": "speed_mps",
    "acceleration": "accel_mps2",
    "heading": "heading_rad",
    "position_covariance_xx": None,
    "position_covariance_xy": None,
    "position_covariance_yy": None,
}
_COV_INDEX = {"position_covariance_xx": 0, "position_covariance_xy": 1, "position_covariance_yy": 3}


def _point_block(p: PredictedTrajectory) -> bytes:
    """The points of one trajectory as wire bytes (every TrajectoryPoint field is a float64, so
    from an 8-aligned start the points are one row-major (n, fields) float64 array)."""
    n = len(p.t_s)
    cov = None
    if p.position_cov is not None and len(p.position_cov) == n:
        cov = np.asarray(p.position_cov, dtype=np.float64).reshape(n, 4)
    cols = []
    for name, attr in _POINT_COLUMNS.items():
        if attr is not None:
            cols.append(np.asarray(getattr(p, attr), dtype=np.float64))
        else:
            cols.append(cov[:, _COV_INDEX[name]] if cov is not None else np.full(n, math.nan))
    return np.ascontiguousarray(np.column_stack(cols), dtype="<f8").tobytes()


def trajectory_counts_from_cdr(data: bytes) -> tuple[int, int]:
    """(trajectories, fallbacks) of a serialised PredictedTrajectoryArray, stepping over the
    points unread (what a latency probe needs without building ~340 trajectories' objects)."""
    _check_point_layout()
    r = cdr.Reader(data)
    _read_header(r)
    n, fallbacks = r.uint32(), 0
    for _ in range(n):
        r.uint32()  # vehicle_id
        r.uint8()  # mode
        r.skip(3, 8)  # probability, driver_lambda, time_step
        fallbacks += r.bool()
        r.string()  # status
        r.skip(r.uint32() * len(TRAJECTORY_POINT_FIELDS), 8)
    return n, fallbacks


def _check_point_layout() -> None:
    if any(code != "<f8" for _, code in TRAJECTORY_POINT_FIELDS) or tuple(
        name for name, _ in TRAJECTORY_POINT_FIELDS
    ) != tuple(_POINT_COLUMNS):
        raise ValueError("TrajectoryPoint.msg changed: update _POINT_COLUMNS in conversions.cdr_layouts")


def trajectories_to_cdr(
    stamp_s: float, predictions: Sequence[PredictedTrajectory], frame_id: str = "map"
) -> bytes:
    """``trajectories_to_msg(stamp_s, predictions, ...)`` serialised, without building one rclpy
    object per point (~40 ms of the trajectory node's cycle at 200 vehicles)."""
    _check_point_layout()
    w = cdr.Writer()
    _write_header(w, stamp_s, frame_id)
    w.uint32(len(predictions))
    for p in predictions:
        w.uint32(_u32(p.vehicle_id))
        w.raw(struct.pack("<B", _u8(int(p.mode))))
        w.pack("<ddd", 8, float(p.probability), float(p.driver_lambda), float(p.dt_s))
        w.raw(struct.pack("<?", bool(p.fallback)))
        w.string(str(p.status))
        w.uint32(len(p.t_s))
        if len(p.t_s):
            w.pack_raw(_point_block(p), 8)
    return w.getvalue()
