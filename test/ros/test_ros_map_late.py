"""The latched map arriving after the first inputs loses nothing (each node in its own process).

A replay publishes the latched map and the first tracked-objects frame together, and either can
arrive first. The perception node keeps early frames (``map_wait_s``, its own test); here the
trajectory node is the one without a map: its map topic is remapped to one the probe publishes
late, so states and intentions reach it first. Its first prediction is still of the first frame
(``max_slot_age_s`` off: the map comes a second later here, in a replay it is milliseconds).
"""

from __future__ import annotations

import time

import pytest
import ros_testlib as lib

from yieldpred_ros import conversions
from yieldpred_ros.ros import qos, topics

pytestmark = pytest.mark.ros

LATE_MAP = "late_intersection_map"


@pytest.mark.timeout(120)
def test_trajectory_node_predicts_the_states_that_came_before_its_map(spawn) -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    nodes = [
        spawn("-m", "yieldpred_ros.ros.perception_node"),
        spawn("-m", "yieldpred_ros.ros.intention_node"),
        spawn("-m", "yieldpred_ros.ros.trajectory_node", "--ros-args",
              "-p", "workers:=1", "-p", "max_slot_age_s:=0.0",
              "-r", f"{topics.INTERSECTION_MAP}:={LATE_MAP}"),
    ]  # fmt: skip
    with lib.Probe("late_map_probe") as p:
        t = p.types
        out = p.collect(t.PredictedTrajectoryArray, topics.PREDICTED_TRAJECTORIES, qos.TRAJECTORIES_QOS)
        intentions = p.collect(t.IntentionArray, topics.INTENTIONS, qos.INTENTIONS_QOS)
        diag_box = p.collect(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        map_pub = p.publisher(t.IntersectionMap, topics.INTERSECTION_MAP, qos.MAP_QOS)
        late_pub = p.publisher(t.IntersectionMap, LATE_MAP, qos.MAP_QOS)
        spat_pub = p.publisher(t.SignalPhaseAndTiming, topics.SPAT, qos.SPAT_QOS)
        obj_pub = p.publisher(t.TrackedObjectArray, topics.TRACKED_OBJECTS, qos.TRACKED_OBJECTS_QOS)
        map_pub.publish(conversions.map_to_msg(lib.MAP, t))
        states_probe = p.collect(t.ApproachStateArray, topics.APPROACH_STATES, qos.APPROACH_STATES_QOS)

        def trajectory_ready() -> bool:  # its subscriptions are up and it says it has no map
            vals = lib.diagnostic_values(diag_box, "/trajectory")
            return any("no intersection map" in v.get("condition map", "") for v in vals)

        p.wait(trajectory_ready, 60.0, "the trajectory node's first diagnostics", alive=nodes[2])
        p.wait_for_subscribers(obj_pub, alive=nodes[0])
        # whole slots of 0.5 s, fresh stamps (max_slot_age_s judges age against the node clock)
        first = (int(time.time() * 2) + 1) / 2.0
        while time.time() < first:
            p.spin_for(0.02)
        for k in range(8):
            stamp = round(first + 0.1 * k, 1)
            spat_pub.publish(conversions.spat_to_msg(lib.spat(stamp), t))
            obj_pub.publish(conversions.tracked_frame_to_msg(lib.traffic(stamp, 4), t))
            p.spin_for(0.1)
        stamps = lambda box: {round(conversions.time_from_msg(m.header.stamp), 3) for m in box}  # noqa: E731
        p.wait(lambda: first in stamps(intentions), 20.0, "intentions of the first frame", alive=nodes[1])
        assert first in stamps(states_probe)
        p.spin_for(0.3)
        assert not out, "trajectories published without a map"
        late_pub.publish(conversions.map_to_msg(lib.MAP, t))
        p.wait(lambda: bool(out), 30.0, "trajectories once the map came", alive=nodes[2])
        p.spin_for(0.5)
        assert min(stamps(out)) == first, sorted(stamps(out))
        first_msg = min(out, key=lambda m: conversions.time_from_msg(m.header.stamp))
        assert len(first_msg.trajectories) > 0
        assert all(n.alive() for n in nodes)
