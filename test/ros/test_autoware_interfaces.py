"""The built autoware_perception_msgs is Autoware's, on the wire: same RIHS01 type hashes as
Autoware's definitions, and messages cross Fast DDS between processes intact.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest
from autoware_reference import PKG, REFERENCE, TOP_LEVEL, reference_hash, reference_typestore

pytestmark = pytest.mark.ros


def _share() -> Path:
    """share/ of the install prefix the imported autoware_perception_msgs comes from."""
    import autoware_perception_msgs

    prefix = Path(autoware_perception_msgs.__file__).resolve().parents[4]  # lib/python3.X/site-packages/
    return prefix / "share" / "autoware_perception_msgs"


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_built_type_hash_is_autowares(name: str) -> None:
    """rosidl's type description of the built package vs the hash of Autoware's own text."""
    desc = json.loads((_share() / "msg" / f"{name}.json").read_text())
    built = {h["type_name"]: h["hash_string"] for h in desc["type_hashes"]}
    assert built[PKG + name] == reference_hash(name)


def test_bag_typestore_writes_autowares_hashes() -> None:
    """What yieldpred's recorder stores in metadata.yaml for these topics."""
    from yieldpred_ros.typestore import yieldpred_typestore

    store = yieldpred_typestore()
    for name in TOP_LEVEL:
        assert store.hash_rihs01(PKG + name) == reference_hash(name)


PUBLISHER = textwrap.dedent(
    """
    import math, sys, time
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from yieldpred_ros.conversions import autoware as awc
    from yieldpred_ros.core.types import PhaseState, TrackedObject, TrackedObjectFrame
    from test_autoware_conversions import STAMP, _mode, _state
    from yieldpred_ros.core.types import Intention

    rclpy.init()
    node = rclpy.create_node("aw_publisher")
    aw = awc.rclpy_namespace()
    pubs = {
        "objects": node.create_publisher(aw.PredictedObjects, "aw_test/predicted_objects", 10),
        "tracked": node.create_publisher(aw.TrackedObjects, "aw_test/tracked", qos_profile_sensor_data),
        "lights": node.create_publisher(aw.TrafficLightGroupArray, "aw_test/lights", 10),
    }
    states = [_state(7, -30.0)]
    preds = [_mode(7, Intention.STOP, 0.4, -30.0, 6.0), _mode(7, Intention.PASS, 0.6, -30.0, 12.0)]
    frame = TrackedObjectFrame(STAMP, (TrackedObject(42, -20.0, 1.8, 0.3, 11.0, -1.5, 4.6, 1.9),))
    while rclpy.ok():
        pubs["objects"].publish(awc.predicted_objects_to_cdr(STAMP, states, preds, "map", "/rsu9"))
        pubs["tracked"].publish(awc.tracked_objects_to_msg(frame, aw, "map"))
        pubs["lights"].publish(awc.traffic_lights_to_msg(STAMP, {5001: PhaseState.PROTECTED_CLEARANCE}, aw))
        rclpy.spin_once(node, timeout_sec=0.1)
    """
)


@pytest.mark.timeout(90)
def test_messages_cross_fast_dds_between_processes(spawn) -> None:
    import ros_testlib as lib
    from rclpy.qos import qos_profile_sensor_data

    from yieldpred_ros.conversions import autoware as awc

    here = Path(__file__).parent
    proc = spawn("-c", PUBLISHER, env={"PYTHONPATH": f"{here}:{here.parents[1]}"})
    ref = reference_typestore()
    aw = awc.rclpy_namespace()
    with lib.Probe("aw_probe") as p:
        boxes = {
            "PredictedObjects": p.collect(aw.PredictedObjects, "/aw_test/predicted_objects", 10, raw=True),
            "TrackedObjects": p.collect(
                aw.TrackedObjects, "/aw_test/tracked", qos_profile_sensor_data, raw=True
            ),
            "TrafficLightGroupArray": p.collect(aw.TrafficLightGroupArray, "/aw_test/lights", 10, raw=True),
        }
        p.wait(lambda: all(boxes.values()), 40.0, "every Autoware message from the other process", alive=proc)
        topics = {
            "PredictedObjects": "/aw_test/predicted_objects",
            "TrackedObjects": "/aw_test/tracked",
            "TrafficLightGroupArray": "/aw_test/lights",
        }
        for name, topic in topics.items():
            (info,) = p.node.get_publishers_info_by_topic(topic)
            assert info.topic_type == PKG + name
            assert str(info.topic_type_hash) == reference_hash(name), name

    objs = ref.deserialize_cdr(boxes["PredictedObjects"][-1], PKG + "PredictedObjects").objects
    assert len(objs) == 1
    assert bytes(objs[0].object_id.uuid) == awc.vehicle_uuid(7, "/rsu9")
    paths = objs[0].kinematics.predicted_paths
    assert [round(float(x.confidence), 6) for x in paths] == [0.6, 0.4]
    assert [len(x.path) for x in paths] == [31, 31]
    assert paths[0].path[30].position.x == pytest.approx(-30.0 + 12.0 * 3.0)

    tracked = ref.deserialize_cdr(boxes["TrackedObjects"][-1], PKG + "TrackedObjects")
    (obj,) = tracked.objects
    assert awc.track_id(obj.object_id.uuid) == 42
    assert obj.kinematics.pose_with_covariance.pose.position.x == -20.0
    assert obj.kinematics.twist_with_covariance.twist.linear.x == 11.0

    lights = ref.deserialize_cdr(boxes["TrafficLightGroupArray"][-1], PKG + "TrafficLightGroupArray")
    (group,) = lights.traffic_light_groups
    assert group.traffic_light_group_id == 5001
    assert [(e.color, e.shape, e.status) for e in group.elements] == [(awc.AMBER, awc.CIRCLE, awc.SOLID_ON)]
