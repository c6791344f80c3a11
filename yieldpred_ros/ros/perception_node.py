"""Perception input node: tracked objects + SPaT + map -> ApproachStateArray, one per frame.

A thin adapter over ``core.association.ApproachAssociator``. All logic runs on the message
stamps (data time), so a replay at any rate gives the same output. What it refuses to guess it
reports: stale SPaT (diagnostics condition; those vehicles carry phase UNAVAILABLE), vehicles on
no approach (``unassociated_ids`` and counts by reason), and malformed input -- non-finite
fields, stamps going backwards, SPaT for an intersection the map does not serve, floods of
objects, track ids churning -- which is dropped or trimmed and named on ``/diagnostics``.

Inputs may also be Autoware's (``tracked_objects_format`` / ``spat_format`` = ``autoware``):
``autoware_perception_msgs/TrackedObjects`` and ``TrafficLightGroupArray`` on the
``autoware_*_topic`` parameters, converted by :mod:`yieldpred_ros.conversions.autoware` (the
map's ``traffic_light_group_id`` of each approach says which signal group a light drives).
With ``map_file`` the node also publishes the map, latched, on ``intersection_map``, so CAVs
and the other nodes get it whatever its source. Frame ids are cross-checked: the tracker's
header, the map's and the ``frame_id`` parameter must agree, else a warning names all three.
"""

from __future__ import annotations

import functools
import math
import sys
import time
from collections import Counter, deque
from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.context import Context
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from yieldpred_ros import cdr, conversions
from yieldpred_ros.conversions import autoware as awc
from yieldpred_ros.core.acceleration import AccelerationEstimator
from yieldpred_ros.core.association import ApproachAssociator, AssociationConfig, reason_category
from yieldpred_ros.core.errors import ConfigError, YieldpredError
from yieldpred_ros.core.geometry import IntersectionMap
from yieldpred_ros.core.spat_history import SpatHistory
from yieldpred_ros.core.types import TrackedObjectFrame
from yieldpred_ros.ros import diagnostics as diag
from yieldpred_ros.ros import node_specs, qos, topics
from yieldpred_ros.ros.base_node import YieldpredNode
from yieldpred_ros.ros.input_guard import GuardConfig, InputGuard
from yieldpred_ros.ros.params import ParamGuard, Value

NODE_NAME = node_specs.PERCEPTION_NODE
SPECS = node_specs.PERCEPTION_SPECS

MAX_PENDING_FRAMES = 100
"""Frames held for their SPaT or the first map beyond this many are let go, the oldest first
(10 s of frames at 10 Hz; ``spat_wait_s`` and ``map_wait_s`` default to far less)."""

#: association reason categories that mean the input itself was malformed (WARN), as opposed to
#: a well-formed vehicle that is simply not on a served approach (counted, not warned about)
_MALFORMED_PREFIXES = ("non-finite", "negative", "non-positive", "invalid")



def association_config(values: Mapping[str, Value]) -> AssociationConfig:
    """AssociationConfig from the node parameters (raises ConfigError when inconsistent)."""
    return AssociationConfig(
        heading_tolerance_rad=math.radians(float(values["heading_tolerance_deg"])),
        lateral_margin_m=float(values["lateral_margin_m"]),
        tti_speed_floor_mps=float(values["tti_speed_floor_mps"]),
        tti_cap_s=float(values["tti_cap_s"]),
        max_leader_gap_m=float(values["max_leader_gap_m"]),
        beside_overlap_m=float(values["beside_overlap_m"]),
        spat_staleness_s=float(values["stale_spat_s"]),
    )


def _check(values: Mapping[str, Value]) -> str | None:
    try:
        association_config(values)
    except YieldpredError as exc:
        return str(exc)
    return None


_FORMATS = ("yieldpred", "autoware")


def input_format(values: Mapping[str, Value], name: str) -> str:
    """``tracked_objects_format`` / ``spat_format``, checked (ConfigError names the parameter)."""
    value = str(values[name])
    if value not in _FORMATS:
        raise ConfigError(f"parameter {name} must be 'yieldpred' or 'autoware', got {value!r}")
    return value


def load_map_file(path: str) -> IntersectionMap:
    """The map YAML (data.mapfile is imported lazily: it is only needed with ``map_file``)."""
    from yieldpred_ros.data.mapfile import load_map

    return load_map(path)


class PerceptionInputNode(YieldpredNode):
    """tracked_objects + spat + intersection_map -> approach_states (+ /diagnostics)."""

    def __init__(
        self,
        *,
        context: Context | None = None,
        parameter_overrides: Sequence[Parameter] | None = None,
        node_name: str = NODE_NAME,
    ) -> None:
        super().__init__(node_name, SPECS, context=context, parameter_overrides=parameter_overrides)
        values = self._values
        self._guard = InputGuard(self._guard_config(values))
        self._params = ParamGuard(self, SPECS, values, check=_check, apply=self._apply)
        self._config = association_config(values)
        self._associator: ApproachAssociator | None = None
        self._spat = SpatHistory()
        self._accel = AccelerationEstimator()
        # frames waiting for the SPaT of their instant: (frame, wall time of arrival)
        self._pending: deque[tuple[TrackedObjectFrame, float]] = deque()
        self.create_timer(0.05, self._drain_on_timer)
        objects_format = input_format(values, "tracked_objects_format")
        spat_format = input_format(values, "spat_format")
        self._traffic_lights: awc.TrafficLightSpat | None = None
        self._frame_ids_seen: tuple[str, str, str] | None = None
        self._tracker_frame_id: str | None = None
        if values["map_file"]:
            imap = load_map_file(str(values["map_file"]))
            # the map is published whatever its source, so CAVs (and rviz) always get it
            self._map_pub = self.create_publisher(
                self._types.IntersectionMap, topics.INTERSECTION_MAP, qos.MAP_QOS
            )
            self._map_pub.publish(conversions.map_to_msg(imap, self._types))
            self._set_map(imap, source=str(values["map_file"]))
        else:
            self._diag.condition("map", diag.WARN, "no intersection map received yet")

        def events_for(topic: str, hint: str) -> SubscriptionEventCallbacks:
            return SubscriptionEventCallbacks(
                incompatible_qos=functools.partial(self._on_incompatible_qos, topic, hint)
            )

        objects_hint = (
            "for a tracker publishing best effort (qos_profile_sensor_data) set "
            f"{NODE_NAME}.input_best_effort: true"
        )
        in_qos = (
            qos.TRACKED_OBJECTS_BEST_EFFORT_QOS if values["input_best_effort"] else qos.TRACKED_OBJECTS_QOS
        )
        self._pub = self.create_publisher(
            self._types.ApproachStateArray, topics.APPROACH_STATES, qos.APPROACH_STATES_QOS
        )
        if objects_format == "autoware":
            self._aw_types = awc.rclpy_namespace()
            self.create_subscription(
                self._aw_types.TrackedObjects,
                str(values["autoware_objects_topic"]),
                self._on_autoware_objects,
                in_qos,
                event_callbacks=events_for(str(values["autoware_objects_topic"]), objects_hint),
                raw=True,  # read in bulk by conversions.autoware.tracked_frame_from_autoware_cdr
            )
        else:
            self.create_subscription(
                self._types.TrackedObjectArray,
                topics.TRACKED_OBJECTS,
                self._on_tracked,
                in_qos,
                event_callbacks=events_for(topics.TRACKED_OBJECTS, objects_hint),
                raw=True,  # read in bulk by conversions.tracked_frame_from_cdr
            )
        if spat_format == "autoware":
            self.create_subscription(
                awc.rclpy_namespace().TrafficLightGroupArray,
                str(values["autoware_traffic_lights_topic"]),
                self._on_traffic_lights,
                qos.TRAFFIC_LIGHTS_QOS,
                event_callbacks=events_for(
                    str(values["autoware_traffic_lights_topic"]),
                    "the node subscribes best effort, volatile, keep last 10 (README: QoS)",
                ),
            )
        else:
            self.create_subscription(
                self._types.SignalPhaseAndTiming,
                topics.SPAT,
                self._on_spat,
                qos.SPAT_BEST_EFFORT_QOS if values["spat_best_effort"] else qos.SPAT_QOS,
                event_callbacks=events_for(
                    topics.SPAT,
                    "for a SPaT source publishing best effort or volatile set "
                    f"{NODE_NAME}.spat_best_effort: true (README: QoS)",
                ),
            )
        if not values["map_file"]:
            self.create_subscription(
                self._types.IntersectionMap,
                topics.INTERSECTION_MAP,
                self._on_map,
                qos.MAP_QOS,
                event_callbacks=events_for(
                    topics.INTERSECTION_MAP,
                    "the node subscribes reliable, transient local: publish the map latched",
                ),
            )

    # -- parameters -------------------------------------------------------------------------

    @staticmethod
    def _guard_config(values: Mapping[str, Value]) -> GuardConfig:
        return GuardConfig(
            max_objects=int(values["max_objects"]),
            reset_backjump_s=float(values["reset_backjump_s"]),
            max_future_s=float(values["max_future_s"]),
            max_jump_s=float(values["max_jump_s"]),
            confirm_frames=int(values["confirm_frames"]),
            max_speed_mps=float(values["max_speed_mps"]),
            max_accel_mps2=float(values["max_accel_mps2"]),
            max_length_m=float(values["max_length_m"]),
            max_width_m=float(values["max_width_m"]),
        )

    def _apply(self, values: Mapping[str, Value]) -> None:
        self._config = association_config(values)
        self._guard.config = self._guard_config(values)
        if self._associator is not None:
            self._associator = ApproachAssociator(self._associator.map, self._config)
        self._check_frame_ids(str(values["frame_id"]))  # a new frame_id is checked at once

    # -- inputs -----------------------------------------------------------------------------

    def _set_map(self, imap: IntersectionMap, source: str) -> None:
        self._associator = ApproachAssociator(imap, self._config)
        self._traffic_lights = awc.TrafficLightSpat(imap)
        self._diag.condition("map", diag.OK)
        self._diag.gauge(
            "map",
            f"{len(imap.approaches)} approaches, intersections {list(imap.intersection_ids)} ({source})",
        )
        self._check_frame_ids()
        self._drain()  # frames that waited for the first map

    def _check_frame_ids(self, frame_param: str | None = None) -> None:
        """Warn (once per combination, and as a /diagnostics condition) when the tracker's
        header, the map and the frame_id parameter name different frames."""
        param = frame_param if frame_param is not None else str(self._params.values["frame_id"])
        map_frame = self._associator.map.frame_id if self._associator is not None else param
        tracker = self._tracker_frame_id if self._tracker_frame_id is not None else param
        seen = (tracker, map_frame, param)
        if seen == self._frame_ids_seen:
            return
        self._frame_ids_seen = seen
        if len(set(seen)) == 1:
            self._diag.condition("frame_id", diag.OK)
            return
        text = (
            f"frame ids disagree: tracked objects say {tracker!r}, the map {map_frame!r}, "
            f"parameter frame_id {param!r}; positions are used as if all were {param!r}"
        )
        self._diag.condition("frame_id", diag.WARN, text)
        self.get_logger().warning(text)  # type: ignore[no-untyped-call]

    def _note_tracker_frame(self, frame_id: str) -> None:
        if frame_id != self._tracker_frame_id:
            self._tracker_frame_id = frame_id
            self._check_frame_ids()

    @diag.guarded
    def _on_map(self, msg: Any) -> None:
        self._diag.tick(topics.INTERSECTION_MAP)
        try:
            imap = conversions.map_from_msg(msg)
        except (YieldpredError, ValueError) as exc:
            self._diag.issue("bad map", str(exc), level=diag.ERROR)
            return
        self._set_map(imap, source="topic")

    @diag.guarded
    def _on_spat(self, msg: Any) -> None:
        self._diag.tick(topics.SPAT)
        try:
            snap = conversions.spat_from_msg(msg)
        except (YieldpredError, ValueError) as exc:
            self._diag.issue("undecodable spat", str(exc))
            return
        self._take_spat(snap)

    def _take_spat(self, snap: Any) -> None:
        served = self._associator.map.intersection_ids if self._associator is not None else ()
        use, findings = self._guard.check_spat(snap, served, self._node_now_s())
        for f in findings:
            self._diag.issue(f.category, f.detail, level=f.level)
        if use:
            self._spat.add(snap)
            self._drain()

    def _node_now_s(self) -> float:
        """This node's clock [s]: wall time, or /clock with use_sim_time (0 until it ticks)."""
        return float(self.get_clock().now().nanoseconds) / 1e9

    def _tracked_frame(self, data: bytes) -> TrackedObjectFrame:
        """The frame in serialised TrackedObjectArray ``data``: read in bulk when it is plain
        little-endian CDR (what rmw_fastrtps sends), else through rclpy."""
        if cdr.is_plain_le(data):
            self._note_tracker_frame(conversions.header_frame_id_from_cdr(data))
            return conversions.tracked_frame_from_cdr(data)
        msg = deserialize_message(data, self._types.TrackedObjectArray)
        self._note_tracker_frame(str(msg.header.frame_id))
        return conversions.tracked_frame_from_msg(msg)

    @diag.guarded
    def _on_tracked(self, data: bytes) -> None:
        self._diag.tick(topics.TRACKED_OBJECTS)
        try:
            frame = self._tracked_frame(data)
        except (YieldpredError, ValueError) as exc:
            self._diag.issue("undecodable tracked objects", str(exc))
            return
        self._input_age(topics.TRACKED_OBJECTS, frame.stamp_s)
        self._take_frame(frame)

    @diag.guarded
    def _on_autoware_objects(self, data: bytes) -> None:
        self._diag.tick("autoware tracked objects")
        try:
            if cdr.is_plain_le(data):
                frame, frame_id = awc.tracked_frame_from_autoware_cdr(data)
            else:
                msg = deserialize_message(data, self._aw_types.TrackedObjects)
                frame, frame_id = awc.tracked_frame_from_autoware(msg)
        except (YieldpredError, ValueError) as exc:
            self._diag.issue("undecodable tracked objects", str(exc))
            return
        self._note_tracker_frame(frame_id)
        self._input_age("autoware tracked objects", frame.stamp_s)
        self._take_frame(frame)

    @diag.guarded
    def _on_traffic_lights(self, msg: Any) -> None:
        self._diag.tick("autoware traffic lights")
        if self._traffic_lights is None:
            return
        for snap in self._traffic_lights.convert(msg):
            self._take_spat(snap)
        if self._traffic_lights.unknown_groups:
            self._diag.gauge(
                "traffic light groups not in the map", str(sorted(self._traffic_lights.unknown_groups)[:10])
            )

    def _take_frame(self, frame: TrackedObjectFrame) -> None:
        verdict = self._guard.check_frame(frame, self._node_now_s())
        for f in verdict.findings:
            count = verdict.implausible if f.category == "implausible object" else 1
            self._diag.issue(f.category, f.detail, level=f.level, count=count)
        if verdict.reset:  # a confirmed restart: every time-keyed state starts again
            self._spat.reset()
            self._accel.reset()
            self._pending.clear()
            if self._traffic_lights is not None:
                self._traffic_lights.reset()
        if verdict.frame is None:
            return
        # before the first map a frame waits (map_wait_s) rather than being lost: a latched map
        # and the first frame published together can arrive in either order
        self._pending.append((verdict.frame, time.monotonic()))
        self._drain()

    @diag.guarded
    def _drain_on_timer(self) -> None:
        self._drain()

    def _drain(self) -> None:
        """Associate waiting frames in order, each once the SPaT of its instant is here (SPaT
        and frames travel on separate topics and can be processed out of order) or once it has
        waited ``spat_wait_s``; a late SPaT then counts as stale for that frame, as it would."""
        if self._associator is None:
            self._drop_unmapped()
            return
        wait_s = float(self._params.values["spat_wait_s"])
        while self._pending:
            frame, arrived = self._pending[0]
            ready = (
                self._spat.covers(frame.stamp_s, self._served())
                or time.monotonic() - arrived >= wait_s
                or len(self._pending) > MAX_PENDING_FRAMES
            )
            if not ready:
                return
            self._pending.popleft()
            self._associate(frame)

    def _drop_unmapped(self) -> None:
        """Frames that have waited ``map_wait_s`` for the first map (or beyond
        ``MAX_PENDING_FRAMES``) are dropped, counted on /diagnostics."""
        wait_s = float(self._params.values["map_wait_s"])
        now = time.monotonic()
        dropped = 0
        while self._pending and (
            now - self._pending[0][1] >= wait_s or len(self._pending) > MAX_PENDING_FRAMES
        ):
            self._pending.popleft()
            dropped += 1
        if dropped:
            self._diag.issue(
                "no map",
                f"tracked objects dropped: no intersection map within map_wait_s {wait_s:g} s",
                count=dropped,
            )

    def _served(self) -> tuple[int, ...]:
        return self._associator.map.intersection_ids if self._associator is not None else ()

    def _associate(self, frame: TrackedObjectFrame) -> None:
        t0 = time.perf_counter()
        if self._associator is None:
            return
        frame = self._accel.fill(frame)  # trackers without acceleration
        self._diag.gauge("objects with estimated acceleration", self._accel.last_estimated)
        assoc = self._associator.associate_columns(frame, self._spat.at(frame.stamp_s))
        out = conversions.approach_states_to_cdr(
            frame.stamp_s, assoc.columns, assoc.unassociated_ids, str(self._params.values["frame_id"])
        )
        self._pub.publish(out)
        self._report(assoc, len(frame.objects))
        self._diag.cycle("association", time.perf_counter() - t0)

    def _report(self, assoc: Any, n_objects: int) -> None:
        d = self._diag
        d.gauge("objects in last frame", n_objects)
        d.gauge("vehicles tracked", len(assoc))
        d.gauge("unassociated objects", len(assoc.unassociated_ids))
        by_reason = Counter(reason_category(r) for r in assoc.reasons.values())
        d.gauge("unassociated by reason", ", ".join(f"{k}: {v}" for k, v in sorted(by_reason.items())) or "-")
        for category, count in by_reason.items():
            if category.startswith(_MALFORMED_PREFIXES):
                example = next(
                    f"object {i}: {r}" for i, r in assoc.reasons.items() if reason_category(r) == category
                )
                d.issue(f"malformed object: {category}", example, count=count)
        if assoc.duplicate_ids:
            d.issue(
                "duplicate object ids",
                f"ids {sorted(set(assoc.duplicate_ids))[:10]} listed twice",
                count=len(assoc.duplicate_ids),
            )
        if assoc.stale_spat:
            d.condition(
                "stale_spat", diag.WARN, f"SPaT missing or stale for intersections {list(assoc.stale_spat)}"
            )
        else:
            d.condition("stale_spat", diag.OK)

    @diag.guarded
    def _on_incompatible_qos(self, topic: str, hint: str, info: Any) -> None:
        self._diag.issue(
            "incompatible qos",
            f"topic {self.resolve_topic_name(topic)}: a publisher's QoS does not match ours (policy "
            f"{getattr(info, 'last_policy_kind', '?')}); {hint}",
            level=diag.ERROR,
        )


def main(argv: Sequence[str] | None = None) -> int:
    from yieldpred_ros.ros.runner import node_main

    return node_main(PerceptionInputNode, argv)


if __name__ == "__main__":
    sys.exit(main())
