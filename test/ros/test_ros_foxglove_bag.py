"""`yieldpred run --record` gives a bag Foxglove opens as is, and SIGTERM ends the run cleanly.

The first seconds of the bundled sample (NGSIM time, June 2005) are replayed from one process
into `yieldpred run --record` in another, over Fast DDS; then the run gets SIGTERM. The bag
must be complete (exit 0), zstd-compressed, say ``ros_distro: jazzy``, hold the inputs, the
outputs, the markers and the diagnostics, and every message's log time must be data time:
the header stamp where the type has one, else within the data's span. Each node's last
diagnostics status is "shutting down", level OK.
"""

from __future__ import annotations

import signal
import struct
import subprocess
import sys
from pathlib import Path

import pytest
import ros_testlib as lib
import yaml
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader
from test_ros_end_to_end import SAMPLE, first_seconds

from yieldpred_ros import conversions
from yieldpred_ros.ros import qos, topics
from yieldpred_ros.ros.recorder import STAMPED_TYPES, cdr_stamp_ns
from yieldpred_ros.typestore import yieldpred_typestore

NS = "/fox"
SECONDS = 20.0


def _stamp_ns(raw: bytes) -> int:
    sec, nanosec = struct.unpack_from("<iI", raw, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


def test_cdr_stamp_reads_the_leading_header_and_refuses_zero() -> None:
    store = yieldpred_typestore()
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]

    def cdr(sec: int, nanosec: int, *, little: bool = True) -> bytes:
        msg = Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id="map")
        return bytes(store.serialize_cdr(msg, "std_msgs/msg/Header", little_endian=little))

    assert cdr_stamp_ns(cdr(1118846980, 500)) == 1118846980 * 1_000_000_000 + 500
    assert cdr_stamp_ns(cdr(7, 9, little=False)) == 7_000_000_009
    assert cdr_stamp_ns(cdr(0, 0)) is None  # unset stamp: not data time
    assert cdr_stamp_ns(b"\x00\x01") is None


@pytest.mark.ros
@pytest.mark.slow
def test_run_record_bag_is_foxglove_ready_and_sigterm_shuts_down_cleanly(spawn, tmp_path: Path) -> None:
    replay_bag = tmp_path / "sample_first"
    first_seconds(SAMPLE, replay_bag, SECONDS)
    with Reader(replay_bag) as r:
        data_start, data_end = r.start_time, r.end_time
    bag = tmp_path / "session"
    run = spawn("-m", "yieldpred_ros.cli", "run", "--namespace", NS, "--record", str(bag))
    replay = subprocess.run(
        [sys.executable, "-m", "yieldpred_ros.cli", "replay", str(replay_bag), "--namespace", NS,
         "--wait-subscribers", "60", "--quiet"],
        capture_output=True, text=True, timeout=240, check=False,
    )  # fmt: skip
    assert replay.returncode == 0, replay.stderr[-2000:]
    assert run.alive(), run.stop()
    subprocess.run([sys.executable, "-c", "import time; time.sleep(3)"], check=True)  # last cycle
    run.popen.send_signal(signal.SIGTERM)
    code = run.wait(timeout=60)
    _, err = run.communicate(timeout=5)
    assert code == 0, err[-3000:]
    assert "Traceback" not in err
    assert not (tmp_path / "session.partial").exists()

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["ros_distro"] == "jazzy"
    (mcap_file,) = bag.glob("*.mcap")
    with mcap_file.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.chunk_indexes
    assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}

    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    wanted = [topics.resolve(t, NS) for t in topics.RECORD_TOPICS]
    missing = [t for t in wanted if not counts.get(t)]
    assert not missing, f"nothing recorded on {missing}: {counts}"

    store = yieldpred_typestore()
    last_status: dict[str, tuple[int, str]] = {}
    n_checked = n_path_points = 0
    with Reader(bag) as reader:
        assert data_start <= reader.start_time and reader.end_time <= data_end + 10**9
        for conn, log_ns, raw in reader.messages():
            assert data_start <= log_ns <= data_end + 10**9, (
                f"{conn.topic}: log time {log_ns} is not data time"
            )
            if conn.msgtype in STAMPED_TYPES:
                assert log_ns == _stamp_ns(raw), f"{conn.topic}: log time is not the header stamp"
                n_checked += 1
            if conn.msgtype == "visualization_msgs/msg/MarkerArray":  # published as bytes
                for m in store.deserialize_cdr(raw, conn.msgtype).markers:
                    assert m.header.frame_id == "map" and m.ns, m
                    n_path_points += len(m.points) if m.type == 4 else 0  # LINE_STRIP
            if conn.topic == topics.DIAGNOSTICS:
                arr = store.deserialize_cdr(raw, conn.msgtype)
                for st in arr.status:
                    last_status[st.name] = (int(st.level), st.message)
    assert n_checked > 100
    assert n_path_points > 100
    nodes = {f"{NS}/perception_input", f"{NS}/intention", f"{NS}/trajectory"}
    assert nodes <= set(last_status), last_status
    for name in nodes:
        assert last_status[name] == (0, "shutting down"), f"{name}: {last_status[name]}"


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_unstamped_messages_wait_for_the_first_data_stamp_then_take_the_newest(spawn, tmp_path: Path) -> None:
    bag = tmp_path / "rec"
    rec = spawn(
        "-m", "yieldpred_ros.cli", "record", str(bag), "--topics", topics.TRACKED_OBJECTS, topics.DIAGNOSTICS
    )
    t0 = 1118846980.0  # NGSIM Lankershim, 15 June 2005
    with lib.Probe() as p:
        from diagnostic_msgs.msg import DiagnosticArray

        objs = p.publisher(p.types.TrackedObjectArray, topics.TRACKED_OBJECTS, qos.TRACKED_OBJECTS_QOS)
        diag = p.publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        p.wait_for_subscribers(objs, alive=rec)
        p.wait_for_subscribers(diag, alive=rec)
        for _ in range(3):  # before any data: held back
            diag.publish(DiagnosticArray())
            p.spin_for(0.1)
        for k in range(5):
            objs.publish(conversions.tracked_frame_to_msg(lib.traffic(t0 + 0.1 * k, 2), p.types))
            p.spin_for(0.1)
        diag.publish(DiagnosticArray())  # after: the newest data stamp
        p.spin_for(1.0)
    code, _, err = rec.stop(timeout=20)
    assert code == 0, err
    got: dict[str, list[int]] = {}
    with Reader(bag) as reader:
        for conn, log_ns, _raw in reader.messages():
            got.setdefault(conn.topic, []).append(log_ns)
    first, last = round(t0 * 1e9), round((t0 + 0.4) * 1e9)
    assert len(got["/tracked_objects"]) == 5
    assert abs(got["/tracked_objects"][0] - first) < 1000 and abs(got["/tracked_objects"][-1] - last) < 1000
    assert got[topics.DIAGNOSTICS][:3] == [got["/tracked_objects"][0]] * 3
    assert got[topics.DIAGNOSTICS][3:] == [got["/tracked_objects"][-1]]


def _stamped_cdr(stamp_ns: int) -> bytes:
    """A little-endian CDR message that starts with a header stamp (all the recorder reads)."""
    return b"\x00\x01\x00\x00" + struct.pack("<iI", stamp_ns // 10**9, stamp_ns % 10**9) + b"\x00" * 8


@pytest.mark.ros
def test_unstamped_messages_take_the_data_stamp_of_their_reception_not_callback(tmp_path: Path) -> None:
    """Under load the executor may run a later data message's callback before an earlier
    unstamped one's (another topic): the recorder goes by the middleware's reception time. The
    callbacks are called here in such an order, with the message info rclpy passes."""
    from yieldpred_ros.ros.recorder import Recorder

    t0 = 1118846980 * 10**9
    with lib.Probe("order_probe") as p:
        rec = Recorder(tmp_path / "bag", [topics.TRACKED_OBJECTS, topics.DIAGNOSTICS], context=p.context)
        try:
            objs = rec.resolve_topic_name(topics.TRACKED_OBJECTS)
            diag = rec.resolve_topic_name(topics.DIAGNOSTICS)

            def at(received_ns: int) -> dict[str, int]:
                return {"received_timestamp": received_ns, "source_timestamp": received_ns}

            rec._on_message(objs, _stamped_cdr(t0), at(200))  # callbacks in this order;
            rec._on_message(objs, _stamped_cdr(t0 + 10**8), at(300))  # received in another
            rec._on_message(diag, b"\x00\x01\x00\x00", at(150))  # before any data: the first
            rec._on_message(diag, b"\x00\x01\x00\x00", at(250))  # after the first only
            rec._on_message(diag, b"\x00\x01\x00\x00", at(350))  # after both
            rec._on_message(diag, b"\x00\x01\x00\x00", {})  # reception unknown: the newest
        finally:
            path = rec.close()
            rec.destroy_node()
    with Reader(path) as reader:
        got = [log_ns for conn, log_ns, _ in reader.messages() if conn.topic == diag]
    assert got == [t0, t0, t0 + 10**8, t0 + 10**8]
