"""An Autoware tracker and traffic light recognition drive `yieldpred run`; a CAV reads the result.

Three processes over Fast DDS: this test publishes Autoware ``TrackedObjects`` with sensor-data
QoS (best effort, as Autoware's tracker does) and ``TrafficLightGroupArray`` (green, then
amber); `yieldpred run --map --record` runs perception -> intention -> trajectory; an
Autoware-style subscriber (here, raw bytes read with a typestore built only from Autoware's
definitions) receives ``PredictedObjects``: two paths for every vehicle in yellow, confidences
summing to 1, UUIDs stable per vehicle, the advertised type hash Autoware's. The bag the run
records holds ``predicted_objects`` with that hash.
"""

from __future__ import annotations

import math
import signal
from pathlib import Path

import pytest
import ros_testlib as lib
import yaml
from autoware_reference import PKG, reference_hash, reference_typestore
from test_autoware_map_and_frames import write_map

from yieldpred_ros.conversions import autoware as awc
from yieldpred_ros.conversions import time_from_msg
from yieldpred_ros.core.types import PhaseState, TrackedObject, TrackedObjectFrame
from yieldpred_ros.ros import qos, topics

pytestmark = pytest.mark.ros

OBJECTS_TOPIC = "/aw/tracking/objects"
LIGHTS_TOPIC = "/aw/traffic_signals"
T0 = 500.0
YELLOW_AT = T0 + 1.5


def eastbound(stamp_s: float) -> TrackedObjectFrame:
    """Six cars eastbound at 10 m/s in three lanes, 60-80 m upstream of the bar at T0."""
    objects = []
    for k in range(6):
        objects.append(
            TrackedObject(
                object_id=1000 + k,
                x_m=-80.0 + 8.0 * (k // 3) + 4.0 * (k % 3) + 10.0 * (stamp_s - T0),
                y_m=3.6 - 3.6 * (k % 3),
                heading_rad=0.0,
                speed_mps=10.0,
                accel_mps2=math.nan,  # Autoware's tracker leaves it unset
                length_m=4.5,
                width_m=1.8,
            )
        )
    return TrackedObjectFrame(stamp_s=stamp_s, objects=tuple(objects))


@pytest.mark.timeout(180)
def _uncertainty_file(tmp_path: Path) -> Path:
    """A pooled position-uncertainty model fitted on synthetic residuals (issue 15)."""
    import numpy as np

    from yieldpred_ros.core.trajectory.uncertainty import FitConfig, ResidualSet, fit_uncertainty

    rng = np.random.default_rng(0)
    h, m = 0.1 * np.arange(1, 31), 300
    model = fit_uncertainty(
        ResidualSet(
            np.arange(m), np.zeros(m, dtype=np.int64), np.zeros(m, dtype=np.int64), np.full(m, 2),
            np.ones(m), rng.normal(size=(m, 30)) * (0.3 + 0.5 * h), rng.normal(size=(m, 30)) * 0.2, h,
        ),
        FitConfig(min_predictions=10_000),
    )  # fmt: skip
    path = tmp_path / "trajectory_uncertainty.json"
    model.save(path)
    return path


def test_autoware_tracker_drives_the_chain_and_a_cav_reads_predicted_objects(spawn, tmp_path: Path) -> None:
    from rclpy.qos import qos_profile_sensor_data

    params = tmp_path / "params.yaml"
    params.write_text(
        yaml.safe_dump(
            {
                "/**": {"ros__parameters": {"frame_id": "map"}},
                "/**/perception_input": {
                    "ros__parameters": {
                        "tracked_objects_format": "autoware",
                        "spat_format": "autoware",
                        "input_best_effort": True,
                        "autoware_objects_topic": OBJECTS_TOPIC,
                        "autoware_traffic_lights_topic": LIGHTS_TOPIC,
                    }
                },
                "/**/trajectory": {"ros__parameters": {"uncertainty_file": str(_uncertainty_file(tmp_path))}},
            }
        )
    )
    bag = tmp_path / "run_bag"
    run = spawn(
        "-m", "yieldpred_ros.cli", "run", "--params", str(params), "--map", str(write_map(tmp_path)),
        "--record", str(bag),
    )  # fmt: skip
    ref = reference_typestore()
    aw = awc.rclpy_namespace()
    with lib.Probe("aw_tracker") as p:
        obj_pub = p.publisher(aw.TrackedObjects, OBJECTS_TOPIC, qos_profile_sensor_data)
        light_pub = p.publisher(aw.TrafficLightGroupArray, LIGHTS_TOPIC, 10)
        raw = p.collect(aw.PredictedObjects, topics.PREDICTED_OBJECTS, qos.TRAJECTORIES_QOS, raw=True)
        maps = p.collect(p.types.IntersectionMap, topics.INTERSECTION_MAP, qos.MAP_QOS)
        trajs = p.collect(
            p.types.PredictedTrajectoryArray, topics.PREDICTED_TRAJECTORIES, qos.TRAJECTORIES_QOS
        )
        p.wait_for_subscribers(obj_pub, timeout=60.0, alive=run)
        p.wait(
            lambda: p.node.count_subscribers(topics.PREDICTED_OBJECTS) > 0, 30.0, "the recorder", alive=run
        )
        p.wait(lambda: bool(maps), 20.0, "the latched map from yieldpred run --map", alive=run)
        assert maps[-1].geo_reference.valid

        def cav_view() -> list[object]:
            return [ref.deserialize_cdr(bytes(b), PKG + "PredictedObjects") for b in raw]

        def in_yellow() -> list[object]:
            return [m for m in cav_view() if time_from_msg(m.header.stamp) >= YELLOW_AT + 0.4 and m.objects]

        def tick(stamp: float, phase: PhaseState, frame: TrackedObjectFrame) -> None:
            light_pub.publish(
                awc.traffic_lights_to_msg(stamp, {5001: phase, 5002: PhaseState.STOP_AND_REMAIN}, aw)
            )
            obj_pub.publish(awc.tracked_objects_to_msg(frame, aw, "map"))
            p.spin_for(0.1)

        # warm-up on green with parked traffic (the first trajectory cycle compiles its kernels)
        stamp = T0 - 100.0
        green = PhaseState.PROTECTED_MOVEMENT_ALLOWED
        while not [m for m in cav_view() if m.objects]:
            tick(stamp, green, lib.traffic(stamp, 3, speed=0.0))
            stamp = round(stamp + 0.1, 3)
            assert stamp < T0 - 10.0, f"no PredictedObjects after 90 s of data; got {len(raw)} messages"
        stamp = T0
        while len(in_yellow()) < 2:
            tick(stamp, PhaseState.PROTECTED_CLEARANCE if stamp >= YELLOW_AT else green, eastbound(stamp))
            stamp = round(stamp + 0.1, 3)
            assert stamp < YELLOW_AT + 3.0, f"no PredictedObjects in yellow; got {len(raw)} messages"
        (info,) = p.node.get_publishers_info_by_topic("/" + topics.PREDICTED_OBJECTS)
        assert str(info.topic_type_hash) == reference_hash("PredictedObjects")

    msgs = in_yellow()
    ids = {awc.vehicle_uuid(1000 + k) for k in range(6)}
    for m in msgs:
        assert m.header.frame_id == "map"  # type: ignore[attr-defined]
        for o in m.objects:  # type: ignore[attr-defined]
            assert bytes(o.object_id.uuid) in ids
            paths = o.kinematics.predicted_paths
            assert len(paths) == 2, "a vehicle in yellow gets the pass and the stop path"
            assert sum(float(x.confidence) for x in paths) == pytest.approx(1.0, abs=1e-5)
            assert all(len(x.path) == 31 and x.time_step.nanosec == 100_000_000 for x in paths)
            # the pass path ends farther along than the stop path, both from the current pose
            ends = sorted(x.path[-1].position.x for x in paths)
            assert ends[0] < ends[1]
            assert paths[0].path[0].position.x == o.kinematics.initial_pose_with_covariance.pose.position.x
            # the x/y block is the uncertainty model's h = 0 covariance, not the nominal 0.5 m
            pose_cov = [float(c) for c in o.kinematics.initial_pose_with_covariance.covariance]
            assert pose_cov[0] > 0 and pose_cov[7] > 0
            assert pose_cov[0] != awc.KinematicsSigma().position_m ** 2
    # every published point carries a symmetric positive definite covariance growing with horizon
    points = [t.points for m in trajs for t in m.trajectories if t.points]
    assert points
    for pts in points:
        last = pts[-1]
        xx, xy, yy = last.position_covariance_xx, last.position_covariance_xy, last.position_covariance_yy
        assert xx > 0 and yy > 0 and xx * yy - xy * xy > 0
        assert xx + yy > pts[0].position_covariance_xx + pts[0].position_covariance_yy
    assert {bytes(o.object_id.uuid) for o in msgs[-1].objects} <= {  # type: ignore[attr-defined]
        bytes(o.object_id.uuid)
        for o in msgs[0].objects  # type: ignore[attr-defined]
    } | ids

    run.popen.send_signal(signal.SIGINT)
    code = run.wait(timeout=60)
    _, err = run.communicate(timeout=5)
    assert code == 0, err
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    recorded = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    po = recorded["/" + topics.PREDICTED_OBJECTS]
    assert po["topic_metadata"]["type"] == PKG + "PredictedObjects"
    assert po["topic_metadata"]["type_description_hash"] == reference_hash("PredictedObjects")
    assert po["message_count"] >= 2
