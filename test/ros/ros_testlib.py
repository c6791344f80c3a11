"""Shared helpers for the ROS tests: a probe node that publishes and collects, and test traffic.

One helper instead of copy-pasted wait/spin blocks: ``with Probe() as p`` gives a node on its
own context and executor; ``p.collect(...)`` subscribes and stores what arrives, ``p.wait(...)``
spins until a predicate holds (or fails the test with what it saw).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from yieldpred_ros import conversions
from yieldpred_ros.core.geometry import Approach, IntersectionMap
from yieldpred_ros.core.types import (
    Direction,
    Movement,
    MovementState,
    PhaseState,
    SpatSnapshot,
    TrackedObject,
    TrackedObjectFrame,
)

#: one intersection (id 1), eastbound through approach with its stop bar on x = 0
MAP = IntersectionMap(
    (
        Approach(1, Direction.EB, Movement.THROUGH, ((0.0, 5.4), (0.0, -5.4)), 15.6, upstream_length_m=200.0),
        Approach(1, Direction.NB, Movement.THROUGH, ((5.4, -20.0), (-5.4, -20.0)), 15.6),
    )
)


def traffic(stamp_s: float, n: int, *, id_offset: int = 0, speed: float = 12.0) -> TrackedObjectFrame:
    """``n`` cars eastbound, 7 m apart upstream of the bar, spread over three lanes."""
    objects = []
    for k in range(n):
        lane = k % 3
        x = -10.0 - 7.0 * (k // 3)
        objects.append(
            TrackedObject(
                object_id=id_offset + k + 1,
                x_m=x,
                y_m=3.6 - 3.6 * lane,
                heading_rad=0.0,
                speed_mps=speed,
                accel_mps2=0.0,
                length_m=4.5,
                width_m=1.8,
            )
        )
    return TrackedObjectFrame(stamp_s=stamp_s, objects=tuple(objects))


def spat(
    stamp_s: float, intersection_id: int = 1, phase: PhaseState = PhaseState.PROTECTED_CLEARANCE
) -> SpatSnapshot:
    return SpatSnapshot(
        stamp_s=stamp_s,
        intersection_id=intersection_id,
        movements=(
            MovementState(11, phase, 1.0, 2.5, 2.5),
            MovementState(21, PhaseState.STOP_AND_REMAIN, 10.0, math.nan, 20.0),
        ),
    )


class Probe:
    """A test-side node on its own rclpy context, with helpers to publish, collect and wait."""

    def __init__(self, name: str = "test_probe", namespace: str = "") -> None:
        self.name = name
        self.namespace = namespace

    def __enter__(self) -> Probe:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(self.name, namespace=self.namespace or None, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.types = conversions.rclpy_namespace()
        self.received: dict[str, list[Any]] = {}
        return self

    def __exit__(self, *exc: object) -> None:
        from rclpy.utilities import try_shutdown

        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        try_shutdown(context=self.context)

    def publisher(self, msg_type: Any, topic: str, qos: Any) -> Any:
        return self.node.create_publisher(msg_type, topic, qos)

    def collect(self, msg_type: Any, topic: str, qos: Any, *, raw: bool = False) -> list[Any]:
        box = self.received.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic, box.append, qos, raw=raw)
        return box

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def wait(self, predicate: Callable[[], bool], timeout: float, what: str, alive: Any = None) -> None:
        """Spin until ``predicate()``; fail with ``what`` (and a dead helper's stderr) on timeout."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return
            if alive is not None and not alive.alive():
                code, out, err = alive.stop()
                raise AssertionError(f"helper exited ({code}) while waiting for {what}:\n{out}\n{err}")
            self.executor.spin_once(timeout_sec=0.05)
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")

    def wait_for_subscribers(
        self, pub: Any, count: int = 1, timeout: float = 20.0, alive: Any = None
    ) -> None:
        self.wait(
            lambda: pub.get_subscription_count() >= count, timeout, f"a subscriber on {pub.topic_name}", alive
        )


def diagnostic_values(array_msgs: list[Any], name_suffix: str) -> list[dict[str, str]]:
    """Key values of every status whose name ends with ``name_suffix``, oldest first."""
    out = []
    for arr in array_msgs:
        for st in arr.status:
            if st.name.endswith(name_suffix):
                kv = {v.key: v.value for v in st.values}
                kv["_level"] = str(st.level[0] if isinstance(st.level, bytes) else st.level)
                kv["_message"] = st.message
                out.append(kv)
    return out
