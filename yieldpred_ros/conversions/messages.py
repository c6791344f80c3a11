"""Core types <-> ``yieldpred_msgs`` messages (the message half of ``conversions``).

It imports neither rclpy nor any message package: callers hand it a :class:`MessageTypes`
namespace, built from rclpy's generated classes (:func:`rclpy_namespace`, used by the nodes)
or from a rosbags typestore (:func:`typestore_namespace`, used for bags). Both kinds of class
take every field as a keyword, so one set of functions serves live topics and bag files.
"""


from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from yieldpred_ros.core.geometry import Approach, GeoReference, IntersectionMap
from yieldpred_ros.core.types import (
    ApproachState,
    Intention,
    IntentionEstimate,
    IntentionSource,
    MovementState,
    ObjectClass,
    PhaseState,
    PredictedTrajectory,
    SpatSnapshot,
    TrackedObject,
    TrackedObjectFrame,
)

_YP = "yieldpred_msgs/msg/"
_TYPE_NAMES: dict[str, str] = {
    "TrackedObject": _YP + "TrackedObject",
    "TrackedObjectArray": _YP + "TrackedObjectArray",
    "MovementState": _YP + "MovementState",
    "SignalPhaseAndTiming": _YP + "SignalPhaseAndTiming",
    "Approach": _YP + "Approach",
    "GeoReference": _YP + "GeoReference",
    "IntersectionMap": _YP + "IntersectionMap",
    "ApproachState": _YP + "ApproachState",
    "ApproachStateArray": _YP + "ApproachStateArray",
    "Intention": _YP + "Intention",
    "IntentionArray": _YP + "IntentionArray",
    "TrajectoryPoint": _YP + "TrajectoryPoint",
    "PredictedTrajectory": _YP + "PredictedTrajectory",
    "PredictedTrajectoryArray": _YP + "PredictedTrajectoryArray",
    "RedLightWarning": _YP + "RedLightWarning",
    "AllRedAdvice": _YP + "AllRedAdvice",
    "RedLightWarningArray": _YP + "RedLightWarningArray",
    "Header": "std_msgs/msg/Header",
    "Point": "geometry_msgs/msg/Point",
    "Time": "builtin_interfaces/msg/Time",
}


@dataclass(frozen=True)
class MessageTypes:
    """Message classes by short name, plus how this backend wants integer arrays."""

    classes: dict[str, Any]
    numpy_arrays: bool  # rosbags wants numpy arrays for primitive sequences, rclpy lists

    def __getattr__(self, name: str) -> Any:
        try:
            return self.classes[name]
        except KeyError:
            raise AttributeError(name) from None

    def uint32_array(self, values: Iterable[int]) -> Any:
        ints = [int(v) for v in values]
        return np.array(ints, dtype=np.uint32) if self.numpy_arrays else ints


def rclpy_namespace() -> MessageTypes:
    """Classes generated for rclpy (imported here lazily: only the ROS layer calls this)."""
    import importlib

    classes: dict[str, Any] = {}
    for short, full in _TYPE_NAMES.items():
        pkg, _, name = full.split("/")
        classes[short] = getattr(importlib.import_module(f"{pkg}.msg"), name)
    return MessageTypes(classes, numpy_arrays=False)


def typestore_namespace(store: Any) -> MessageTypes:
    """Classes of a rosbags typestore that has yieldpred_msgs registered."""
    return MessageTypes({short: store.types[full] for short, full in _TYPE_NAMES.items()}, numpy_arrays=True)


# --- time and header ------------------------------------------------------------------


def stamp_parts(stamp_s: float) -> tuple[int, int]:
    """Seconds to builtin_interfaces/Time's (sec, nanosec), rounded to the microsecond: the one
    rounding of every stamp written (rclpy messages, CDR bytes, markers).

    An epoch-sized double carries ~0.2 us of noise; rounding keeps 0.1 s frames exact.
    """
    sec, rem = divmod(round(stamp_s * 1e6), 1_000_000)
    return int(sec), int(rem) * 1000


def time_to_msg(stamp_s: float, types: MessageTypes) -> Any:
    """Seconds to builtin_interfaces/Time (``stamp_parts``)."""
    sec, nanosec = stamp_parts(stamp_s)
    return types.Time(sec=sec, nanosec=nanosec)


def time_from_msg(msg: Any) -> float:
    return float(msg.sec) + float(msg.nanosec) * 1e-9


def header_to_msg(stamp_s: float, frame_id: str, types: MessageTypes) -> Any:
    return types.Header(stamp=time_to_msg(stamp_s, types), frame_id=frame_id)


def _point(types: MessageTypes, x: float, y: float) -> Any:
    return types.Point(x=float(x), y=float(y), z=0.0)


def _u8(v: int) -> int:
    return max(0, min(255, int(v)))


def _u32(v: int) -> int:
    return max(0, min(2**32 - 1, int(v)))


# --- tracked objects ------------------------------------------------------------------


def tracked_frame_to_msg(frame: TrackedObjectFrame, types: MessageTypes, frame_id: str = "map") -> Any:
    objects = [
        types.TrackedObject(
            id=_u32(o.object_id),
            object_class=_u8(int(o.object_class)),
            position=_point(types, o.x_m, o.y_m),
            heading=float(o.heading_rad),
            speed=float(o.speed_mps),
            acceleration=float(o.accel_mps2),
            length=float(o.length_m),
            width=float(o.width_m),
            lane_hint=_u8(o.lane_hint),
        )
        for o in frame.objects
    ]
    return types.TrackedObjectArray(header=header_to_msg(frame.stamp_s, frame_id, types), objects=objects)


def _object_class(value: int) -> ObjectClass:
    try:
        return ObjectClass(int(value))
    except ValueError:
        return ObjectClass.UNKNOWN


def tracked_frame_from_msg(msg: Any) -> TrackedObjectFrame:
    return TrackedObjectFrame(
        stamp_s=time_from_msg(msg.header.stamp),
        objects=tuple(
            TrackedObject(
                object_id=int(o.id),
                x_m=float(o.position.x),
                y_m=float(o.position.y),
                heading_rad=float(o.heading),
                speed_mps=float(o.speed),
                accel_mps2=float(o.acceleration),
                length_m=float(o.length),
                width_m=float(o.width),
                object_class=_object_class(o.object_class),
                lane_hint=int(o.lane_hint),
            )
            for o in msg.objects
        ),
    )


# --- SPaT -----------------------------------------------------------------------------


def _phase(value: int) -> PhaseState:
    try:
        return PhaseState(int(value))
    except ValueError:
        return PhaseState.UNAVAILABLE


def spat_to_msg(snapshot: SpatSnapshot, types: MessageTypes, frame_id: str = "map") -> Any:
    movements = [
        types.MovementState(
            signal_group=_u8(m.signal_group),
            phase_state=_u8(int(m.phase)),
            time_since_phase_start=float(m.time_since_phase_start_s),
            min_time_to_end=float(m.min_time_to_end_s),
            likely_time_to_end=float(m.likely_time_to_end_s),
        )
        for m in snapshot.movements
    ]
    return types.SignalPhaseAndTiming(
        header=header_to_msg(snapshot.stamp_s, frame_id, types),
        intersection_id=int(snapshot.intersection_id),
        movements=movements,
    )


def spat_from_msg(msg: Any) -> SpatSnapshot:
    return SpatSnapshot(
        stamp_s=time_from_msg(msg.header.stamp),
        intersection_id=int(msg.intersection_id),
        movements=tuple(
            MovementState(
                signal_group=int(m.signal_group),
                phase=_phase(m.phase_state),
                time_since_phase_start_s=float(m.time_since_phase_start),
                min_time_to_end_s=float(m.min_time_to_end),
                likely_time_to_end_s=float(m.likely_time_to_end),
            )
            for m in msg.movements
        ),
    )


# --- map ------------------------------------------------------------------------------


def map_to_msg(imap: IntersectionMap, types: MessageTypes, stamp_s: float = 0.0) -> Any:
    approaches = [
        types.Approach(
            intersection_id=int(a.intersection_id),
            direction=_u8(a.direction),
            movement=_u8(a.movement),
            signal_group=_u8(a.signal_group),
            stop_bar_start=_point(types, *a.stop_bar[0]),
            stop_bar_end=_point(types, *a.stop_bar[1]),
            speed_limit=float(a.speed_limit_mps),
            upstream_length=float(a.upstream_length_m),
            downstream_length=float(a.downstream_length_m),
            travel_heading=math.nan if a.travel_heading_rad is None else float(a.travel_heading_rad),
            lane_count=_u8(a.lane_count),
            lane_width=float(a.lane_width_m),
            traffic_light_group_id=int(a.traffic_light_group_id),
        )
        for a in imap.approaches
    ]
    return types.IntersectionMap(
        header=header_to_msg(stamp_s, imap.frame_id, types),
        geo_reference=_geo_to_msg(imap.geo_reference, types),
        approaches=approaches,
    )


def _geo_to_msg(geo: GeoReference | None, types: MessageTypes) -> Any:
    if geo is None:
        nan = math.nan
        return types.GeoReference(valid=False, latitude=nan, longitude=nan, altitude=nan, yaw=nan)
    return types.GeoReference(
        valid=True,
        latitude=float(geo.latitude_deg),
        longitude=float(geo.longitude_deg),
        altitude=float(geo.altitude_m),
        yaw=float(geo.yaw_rad),
    )


def _geo_from_msg(msg: Any) -> GeoReference | None:
    if not bool(msg.valid):
        return None
    return GeoReference(
        latitude_deg=float(msg.latitude),
        longitude_deg=float(msg.longitude),
        altitude_m=float(msg.altitude),
        yaw_rad=float(msg.yaw),
    )


def map_from_msg(msg: Any) -> IntersectionMap:
    """Map from its message (raises MapError, via Approach, on degenerate geometry)."""
    return IntersectionMap(
        approaches=tuple(
            Approach(
                intersection_id=int(a.intersection_id),
                direction=int(a.direction),
                movement=int(a.movement),
                signal_group=int(a.signal_group),
                stop_bar=(
                    (float(a.stop_bar_start.x), float(a.stop_bar_start.y)),
                    (float(a.stop_bar_end.x), float(a.stop_bar_end.y)),
                ),
                speed_limit_mps=float(a.speed_limit),
                upstream_length_m=float(a.upstream_length),
                downstream_length_m=float(a.downstream_length),
                travel_heading_rad=float(a.travel_heading) if math.isfinite(a.travel_heading) else None,
                lane_count=int(a.lane_count),
                lane_width_m=round(float(a.lane_width), 4),  # float32 on the wire
                # absent from maps recorded before these fields existed (read with the bag's definition)
                traffic_light_group_id=int(getattr(a, "traffic_light_group_id", 0)),
            )
            for a in msg.approaches
        ),
        frame_id=str(msg.header.frame_id) or "map",
        geo_reference=_geo_from_msg(msg.geo_reference) if hasattr(msg, "geo_reference") else None,
    )


# --- approach states ------------------------------------------------------------------


def _approach_state_msg(s: ApproachState, types: MessageTypes) -> Any:
    return types.ApproachState(
        vehicle_id=_u32(s.vehicle_id),
        intersection_id=int(s.intersection_id),
        direction=_u8(s.direction),
        movement=_u8(s.movement),
        lane=_u8(s.lane),
        position=_point(types, s.x_m, s.y_m),
        distance_to_stop_bar=float(s.distance_to_stop_bar_m),
        lateral_offset=float(s.lateral_offset_m),
        speed=float(s.speed_mps),
        acceleration=float(s.accel_mps2),
        heading_relative=float(s.heading_rel_rad),
        length=float(s.length_m),
        has_leader=s.leader_id >= 0,
        leader_id=_u32(s.leader_id) if s.leader_id >= 0 else 0,
        gap=float(s.gap_m),
        leader_speed=float(s.leader_speed_mps),
        relative_speed=float(s.relative_speed_mps),
        signal_group=_u8(s.signal_group),
        phase_state=_u8(int(s.phase)),
        phase_elapsed=float(s.phase_elapsed_s),
        phase_remaining=float(s.phase_remaining_s),
        in_yellow=s.phase.is_yellow,
        yellow_elapsed=float(s.yellow_elapsed_s),
        yellow_remaining=float(s.yellow_remaining_s),
        time_to_intersection=float(s.time_to_intersection_s),
        speed_limit=float(s.speed_limit_mps),
    )


def approach_states_to_msg(
    stamp_s: float,
    states: Sequence[ApproachState],
    types: MessageTypes,
    unassociated_ids: Sequence[int] = (),
    frame_id: str = "map",
) -> Any:
    return types.ApproachStateArray(
        header=header_to_msg(stamp_s, frame_id, types),
        states=[_approach_state_msg(s, types) for s in states],
        unassociated_ids=types.uint32_array(_u32(i) for i in unassociated_ids),
    )


def approach_states_from_msg(msg: Any) -> tuple[float, list[ApproachState]]:
    stamp_s = time_from_msg(msg.header.stamp)
    states = [
        ApproachState(
            stamp_s=stamp_s,
            vehicle_id=int(m.vehicle_id),
            intersection_id=int(m.intersection_id),
            direction=int(m.direction),
            movement=int(m.movement),
            lane=int(m.lane),
            x_m=float(m.position.x),
            y_m=float(m.position.y),
            distance_to_stop_bar_m=float(m.distance_to_stop_bar),
            lateral_offset_m=float(m.lateral_offset),
            speed_mps=float(m.speed),
            accel_mps2=float(m.acceleration),
            heading_rel_rad=float(m.heading_relative),
            length_m=float(m.length),
            leader_id=int(m.leader_id) if m.has_leader else -1,
            gap_m=float(m.gap),
            leader_speed_mps=float(m.leader_speed),
            relative_speed_mps=float(m.relative_speed),
            signal_group=int(m.signal_group),
            phase=_phase(m.phase_state),
            phase_elapsed_s=float(m.phase_elapsed),
            phase_remaining_s=float(m.phase_remaining),
            yellow_elapsed_s=float(m.yellow_elapsed),
            yellow_remaining_s=float(m.yellow_remaining),
            time_to_intersection_s=float(m.time_to_intersection),
            speed_limit_mps=float(m.speed_limit),
        )
        for m in msg.states
    ]
    return stamp_s, states


# --- intentions -----------------------------------------------------------------------


def intentions_to_msg(
    stamp_s: float,
    estimates: Sequence[IntentionEstimate],
    types: MessageTypes,
    model_version: str = "",
    frame_id: str = "map",
) -> Any:
    items = [
        types.Intention(
            vehicle_id=_u32(e.vehicle_id),
            most_likely=_u8(int(e.most_likely)),
            p_pass=float(e.p_pass),
            p_stop=float(e.p_stop),
            source=_u8(int(e.source)),
            reason=str(e.reason),
            yellow_elapsed=float(e.yellow_elapsed_s),
            time_to_intersection=float(e.time_to_intersection_s),
            relative_speed=float(e.relative_speed_mps),
            speed=float(e.speed_mps),
            acceleration=float(e.accel_mps2),
        )
        for e in estimates
    ]
    return types.IntentionArray(
        header=header_to_msg(stamp_s, frame_id, types), model_version=model_version, intentions=items
    )


def intentions_from_msg(msg: Any) -> tuple[float, str, list[IntentionEstimate]]:
    stamp_s = time_from_msg(msg.header.stamp)
    out = []
    for m in msg.intentions:
        try:
            source = IntentionSource(int(m.source))
        except ValueError:
            source = IntentionSource.NONE
        out.append(
            IntentionEstimate(
                vehicle_id=int(m.vehicle_id),
                stamp_s=stamp_s,
                p_pass=float(m.p_pass),
                p_stop=float(m.p_stop),
                source=source,
                reason=str(m.reason),
                yellow_elapsed_s=float(m.yellow_elapsed),
                time_to_intersection_s=float(m.time_to_intersection),
                relative_speed_mps=float(m.relative_speed),
                speed_mps=float(m.speed),
                accel_mps2=float(m.acceleration),
            )
        )
    return stamp_s, str(msg.model_version), out


# --- predicted trajectories -----------------------------------------------------------


def _trajectory_msg(p: PredictedTrajectory, types: MessageTypes) -> Any:
    n = len(p.t_s)
    cov = _cov_terms(p, n)
    points = [
        types.TrajectoryPoint(
            t=float(p.t_s[k]),
            x=float(p.x_m[k]),
            y=float(p.y_m[k]),
            distance_to_stop_bar=float(p.distance_to_stop_bar_m[k]),
            speed=float(p.speed_mps[k]),
            acceleration=float(p.accel_mps2[k]),
            heading=float(p.heading_rad[k]),
            position_covariance_xx=cov[k][0],
            position_covariance_xy=cov[k][1],
            position_covariance_yy=cov[k][2],
        )
        for k in range(n)
    ]
    return types.PredictedTrajectory(
        vehicle_id=_u32(p.vehicle_id),
        mode=_u8(int(p.mode)),
        probability=float(p.probability),
        driver_lambda=float(p.driver_lambda),
        time_step=float(p.dt_s),
        fallback=bool(p.fallback),
        status=str(p.status),
        points=points,
    )


def _cov_terms(p: PredictedTrajectory, n: int) -> list[list[float]]:
    """(xx, xy, yy) per point as Python floats (NaN without a covariance), in one conversion."""
    if p.position_cov is None or len(p.position_cov) != n:
        return [[math.nan] * 3] * n
    c = np.asarray(p.position_cov, dtype=np.float64).reshape(n, 4)
    terms: list[list[float]] = c[:, [0, 1, 3]].tolist()
    return terms


def trajectories_to_msg(
    stamp_s: float, predictions: Sequence[PredictedTrajectory], types: MessageTypes, frame_id: str = "map"
) -> Any:
    return types.PredictedTrajectoryArray(
        header=header_to_msg(stamp_s, frame_id, types),
        trajectories=[_trajectory_msg(p, types) for p in predictions],
    )


def trajectories_from_msg(msg: Any) -> tuple[float, list[PredictedTrajectory]]:
    stamp_s = time_from_msg(msg.header.stamp)
    out = []
    for m in msg.trajectories:
        cols = np.array(
            [
                [
                    pt.t, pt.x, pt.y, pt.distance_to_stop_bar, pt.speed, pt.acceleration, pt.heading,
                    pt.position_covariance_xx, pt.position_covariance_xy, pt.position_covariance_yy,
                ]
                for pt in m.points
            ],
            dtype=np.float64,
        ).reshape(-1, 10)  # fmt: skip
        cov = None
        if len(cols) and np.isfinite(cols[:, 7:10]).all():
            cov = cols[:, [7, 8, 8, 9]].reshape(-1, 2, 2).copy()
        try:
            mode = Intention(int(m.mode))
        except ValueError:
            mode = Intention.UNKNOWN
        out.append(
            PredictedTrajectory(
                vehicle_id=int(m.vehicle_id),
                stamp_s=stamp_s,
                mode=mode,
                probability=float(m.probability),
                driver_lambda=float(m.driver_lambda),
                dt_s=float(m.time_step),
                t_s=cols[:, 0].copy(),
                x_m=cols[:, 1].copy(),
                y_m=cols[:, 2].copy(),
                distance_to_stop_bar_m=cols[:, 3].copy(),
                speed_mps=cols[:, 4].copy(),
                accel_mps2=cols[:, 5].copy(),
                heading_rad=cols[:, 6].copy(),
                fallback=bool(m.fallback),
                status=str(m.status),
                position_cov=cov,
            )
        )
    return stamp_s, out


# --- red-light-running warnings (issue 15) ------------------------------------------------


def red_light_warnings_to_msg(
    stamp_s: float,
    warnings: Sequence[Any],
    advice: Sequence[Any],
    types: MessageTypes,
    frame_id: str = "map",
    model_version: str = "",
) -> Any:
    """``core.red_light`` warnings and all-red advice -> RedLightWarningArray."""
    return types.RedLightWarningArray(
        header=header_to_msg(stamp_s, frame_id, types),
        model_version=model_version,
        warnings=[
            types.RedLightWarning(
                intersection_id=max(0, min(65535, int(w.intersection_id))),
                direction=_u8(w.direction),
                movement=_u8(w.movement),
                signal_group=_u8(w.signal_group),
                vehicle_id=_u32(w.vehicle_id),
                probability=float(w.probability),
                predicted_crossing_time=time_to_msg(
                    w.crossing_s if math.isfinite(w.crossing_s) else 0.0, types
                ),
                predicted_crossing_speed=float(w.crossing_speed_mps),
                distance_to_stop_bar=float(w.distance_to_stop_bar_m),
                warning_time=time_to_msg(w.warning_s, types),
            )
            for w in warnings
        ],
        all_red=[
            types.AllRedAdvice(
                intersection_id=max(0, min(65535, int(a.intersection_id))),
                extension_advised=bool(a.extension_advised),
                advised_duration=float(a.duration_s),
                vehicle_ids=types.uint32_array(a.vehicle_ids),
            )
            for a in advice
        ],
    )
