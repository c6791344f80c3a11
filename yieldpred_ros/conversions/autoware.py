"""Autoware's perception messages <-> yieldpred core types (the Autoware twin of ``conversions``).

Like :mod:`yieldpred_ros.conversions` it imports neither rclpy nor a message package: callers
hand it a :class:`~yieldpred_ros.conversions.MessageTypes` namespace of
``autoware_perception_msgs`` classes (:func:`rclpy_namespace` for the nodes,
:func:`typestore_namespace` for bags and tests).

- **Output** -- :func:`predicted_objects_to_msg`: one ``PredictedObject`` per vehicle, its UUID
  a uuid5 of (namespace, vehicle id) so it stays the same from cycle to cycle and differs
  between roadside units; one ``PredictedPath`` per published mode with ``confidence`` = that
  mode's probability; ``path[0]`` is the vehicle's pose at the header stamp and ``path[k]`` its
  predicted pose ``k * time_step`` later (Autoware's convention), in the map frame.
- **Input** -- :func:`tracked_frame_from_autoware` reads ``TrackedObjects``;
  :class:`TrafficLightSpat` turns ``TrafficLightGroupArray`` into SPaT snapshots through the
  map's traffic light group ids (``Approach.traffic_light_group_id``).
- The nodes use the bulk twins :func:`predicted_objects_to_cdr` and
  :func:`tracked_frame_from_autoware_cdr` (serialised bytes, no rclpy object per pose); tests
  hold each equal to its message counterpart.

What Autoware's messages do not carry is stated, not invented: a tracker's UUID becomes a
32-bit track id (its first four bytes); an acceleration reported as exactly zero with zero
covariance (Autoware's trackers leave it unset) is "unknown" (NaN), so the perception node
estimates it from the speeds; a traffic light's time since its phase began is only known from
the first change seen (NaN before), and its time to end only from the group's predictions.
"""

from __future__ import annotations

import math
import struct
import uuid
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from yieldpred_ros import cdr
from yieldpred_ros.conversions import MessageTypes, header_to_msg, time_from_msg, time_to_msg
from yieldpred_ros.conversions.messages import stamp_parts
from yieldpred_ros.core.geometry import IntersectionMap
from yieldpred_ros.core.types import (
    ApproachState,
    MovementState,
    ObjectClass,
    PhaseState,
    PredictedTrajectory,
    SpatSnapshot,
    TrackedObject,
    TrackedObjectFrame,
)

PKG = "autoware_perception_msgs/msg/"
_TYPE_NAMES: dict[str, str] = {
    "PredictedObjects": PKG + "PredictedObjects",
    "PredictedObject": PKG + "PredictedObject",
    "PredictedObjectKinematics": PKG + "PredictedObjectKinematics",
    "PredictedPath": PKG + "PredictedPath",
    "ObjectClassification": PKG + "ObjectClassification",
    "Shape": PKG + "Shape",
    "TrackedObjects": PKG + "TrackedObjects",
    "TrackedObject": PKG + "TrackedObject",
    "TrackedObjectKinematics": PKG + "TrackedObjectKinematics",
    "TrafficLightGroupArray": PKG + "TrafficLightGroupArray",
    "TrafficLightGroup": PKG + "TrafficLightGroup",
    "TrafficLightElement": PKG + "TrafficLightElement",
    "PredictedTrafficLightState": PKG + "PredictedTrafficLightState",
    "UUID": "unique_identifier_msgs/msg/UUID",
    "Header": "std_msgs/msg/Header",
    "Time": "builtin_interfaces/msg/Time",
    "Duration": "builtin_interfaces/msg/Duration",
    "Point": "geometry_msgs/msg/Point",
    "Point32": "geometry_msgs/msg/Point32",
    "Quaternion": "geometry_msgs/msg/Quaternion",
    "Pose": "geometry_msgs/msg/Pose",
    "PoseWithCovariance": "geometry_msgs/msg/PoseWithCovariance",
    "Vector3": "geometry_msgs/msg/Vector3",
    "Twist": "geometry_msgs/msg/Twist",
    "TwistWithCovariance": "geometry_msgs/msg/TwistWithCovariance",
    "Accel": "geometry_msgs/msg/Accel",
    "AccelWithCovariance": "geometry_msgs/msg/AccelWithCovariance",
    "Polygon": "geometry_msgs/msg/Polygon",
}

# ObjectClassification labels and Shape / TrafficLightElement constants (Autoware's values)
LABEL_UNKNOWN, LABEL_CAR, LABEL_TRUCK, LABEL_BUS, LABEL_TRAILER, LABEL_MOTORCYCLE = 0, 1, 2, 3, 4, 5
SHAPE_BOUNDING_BOX, SHAPE_CYLINDER, SHAPE_POLYGON = 0, 1, 2
ORIENTATION_UNAVAILABLE, ORIENTATION_SIGN_UNKNOWN, ORIENTATION_AVAILABLE = 0, 1, 2
LIGHT_UNKNOWN, RED, AMBER, GREEN, WHITE = 0, 1, 2, 3, 4
CIRCLE, LEFT_ARROW, RIGHT_ARROW, UP_ARROW = 1, 2, 3, 4
SOLID_OFF, SOLID_ON, FLASHING = 1, 2, 3

#: uuid5 namespace of yieldpred's predicted objects (a fixed random UUID, never change it:
#: a CAV that keys on object_id would see every vehicle re-appear)
UUID_NAMESPACE = uuid.UUID("6f1c2d7e-3b0a-4c55-9d57-0e8f4a1b2c93")

#: vehicles at least this long are labelled TRUCK, others CAR: the approach state carries the
#: tracker's length, not its class
TRUCK_LENGTH_M = 7.0
CAR_WIDTH_M, TRUCK_WIDTH_M, CAR_HEIGHT_M, TRUCK_HEIGHT_M = 1.8, 2.5, 1.5, 3.0

TIME_STEP_S = 0.1
"""``PredictedPath.time_step``: the optimiser's step (tau of the paper)."""


@dataclass(frozen=True)
class KinematicsSigma:
    """1-sigma uncertainties written into the initial covariances: the roadside tracker reports
    none, so these are nominal values of a roadside camera/lidar tracker (tunable)."""

    position_m: float = 0.5
    yaw_rad: float = 0.05
    speed_mps: float = 0.5
    accel_mps2: float = 1.0


def rclpy_namespace() -> MessageTypes:
    """rclpy classes (imported lazily: only the ROS layer calls this)."""
    import importlib

    classes: dict[str, Any] = {}
    for short, full in _TYPE_NAMES.items():
        pkg, _, name = full.split("/")
        classes[short] = getattr(importlib.import_module(f"{pkg}.msg"), name)
    return MessageTypes(classes, numpy_arrays=False)


def typestore_namespace(store: Any) -> MessageTypes:
    """Classes of a rosbags typestore with autoware_perception_msgs registered."""
    return MessageTypes({short: store.types[full] for short, full in _TYPE_NAMES.items()}, numpy_arrays=True)


def vehicle_uuid(vehicle_id: int, namespace: str = "") -> bytes:
    """The 16 UUID bytes of a vehicle: stable per (roadside unit namespace, vehicle id)."""
    return uuid.uuid5(UUID_NAMESPACE, f"{namespace.strip('/')}/{int(vehicle_id)}").bytes


def _quaternion(types: MessageTypes, yaw_rad: float) -> Any:
    yaw = yaw_rad if math.isfinite(yaw_rad) else 0.0
    return types.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def _pose(types: MessageTypes, x: float, y: float, yaw_rad: float) -> Any:
    return types.Pose(
        position=types.Point(x=float(x), y=float(y), z=0.0), orientation=_quaternion(types, yaw_rad)
    )


def _covariance(types: MessageTypes, diagonal: Sequence[float]) -> Any:
    cov = [0.0] * 36
    for i, v in enumerate(diagonal):
        cov[7 * i] = float(v)
    if types.numpy_arrays:
        return np.array(cov, dtype=np.float64)
    return cov


def _duration(types: MessageTypes, seconds: float) -> Any:
    nanos = round(seconds * 1e9)
    sec, nsec = divmod(nanos, 1_000_000_000)
    return types.Duration(sec=int(sec), nanosec=int(nsec))


def _finite(v: float, default: float = 0.0) -> float:
    return float(v) if math.isfinite(v) else default


@dataclass(frozen=True)
class _Vehicle:
    """What one PredictedObject is made of (shared by the message and the CDR writer)."""

    state: ApproachState
    modes: tuple[PredictedTrajectory, ...]  # most likely first, each with points
    heading_rad: float
    truck: bool

    @property
    def dimensions(self) -> tuple[float, float, float]:
        if self.truck:
            return (_finite(self.state.length_m, 12.0), TRUCK_WIDTH_M, TRUCK_HEIGHT_M)
        return (_finite(self.state.length_m, 4.5), CAR_WIDTH_M, CAR_HEIGHT_M)


def _vehicles(states: Iterable[ApproachState], predictions: Sequence[PredictedTrajectory]) -> list[_Vehicle]:
    by_vehicle: dict[int, list[PredictedTrajectory]] = {}
    for p in predictions:
        if len(p.t_s):
            by_vehicle.setdefault(int(p.vehicle_id), []).append(p)
    out = []
    for st in states:
        modes = sorted(by_vehicle.get(int(st.vehicle_id), ()), key=lambda p: (-p.probability, int(p.mode)))
        if modes:
            # the approach state carries no heading of its own: the first predicted point's
            # (0.1 s ahead) stands for the current one
            heading = _finite(float(modes[0].heading_rad[0]))
            out.append(_Vehicle(st, tuple(modes), heading, st.length_m >= TRUCK_LENGTH_M))
    return out


def _grid(p: PredictedTrajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mode's x, y, heading every TIME_STEP_S after the stamp (interpolated if its step
    differs), up to its horizon."""
    ts = np.asarray(p.t_s, dtype=np.float64)
    n = math.floor(float(ts[-1]) / TIME_STEP_S + 1e-6)
    grid = TIME_STEP_S * np.arange(1, n + 1, dtype=np.float64)
    xs = np.interp(grid, ts, np.asarray(p.x_m, dtype=np.float64))
    ys = np.interp(grid, ts, np.asarray(p.y_m, dtype=np.float64))
    hs = np.interp(grid, ts, np.unwrap(np.asarray(p.heading_rad, dtype=np.float64)))
    return xs, ys, hs


def _diagonals(sigma: KinematicsSigma) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    pos, yaw = sigma.position_m**2, sigma.yaw_rad**2
    return (pos, pos, 0.0, 0.0, 0.0, yaw), (sigma.speed_mps**2,) * 2, (sigma.accel_mps2**2,) * 2


def _pose_covariance(v: _Vehicle, diagonal: Sequence[float]) -> np.ndarray:
    """The 6x6 row-major pose covariance: the nominal diagonal, with the x/y block replaced by
    the calibrated model's covariance of the current position (h = 0) when the most likely mode
    has one (issue 15; Autoware's PredictedPath has no per-pose covariance, so the per-point
    covariances are on yieldpred's own PredictedTrajectory only)."""
    cov = np.zeros(36, dtype=np.float64)
    cov[: 7 * len(diagonal) : 7] = diagonal
    c0 = v.modes[0].initial_position_cov
    if c0 is not None and np.all(np.isfinite(c0)):
        cov[[0, 1, 6, 7]] = np.asarray(c0, dtype=np.float64).reshape(4)
    return cov


def predicted_objects_to_msg(
    stamp_s: float,
    states: Iterable[ApproachState],
    predictions: Sequence[PredictedTrajectory],
    types: MessageTypes,
    frame_id: str = "map",
    namespace: str = "",
    sigma: KinematicsSigma = KinematicsSigma(),
) -> Any:
    """``PredictedObjects`` of every vehicle with at least one prediction this cycle."""
    pose_cov, twist_cov, accel_cov = _diagonals(sigma)
    zero = types.Vector3(x=0.0, y=0.0, z=0.0)
    objects = []
    for v in _vehicles(states, predictions):
        st = v.state
        paths = []
        for p in v.modes:
            xs, ys, hs = _grid(p)
            poses = [_pose(types, st.x_m, st.y_m, v.heading_rad)]
            poses += [
                _pose(types, x, y, h) for x, y, h in zip(xs.tolist(), ys.tolist(), hs.tolist(), strict=True)
            ]
            paths.append(
                types.PredictedPath(
                    path=poses, time_step=_duration(types, TIME_STEP_S), confidence=float(p.probability)
                )
            )
        kin = types.PredictedObjectKinematics(
            initial_pose_with_covariance=types.PoseWithCovariance(
                pose=_pose(types, st.x_m, st.y_m, v.heading_rad),
                covariance=_pose_covariance(v, pose_cov)
                if types.numpy_arrays
                else _pose_covariance(v, pose_cov).tolist(),
            ),
            initial_twist_with_covariance=types.TwistWithCovariance(
                twist=types.Twist(linear=types.Vector3(x=_finite(st.speed_mps), y=0.0, z=0.0), angular=zero),
                covariance=_covariance(types, twist_cov),
            ),
            initial_acceleration_with_covariance=types.AccelWithCovariance(
                accel=types.Accel(linear=types.Vector3(x=_finite(st.accel_mps2), y=0.0, z=0.0), angular=zero),
                covariance=_covariance(types, accel_cov),
            ),
            predicted_paths=paths,
        )
        dx, dy, dz = v.dimensions
        objects.append(
            types.PredictedObject(
                object_id=types.UUID(uuid=_uuid_field(types, vehicle_uuid(st.vehicle_id, namespace))),
                existence_probability=1.0,
                classification=[
                    types.ObjectClassification(label=LABEL_TRUCK if v.truck else LABEL_CAR, probability=1.0)
                ],
                kinematics=kin,
                shape=types.Shape(
                    type=SHAPE_BOUNDING_BOX,
                    footprint=types.Polygon(points=[]),
                    dimensions=types.Vector3(x=dx, y=dy, z=dz),
                ),
            )
        )
    return types.PredictedObjects(header=header_to_msg(stamp_s, frame_id, types), objects=objects)


def _aligned(w: cdr.Writer, data: bytes, align: int) -> None:
    w.raw(bytes(-w.position % align) + data)


def _pose_bytes(x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> bytes:
    """Poses (position x y z, orientation x y z w) as little-endian doubles, one row each."""
    rows = np.zeros((len(x), 7), dtype="<f8")
    rows[:, 0], rows[:, 1] = x, y
    rows[:, 5], rows[:, 6] = np.sin(yaw / 2.0), np.cos(yaw / 2.0)
    return rows.tobytes()


def _with_covariance(head: Sequence[float], diagonal: Sequence[float]) -> bytes:
    cov = np.zeros(36, dtype="<f8")
    cov[: 7 * len(diagonal) : 7] = diagonal
    return np.asarray(head, dtype="<f8").tobytes() + cov.tobytes()


def predicted_objects_to_cdr(
    stamp_s: float,
    states: Iterable[ApproachState],
    predictions: Sequence[PredictedTrajectory],
    frame_id: str = "map",
    namespace: str = "",
    sigma: KinematicsSigma = KinematicsSigma(),
) -> bytes:
    """:func:`predicted_objects_to_msg` serialised (byte for byte what rclpy would write; the
    trajectory node publishes this: building ~12,000 rclpy Pose objects per cycle at 200
    vehicles took ~0.3 s, this ~25 ms)."""
    pose_cov, twist_cov, accel_cov = _diagonals(sigma)
    vehicles = _vehicles(states, predictions)
    w = cdr.Writer()
    sec, nanosec = stamp_parts(stamp_s)
    w.int32(sec)
    w.uint32(nanosec)
    w.string(frame_id)
    w.uint32(len(vehicles))
    step_sec, step_nsec = divmod(round(TIME_STEP_S * 1e9), 1_000_000_000)
    for v in vehicles:
        st = v.state
        w.raw(vehicle_uuid(st.vehicle_id, namespace))
        _aligned(w, struct.pack("<f", 1.0), 4)  # existence_probability
        w.uint32(1)  # one classification
        w.raw(struct.pack("<B3xf", LABEL_TRUCK if v.truck else LABEL_CAR, 1.0))
        heading = np.array([v.heading_rad])
        now = _pose_bytes(np.array([st.x_m], dtype=np.float64), np.array([st.y_m], dtype=np.float64), heading)
        _aligned(w, now + _pose_covariance(v, pose_cov).astype("<f8").tobytes(), 8)
        _aligned(w, _with_covariance((_finite(st.speed_mps), 0, 0, 0, 0, 0), twist_cov), 8)
        _aligned(w, _with_covariance((_finite(st.accel_mps2), 0, 0, 0, 0, 0), accel_cov), 8)
        w.uint32(len(v.modes))
        for p in v.modes:
            xs, ys, hs = _grid(p)
            w.uint32(len(xs) + 1)
            _aligned(w, now + _pose_bytes(xs, ys, hs), 8)
            w.int32(int(step_sec))
            w.uint32(int(step_nsec))
            w.raw(struct.pack("<f", float(p.probability)))
        w.raw(struct.pack("<B", SHAPE_BOUNDING_BOX))
        w.uint32(0)  # footprint: no points
        _aligned(w, np.asarray(v.dimensions, dtype="<f8").tobytes(), 8)
    return w.getvalue()


def _uuid_field(types: MessageTypes, raw: bytes) -> Any:
    if types.numpy_arrays:
        return np.frombuffer(raw, dtype=np.uint8).copy()
    return list(raw)


# --- TrackedObjects in ------------------------------------------------------------------


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


#: Autoware label -> yieldpred class (buses and trailers are trucks; others are unknown)
_OBJ_CLASS_BY_LABEL = {
    LABEL_CAR: ObjectClass.CAR,
    LABEL_TRUCK: ObjectClass.TRUCK,
    LABEL_BUS: ObjectClass.TRUCK,
    LABEL_TRAILER: ObjectClass.TRUCK,
    LABEL_MOTORCYCLE: ObjectClass.MOTORCYCLE,
}


def _object_class(classification: Sequence[Any]) -> ObjectClass:
    """The most probable label's class (the first of equals), UNKNOWN without any."""
    if not len(classification):
        return ObjectClass.UNKNOWN
    best = max(classification, key=lambda c: float(c.probability))
    return _OBJ_CLASS_BY_LABEL.get(int(best.label), ObjectClass.UNKNOWN)


def track_id(raw_uuid: Any) -> int:
    """32-bit yieldpred track id of an Autoware object UUID (its first four bytes, big-endian)."""
    return int.from_bytes(bytes(bytearray(int(b) for b in list(raw_uuid)[:4])), "big")


def _dimensions(shape: Any) -> tuple[float, float]:
    d = shape.dimensions
    if int(shape.type) == SHAPE_POLYGON and (d.x <= 0.0 or d.y <= 0.0) and len(shape.footprint.points):
        xs = [float(p.x) for p in shape.footprint.points]
        ys = [float(p.y) for p in shape.footprint.points]
        return max(xs) - min(xs), max(ys) - min(ys)
    return float(d.x), float(d.y)


def tracked_frame_from_autoware(msg: Any) -> tuple[TrackedObjectFrame, str]:
    """The frame in an Autoware ``TrackedObjects`` and its header frame id.

    Heading from the pose's yaw (flipped when the orientation is only known up to its sign and
    the object moves backwards along it; NaN when unavailable, which association refuses and
    reports); speed from the twist (object frame); length and width from the shape.
    """
    objects = []
    for o in msg.objects:
        k = o.kinematics
        pose = k.pose_with_covariance.pose
        lin = k.twist_with_covariance.twist.linear
        heading = _yaw(pose.orientation)
        availability = int(k.orientation_availability)
        if availability == ORIENTATION_UNAVAILABLE:
            heading = math.nan
        elif availability == ORIENTATION_SIGN_UNKNOWN and float(lin.x) < 0.0:
            heading = math.atan2(math.sin(heading + math.pi), math.cos(heading + math.pi))
        acc = k.acceleration_with_covariance
        unset = float(acc.accel.linear.x) == 0.0 and not any(float(c) for c in acc.covariance)
        length, width = _dimensions(o.shape)
        objects.append(
            TrackedObject(
                object_id=track_id(o.object_id.uuid),
                x_m=float(pose.position.x),
                y_m=float(pose.position.y),
                heading_rad=heading,
                speed_mps=math.hypot(float(lin.x), float(lin.y)),
                accel_mps2=math.nan if unset else float(acc.accel.linear.x),
                length_m=length,
                width_m=width,
                object_class=_object_class(o.classification),
            )
        )
    return TrackedObjectFrame(stamp_s=time_from_msg(msg.header.stamp), objects=tuple(objects)), str(
        msg.header.frame_id
    )


def tracked_frame_from_autoware_cdr(data: bytes) -> tuple[TrackedObjectFrame, str]:
    """:func:`tracked_frame_from_autoware` of a serialised ``TrackedObjects`` (little-endian
    plain CDR, what rmw_fastrtps sends), read with struct offsets instead of building rclpy
    objects: ~20 ms -> ~1.4 ms for 200 objects. ValueError when the bytes do not hold the message."""
    if data[:2] != cdr.CDR_LE_HEADER[:2]:
        raise ValueError("not little-endian plain CDR")
    buf = memoryview(data)[4:]
    pos = 0

    def align(n: int) -> None:
        nonlocal pos
        pos += -pos % n

    def take(fmt: str, size: int, alignment: int) -> tuple[Any, ...]:
        nonlocal pos
        align(alignment)
        if pos + size > len(buf):
            raise ValueError(f"TrackedObjects CDR ends at byte {len(buf)}, needs {pos + size}")
        out = struct.unpack_from(fmt, buf, pos)
        pos += size
        return out

    sec, nanosec, n_chars = take("<iII", 12, 4)
    if pos + n_chars > len(buf):
        raise ValueError("TrackedObjects CDR: frame_id runs past the message")
    frame_id = bytes(buf[pos : pos + max(0, n_chars - 1)]).decode("utf-8", "replace")
    pos += n_chars
    (count,) = take("<I", 4, 4)
    if count * 500 > len(buf):  # an object takes at least 500 bytes (its 3 covariances: 864)
        raise ValueError(f"TrackedObjects CDR: {count} objects do not fit {len(buf)} bytes")
    objects = []
    for _ in range(count):
        raw_id = take("<4s12x", 16, 1)[0]
        take("<f", 4, 4)  # existence_probability
        (n_class,) = take("<I", 4, 4)
        best_label, best_p = LABEL_UNKNOWN, -1.0
        for _k in range(n_class):
            label, prob = take("<B3xf", 8, 4)
            if prob > best_p:
                best_label, best_p = label, prob
        px, py, _pz, qx, qy, qz, qw = take("<7d", 56, 8)
        take("<288x", 288, 1)  # pose covariance
        vx, vy = take("<2d32x", 48, 8)  # twist linear x, y (z, angular skipped)
        take("<288x", 288, 1)
        (ax,) = take("<d40x", 48, 8)
        acc_cov = take("<36d", 288, 1)
        availability, _stationary = take("<BB", 2, 1)
        (shape_type,) = take("<B", 1, 1)
        (n_points,) = take("<I", 4, 4)
        if n_points * 12 > len(buf) - pos:
            raise ValueError(f"TrackedObjects CDR: a footprint of {n_points} points does not fit")
        pts = take(f"<{3 * n_points}f", 12 * n_points, 4) if n_points else ()
        dx, dy, _dz = take("<3d", 24, 8)
        if shape_type == SHAPE_POLYGON and (dx <= 0.0 or dy <= 0.0) and n_points:
            dx, dy = max(pts[0::3]) - min(pts[0::3]), max(pts[1::3]) - min(pts[1::3])
        heading = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        if availability == ORIENTATION_UNAVAILABLE:
            heading = math.nan
        elif availability == ORIENTATION_SIGN_UNKNOWN and vx < 0.0:
            heading = math.atan2(math.sin(heading + math.pi), math.cos(heading + math.pi))
        unset = ax == 0.0 and not any(acc_cov)
        objects.append(
            TrackedObject(
                object_id=int.from_bytes(raw_id, "big"),
                x_m=px,
                y_m=py,
                heading_rad=heading,
                speed_mps=math.hypot(vx, vy),
                accel_mps2=math.nan if unset else ax,
                length_m=float(dx),
                width_m=float(dy),
                object_class=_OBJ_CLASS_BY_LABEL.get(best_label, ObjectClass.UNKNOWN)
                if n_class
                else ObjectClass.UNKNOWN,
            )
        )
    return TrackedObjectFrame(stamp_s=float(sec) + float(nanosec) * 1e-9, objects=tuple(objects)), frame_id


# --- TrafficLightGroupArray in ----------------------------------------------------------


def _lit(elements: Sequence[Any]) -> list[Any]:
    return [e for e in elements if int(e.status) in (SOLID_ON, FLASHING) and int(e.color) != LIGHT_UNKNOWN]


def phase_of(elements: Sequence[Any]) -> PhaseState:
    """J2735 phase of a traffic light group's lamps (circles first, else any lit lamp).

    Solid green: protected movement allowed; solid amber: protected clearance (yellow); solid
    red: stop and remain; flashing red: stop then proceed; flashing amber: caution; nothing lit
    or only unknown lamps: unavailable.
    """
    lit = _lit(elements)
    circles = [e for e in lit if int(e.shape) == CIRCLE]
    chosen = circles or lit
    if not chosen:
        return PhaseState.UNAVAILABLE
    # a red lamp governs over others lit at once (red + green arrow: the arrow is a separate movement)
    colors = {int(e.color) for e in chosen}
    color = RED if RED in colors else AMBER if AMBER in colors else GREEN if GREEN in colors else WHITE
    flashing = any(int(e.status) == FLASHING and int(e.color) == color for e in chosen)
    if color == RED:
        return PhaseState.STOP_THEN_PROCEED if flashing else PhaseState.STOP_AND_REMAIN
    if color == AMBER:
        return PhaseState.CAUTION_CONFLICTING_TRAFFIC if flashing else PhaseState.PROTECTED_CLEARANCE
    if color == GREEN:
        return PhaseState.PROTECTED_MOVEMENT_ALLOWED
    return PhaseState.UNAVAILABLE


class TrafficLightSpat:
    """Autoware ``TrafficLightGroupArray`` -> one :class:`SpatSnapshot` per mapped intersection.

    Stateful because Autoware's message has no "time since the phase began": it is the time
    since the first message showing this phase after a different one (NaN until a change is
    seen, so the intention stage answers "no prediction" rather than guessing the yellow's age).
    The likely time to the phase's end comes from the group's ``predictions`` when present.
    """

    def __init__(self, imap: IntersectionMap) -> None:
        self.groups: Mapping[int, tuple[tuple[int, int], ...]] = imap.traffic_light_groups()
        self._since: dict[tuple[int, int], tuple[PhaseState, float]] = {}
        self.unknown_groups: set[int] = set()

    def reset(self) -> None:
        self._since.clear()

    def convert(self, msg: Any) -> list[SpatSnapshot]:
        stamp_s = time_from_msg(msg.stamp)
        by_intersection: dict[int, list[MovementState]] = {}
        for g in msg.traffic_light_groups:
            targets = self.groups.get(int(g.traffic_light_group_id))
            if not targets:
                self.unknown_groups.add(int(g.traffic_light_group_id))
                continue
            phase = phase_of(g.elements)
            remaining = self._time_to_change(g, phase, stamp_s)
            for intersection_id, signal_group in targets:
                key = (intersection_id, signal_group)
                prev = self._since.get(key)
                if prev is None:
                    self._since[key] = (phase, math.nan)  # start of this phase not seen
                elif prev[0] != phase or stamp_s < prev[1]:
                    self._since[key] = (phase, stamp_s)
                start = self._since[key][1]
                by_intersection.setdefault(intersection_id, []).append(
                    MovementState(
                        signal_group=signal_group,
                        phase=phase,
                        time_since_phase_start_s=stamp_s - start if math.isfinite(start) else math.nan,
                        likely_time_to_end_s=remaining,
                    )
                )
        return [
            SpatSnapshot(stamp_s=stamp_s, intersection_id=iid, movements=tuple(ms))
            for iid, ms in sorted(by_intersection.items())
        ]

    @staticmethod
    def _time_to_change(group: Any, phase: PhaseState, stamp_s: float) -> float:
        """Seconds until the first predicted state whose phase differs from ``phase``; NaN if none."""
        preds = sorted(getattr(group, "predictions", ()), key=lambda p: time_from_msg(p.predicted_stamp))
        for p in preds:
            t = time_from_msg(p.predicted_stamp)
            if t >= stamp_s and phase_of(p.simultaneous_elements) != phase:
                return t - stamp_s
        return math.nan


# --- test and replay helpers ----------------------------------------------------------------


def tracked_objects_to_msg(frame: TrackedObjectFrame, types: MessageTypes, frame_id: str = "map") -> Any:
    """An Autoware ``TrackedObjects`` of a core frame (what a tracker would publish; tests use it)."""
    objects = []
    for o in frame.objects:
        raw = (
            int(o.object_id).to_bytes(4, "big") + uuid.uuid5(UUID_NAMESPACE, f"track/{o.object_id}").bytes[4:]
        )
        label = {
            ObjectClass.CAR: LABEL_CAR,
            ObjectClass.TRUCK: LABEL_TRUCK,
            ObjectClass.MOTORCYCLE: LABEL_MOTORCYCLE,
        }
        acc_known = math.isfinite(o.accel_mps2)
        objects.append(
            types.TrackedObject(
                object_id=types.UUID(uuid=_uuid_field(types, raw)),
                existence_probability=1.0,
                classification=[
                    types.ObjectClassification(
                        label=label.get(o.object_class, LABEL_UNKNOWN), probability=1.0
                    )
                ],
                kinematics=types.TrackedObjectKinematics(
                    pose_with_covariance=types.PoseWithCovariance(
                        pose=_pose(types, o.x_m, o.y_m, o.heading_rad),
                        covariance=_covariance(types, (0.25, 0.25)),
                    ),
                    twist_with_covariance=types.TwistWithCovariance(
                        twist=types.Twist(
                            linear=types.Vector3(x=float(o.speed_mps), y=0.0, z=0.0),
                            angular=types.Vector3(x=0.0, y=0.0, z=0.0),
                        ),
                        covariance=_covariance(types, (0.25,)),
                    ),
                    acceleration_with_covariance=types.AccelWithCovariance(
                        accel=types.Accel(
                            linear=types.Vector3(x=float(o.accel_mps2) if acc_known else 0.0, y=0.0, z=0.0),
                            angular=types.Vector3(x=0.0, y=0.0, z=0.0),
                        ),
                        covariance=_covariance(types, (1.0,) if acc_known else ()),
                    ),
                    orientation_availability=ORIENTATION_AVAILABLE,
                    is_stationary=bool(o.speed_mps < 0.1),
                ),
                shape=types.Shape(
                    type=SHAPE_BOUNDING_BOX,
                    footprint=types.Polygon(points=[]),
                    dimensions=types.Vector3(x=float(o.length_m), y=float(o.width_m), z=1.5),
                ),
            )
        )
    return types.TrackedObjects(header=header_to_msg(frame.stamp_s, frame_id, types), objects=objects)


_COLOR_OF_PHASE = {
    PhaseState.PROTECTED_MOVEMENT_ALLOWED: (GREEN, SOLID_ON),
    PhaseState.PERMISSIVE_MOVEMENT_ALLOWED: (GREEN, SOLID_ON),
    PhaseState.PROTECTED_CLEARANCE: (AMBER, SOLID_ON),
    PhaseState.PERMISSIVE_CLEARANCE: (AMBER, SOLID_ON),
    PhaseState.STOP_AND_REMAIN: (RED, SOLID_ON),
    PhaseState.STOP_THEN_PROCEED: (RED, FLASHING),
    PhaseState.CAUTION_CONFLICTING_TRAFFIC: (AMBER, FLASHING),
}


def traffic_lights_to_msg(stamp_s: float, phases: Mapping[int, PhaseState], types: MessageTypes) -> Any:
    """A ``TrafficLightGroupArray`` with one circle lamp per group id (tests and replays)."""
    groups = []
    for gid, phase in sorted(phases.items()):
        color, status = _COLOR_OF_PHASE.get(phase, (LIGHT_UNKNOWN, LIGHT_UNKNOWN))
        groups.append(
            types.TrafficLightGroup(
                traffic_light_group_id=int(gid),
                elements=[
                    types.TrafficLightElement(color=color, shape=CIRCLE, status=status, confidence=1.0)
                ],
                predictions=[],
            )
        )
    return types.TrafficLightGroupArray(stamp=time_to_msg(stamp_s, types), traffic_light_groups=groups)
