"""Trajectory markers stay until the next cycle replaces them, and vanished paths are deleted."""

from __future__ import annotations

import numpy as np

from yieldpred_ros import conversions
from yieldpred_ros.core.types import Intention, PredictedTrajectory


def _traj(vehicle_id: int, mode: Intention, p: float) -> PredictedTrajectory:
    n = 30
    t = 0.1 * np.arange(1, n + 1)
    return PredictedTrajectory(
        vehicle_id, 100.0, mode, p, 0.5, 0.1, t, 10.0 * t, np.zeros(n), 50.0 - 10.0 * t,
        np.full(n, 10.0), np.zeros(n), np.zeros(n), False, "ok",
    )  # fmt: skip


def test_markers_persist_and_vanished_paths_get_deleted() -> None:
    types = conversions.rclpy_marker_namespace()
    first = [_traj(1, Intention.PASS, 0.7), _traj(1, Intention.STOP, 0.3), _traj(2, Intention.PASS, 1.0)]
    second = [_traj(1, Intention.PASS, 1.0)]
    shown = conversions.marker_keys(first)
    assert shown == {("pass", 1), ("stop", 1), ("pass", 2)}
    gone = sorted(shown - conversions.marker_keys(second))
    msg = conversions.trajectory_markers_to_msg(101.0, second, types, "map", deleted=gone)
    adds = [m for m in msg.markers if m.action == types.Marker.ADD]
    deletes = [m for m in msg.markers if m.action == types.Marker.DELETE]
    assert [(m.ns, m.id) for m in adds] == [("pass", 1)]
    assert sorted((m.ns, m.id) for m in deletes) == [("pass", 2), ("stop", 1)]
    # lifetime 0: the path stays until replaced, so a late cycle does not make it flicker
    assert all(m.lifetime.sec == 0 and m.lifetime.nanosec == 0 for m in adds)
    assert len(adds[0].points) == 30


def test_no_prediction_clears_every_marker() -> None:
    types = conversions.rclpy_marker_namespace()
    msg = conversions.trajectory_markers_to_msg(101.0, [], types, "map")
    assert [m.action for m in msg.markers] == [types.Marker.DELETEALL]


def test_95_percent_ellipses_follow_the_covariance_and_are_deleted_with_their_path() -> None:
    import dataclasses
    import math

    types = conversions.rclpy_marker_namespace()
    cov = np.tile(np.diag([4.0, 0.25]), (30, 1, 1))  # sigma 2 m along x, 0.5 m across
    with_cov = dataclasses.replace(_traj(1, Intention.PASS, 1.0), position_cov=cov)
    shown = conversions.marker_keys([with_cov])
    ellipse_keys = {k for k in shown if "ellipse" in k[0]}
    assert ellipse_keys == {(f"pass_ellipse_{h}s", 1) for h in (1, 2, 3)}
    msg = conversions.trajectory_markers_to_msg(101.0, [with_cov], types, "map")
    discs = [m for m in msg.markers if m.type == types.Marker.CYLINDER]
    assert len(discs) == 3
    one = next(m for m in discs if m.ns == "pass_ellipse_1s")
    assert abs(one.pose.position.x - 10.0) < 1e-9  # the 1.0 s point
    assert abs(one.scale.x - 2 * 2.0 * math.sqrt(5.991464547107979)) < 1e-9
    assert abs(one.scale.y - 2 * 0.5 * math.sqrt(5.991464547107979)) < 1e-9
    # next cycle without covariance: the ellipses go with DELETE, like vanished paths
    bare = [_traj(1, Intention.PASS, 1.0)]
    gone = sorted(shown - conversions.marker_keys(bare))
    msg = conversions.trajectory_markers_to_msg(102.0, bare, types, "map", deleted=gone)
    deletes = {(m.ns, m.id) for m in msg.markers if m.action == types.Marker.DELETE}
    assert deletes == ellipse_keys


def test_marker_bytes_are_what_rclpy_serialises() -> None:
    """The node publishes ``trajectory_markers_to_cdr``: the rclpy message, for paths, ellipses,
    non-finite points, deletions, odd string lengths (alignment) and DELETEALL. Same length as
    rclpy's serialisation and the same message read back (Fast CDR leaves padding bytes
    unwritten, so the bytes themselves differ there)."""
    import dataclasses

    from rclpy import serialization

    types = conversions.rclpy_marker_namespace()
    cov = np.tile(np.array([[4.0, 0.3], [0.3, 0.25]]), (30, 1, 1))
    holes = _traj(7, Intention.STOP, 0.25)
    holes.x_m[[0, 5]] = np.nan
    preds = [
        dataclasses.replace(_traj(1, Intention.PASS, 0.7), position_cov=cov),
        _traj(2**33 + 5, Intention.UNKNOWN, float("nan")),
        holes,
        dataclasses.replace(_traj(3, Intention.STOP, 0.3), position_cov=cov),
    ]
    for frame in ("map", "m", "a_longer_frame"):
        for args in (
            (preds, [("pass", 9), ("stop_ellipse_2s", 4)], 0.0),
            (preds[:1], [], 1.25),
            ([], [("pass", 1)], 0.0),
        ):
            items, gone, life = args
            ref = conversions.trajectory_markers_to_msg(
                101.3, items, types, frame, lifetime_s=life, line_width_m=0.3, deleted=gone
            )
            data = conversions.trajectory_markers_to_cdr(
                101.3, items, frame, lifetime_s=life, line_width_m=0.3, deleted=gone
            )
            raw = serialization.serialize_message(ref)
            assert len(data) == len(raw)
            back = serialization.deserialize_message(data, types.MarkerArray)
            assert back == serialization.deserialize_message(raw, types.MarkerArray)
    m = types.Marker
    assert (m.ADD, m.DELETE, m.DELETEALL, m.LINE_STRIP, m.CYLINDER) == (0, 2, 3, 4, 3)


def test_the_nodes_per_cycle_markers_delete_what_vanished() -> None:
    """``trajectory_markers_update_cdr`` (the node's call) is ``trajectory_markers_to_cdr`` with
    DELETE markers for the previous cycle's paths and ellipses that this one lacks."""
    import dataclasses

    cov = np.tile(np.diag([4.0, 0.25]), (30, 1, 1))
    first = [
        dataclasses.replace(_traj(1, Intention.PASS, 0.7), position_cov=cov),
        _traj(2, Intention.STOP, 0.4),
    ]
    second = [_traj(1, Intention.PASS, 1.0)]
    data1, shown1 = conversions.trajectory_markers_update_cdr(100.0, first, set(), "map")
    assert shown1 == conversions.marker_keys(first)
    assert data1 == conversions.trajectory_markers_to_cdr(100.0, first, "map")
    data2, shown2 = conversions.trajectory_markers_update_cdr(100.5, second, shown1, "map")
    gone = sorted(shown1 - conversions.marker_keys(second))
    assert ("stop", 2) in gone and ("pass_ellipse_3s", 1) in gone
    assert shown2 == {("pass", 1)}
    assert data2 == conversions.trajectory_markers_to_cdr(100.5, second, "map", deleted=gone)
    data3, shown3 = conversions.trajectory_markers_update_cdr(101.0, [], shown2, "map")
    assert shown3 == set() and data3 == conversions.trajectory_markers_to_cdr(101.0, [], "map")
