"""Record ROS 2 topics, as raw CDR, into a rosbag2 MCAP folder (what ``ros2 bag play`` opens).

A node, so it runs beside the prediction nodes in one process (``yieldpred run --record``) or
alone (``yieldpred record``). Known topics (``topics.TOPIC_TYPES``) are subscribed at once;
others when a publisher appears. The subscription QoS adapts to the publishers, as rosbag2's
does (best effort if any is, transient local only if all are), and the offered QoS is stored so
a replay re-latches latched topics. The bag is written into ``BAG.partial/`` and moved to
``BAG`` only on a clean :meth:`close`: a crash never leaves a half bag under the final name.
An existing ``BAG`` is replaced (``force``) only if it is a bag, and only once the new one is
complete; a ``BAG.partial`` left by a killed recording is never deleted. Every second the
pending MCAP chunk is closed and flushed to disk, so a killed recording has all but its last
second on disk.

Bags are made to open in Foxglove as they are: chunks are zstd-compressed (rosbag2's storage
compression), ``metadata.yaml`` says ``ros_distro: jazzy``, and a message's log time is its
*data* time -- the header stamp of the types that start with one (:data:`STAMPED_TYPES`), else
the newest data stamp seen so far -- so a replay of 2005 data is recorded at 2005, not at the
wall clock of the recording. Unstamped messages that arrive before any data stamp (the 1 Hz
diagnostics, a map stamped 0) wait for the first one; if none ever comes (or no recorded
topic has a stamp) they get the node clock at arrival. "Seen so far" is in the order the
middleware received the messages (``received_timestamp``), not the order their callbacks ran:
under load the executor may take a later data message of one topic before an earlier unstamped
message of another.
"""

from __future__ import annotations

import functools
import os
import struct
import threading
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.context import Context
from rclpy.node import Node

from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.ros import qos, topics
from yieldpred_ros.ros.node_specs import RECORDER_NODE

PARTIAL_SUFFIX = ".partial"

#: types whose CDR starts (after the 4-byte encapsulation) with a std_msgs/Header or a
#: builtin_interfaces/Time: int32 sec, uint32 nanosec, stamped with data time by the producer
STAMPED_TYPES = frozenset(
    {
        "yieldpred_msgs/msg/TrackedObjectArray",
        "yieldpred_msgs/msg/SignalPhaseAndTiming",
        "yieldpred_msgs/msg/IntersectionMap",
        "yieldpred_msgs/msg/ApproachStateArray",
        "yieldpred_msgs/msg/IntentionArray",
        "yieldpred_msgs/msg/PredictedTrajectoryArray",
        "autoware_perception_msgs/msg/PredictedObjects",
        "autoware_perception_msgs/msg/TrackedObjects",
        "autoware_perception_msgs/msg/TrafficLightGroupArray",
    }
)
#: unstamped messages held back until the first data stamp, at most (then: node clock)
MAX_HELD = 10_000
#: data messages remembered by reception time, to stamp an unstamped message whose callback ran
#: after later data messages' (10 Hz topics: tens of seconds)
DATA_HISTORY = 512


def cdr_stamp_ns(data: bytes | memoryview) -> int | None:
    """The leading ``sec, nanosec`` of a CDR message, in ns; None if absent, zero or invalid."""
    if len(data) < 12:
        return None
    little = bytes(data[1:2]) == b"\x01"  # encapsulation 0x0001 CDR_LE, 0x0000 CDR_BE
    sec, nanosec = struct.unpack_from("<iI" if little else ">iI", data, 4)
    if sec <= 0 or nanosec >= 1_000_000_000:
        return None
    return int(sec) * 1_000_000_000 + int(nanosec)


class Recorder(Node):
    """Subscribes raw to ``topic_names`` and writes every message to ``bag_path`` on close."""

    def __init__(
        self,
        bag_path: str | Path,
        topic_names: Sequence[str],
        *,
        context: Context | None = None,
        node_name: str = RECORDER_NODE,
        force: bool = False,
        flush_period_s: float = 1.0,
    ) -> None:
        super().__init__(node_name, context=context)
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        from yieldpred_ros.data.bagio import check_bag_out
        from yieldpred_ros.typestore import yieldpred_typestore

        self.bag_path = Path(bag_path)
        self._force = force
        if self.bag_path.exists() and not force:
            raise ConfigError(f"record: {self.bag_path} already exists (choose another name, or --force)")
        check_bag_out(self.bag_path, force, option="record: BAG")
        self._partial_dir = self.bag_path.with_name(self.bag_path.name + PARTIAL_SUFFIX)
        if self._partial_dir.exists():
            raise ConfigError(
                f"record: {self._partial_dir} holds a recording that was interrupted; it is kept "
                f"(`yieldpred record {self.bag_path} --recover` makes it a readable bag)"
            )
        self._partial_dir.mkdir(parents=True)
        self._store = yieldpred_typestore()
        self._writer = Writer(
            self._partial_dir / self.bag_path.name, version=9, storage_plugin=StoragePlugin.MCAP
        )
        self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        self._stamped: set[str] = set()
        self._data_ns: int | None = None  # newest data stamp seen
        self._first_data_ns: int | None = None
        self._n_data = 0
        self._data_hist: deque[tuple[int, int]] = deque(maxlen=DATA_HISTORY)  # (received ns, stamp)
        self._held: list[tuple[str, bytes, int]] = []  # topic, CDR, node clock at arrival
        self._lock = threading.Lock()
        self._closed = False
        self._wanted = {self.resolve_topic_name(t): t for t in topic_names}
        self._subs: dict[str, Any] = {}
        self._conns: dict[str, Any] = {}
        self.counts: dict[str, int] = dict.fromkeys(self._wanted, 0)
        for name, given in self._wanted.items():
            type_name = topics.TOPIC_TYPES.get(given.lstrip("/")) or topics.TOPIC_TYPES.get(given)
            if type_name is not None:
                self._subscribe(name, type_name, qos.qos_for_topic(given))
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery = self.create_timer(0.2, self._discover, clock=steady)
        self._flusher = self.create_timer(flush_period_s, self.flush, clock=steady)

    def flush(self) -> None:
        """Close the pending MCAP chunk and push it to disk (a kill then loses < 1 period)."""
        with self._lock:
            if self._closed:
                return
            storage = getattr(self._writer, "storage", None)  # rosbags' McapWriter
            chunk = getattr(storage, "chunk", None)
            if storage is None or chunk is None or not chunk.msgs:
                return
            storage.close_chunk()
            storage.bio.flush()
            os.fsync(storage.bio.fileno())

    @property
    def pending_topics(self) -> list[str]:
        """Requested topics not subscribed yet (no publisher seen, type unknown)."""
        return sorted(set(self._wanted) - set(self._subs))

    def _discover(self) -> None:
        if not self.pending_topics:
            return
        graph = dict(self.get_topic_names_and_types())
        for name in self.pending_topics:
            types = graph.get(name)
            if types:
                pubs = self.get_publishers_info_by_topic(name)
                self._subscribe(name, types[0], qos.subscription_qos_for(pubs, self._wanted[name]))

    def _subscribe(self, name: str, type_name: str, profile: Any) -> None:
        if type_name not in self._store.types:
            self.get_logger().warning(  # type: ignore[no-untyped-call]
                f"not recording {name}: type {type_name} unknown to the bag typestore"
            )
            self._subs[name] = None
            return
        try:
            cls = topics.message_class(type_name)
        except (ImportError, AttributeError):  # e.g. autoware_perception_msgs not installed
            self.get_logger().warning(  # type: ignore[no-untyped-call]
                f"not recording {name}: type {type_name} is not installed"
            )
            self._subs[name] = None
            return
        if type_name in STAMPED_TYPES:
            self._stamped.add(name)
        with self._lock:
            self._conns[name] = self._writer.add_connection(
                name, type_name, typestore=self._store, offered_qos_profiles=[qos.to_bag_qos(profile)]
            )
        self._subs[name] = self.create_subscription(
            cls, name, functools.partial(self._on_message, name), profile, raw=True
        )

    def _on_message(self, name: str, data: bytes, info: Any) -> None:
        """rclpy passes ``info`` (the message info) because this takes two arguments."""
        stamp_ns = cdr_stamp_ns(data) if name in self._stamped else None
        received = info.get("received_timestamp") if isinstance(info, dict) else None
        received_ns = int(received) if isinstance(received, int) and received > 0 else None
        with self._lock:
            if self._closed:
                return
            if stamp_ns is not None:
                self._data_ns = stamp_ns if self._data_ns is None else max(self._data_ns, stamp_ns)
                if self._first_data_ns is None:
                    self._first_data_ns = stamp_ns
                self._n_data += 1
                if received_ns is not None:
                    self._data_hist.append((received_ns, stamp_ns))
                self._write_held(stamp_ns)
            elif self._data_ns is not None:
                stamp_ns = self._data_stamp_at(received_ns)
            elif self._stamped and len(self._held) < MAX_HELD:
                self._held.append((name, data, self.get_clock().now().nanoseconds))
                return
            else:
                stamp_ns = self.get_clock().now().nanoseconds
            self._write(name, stamp_ns, data)

    def _data_stamp_at(self, received_ns: int | None) -> int:
        """The newest data stamp among the data messages received before ``received_ns``; the
        first data stamp if it was received before all of them (it would have been held back);
        the newest seen if its reception time is unknown."""
        assert self._data_ns is not None
        if received_ns is None or not self._data_hist:
            return self._data_ns
        before = [stamp for rec, stamp in self._data_hist if rec <= received_ns]
        if before:
            return max(before)
        if self._n_data <= len(self._data_hist) and self._first_data_ns is not None:
            return self._first_data_ns  # every data message so far came after it
        return min(stamp for _, stamp in self._data_hist)

    def _write(self, name: str, stamp_ns: int, data: bytes) -> None:
        self._writer.write(self._conns[name], stamp_ns, data)
        self.counts[name] += 1

    def _write_held(self, stamp_ns: int | None) -> None:
        """The held-back messages, at ``stamp_ns`` (the first data stamp), else at arrival."""
        for name, data, arrived_ns in self._held:
            self._write(name, arrived_ns if stamp_ns is None else stamp_ns, data)
        self._held.clear()

    def close(self) -> Path:
        """Finish the bag and move it to its final name (idempotent)."""
        with self._lock:
            if self._closed:
                return self.bag_path
            self._write_held(None)  # no data stamp ever came: node clock at arrival
            self._closed = True
            self._writer.close()
        from yieldpred_ros.data.bag_meta import mark_ros_distro
        from yieldpred_ros.data.bagio import check_bag_out, swap_in

        mark_ros_distro(self._partial_dir / self.bag_path.name)

        check_bag_out(self.bag_path, self._force, option="record: BAG")
        swap_in(self._partial_dir / self.bag_path.name, self.bag_path)  # the old bag goes last
        self._partial_dir.rmdir()
        return self.bag_path
