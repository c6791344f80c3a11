"""The perception-input node, in its own process, over real Fast DDS.

Malformed input never kills it: it keeps publishing well-formed ApproachStateArrays and says on
/diagnostics what it saw. Out-of-range parameters set at run time through the real
SetParameters service are refused with a reason.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
import ros_testlib as lib

from yieldpred_ros import conversions
from yieldpred_ros.core.types import TrackedObjectFrame
from yieldpred_ros.ros import qos, topics

pytestmark = pytest.mark.ros

NODE = "/perception_input"


def _start(spawn, *params: str):
    args = ["-m", "yieldpred_ros.ros.perception_node", "--ros-args"]
    for p in params:
        args += ["-p", p]
    return spawn(*args)


def _perception_io(p: lib.Probe):  # type: ignore[no-untyped-def]
    """What the node's tests watch (approach states, /diagnostics) and feed (map, SPaT,
    tracked objects)."""
    from diagnostic_msgs.msg import DiagnosticArray

    t = p.types
    return (
        p.collect(t.ApproachStateArray, topics.APPROACH_STATES, qos.APPROACH_STATES_QOS),
        p.collect(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS_QOS),
        p.publisher(t.IntersectionMap, topics.INTERSECTION_MAP, qos.MAP_QOS),
        p.publisher(t.SignalPhaseAndTiming, topics.SPAT, qos.SPAT_QOS),
        p.publisher(t.TrackedObjectArray, topics.TRACKED_OBJECTS, qos.TRACKED_OBJECTS_QOS),
    )


@pytest.mark.timeout(90)
def test_malformed_input_is_reported_and_output_stays_well_formed(spawn) -> None:
    node = _start(spawn, "max_objects:=100", "stale_spat_s:=1.0")
    with lib.Probe() as p:
        t = p.types
        states_box, diag_box, map_pub, spat_pub, obj_pub = _perception_io(p)
        map_pub.publish(conversions.map_to_msg(lib.MAP, t))
        p.wait_for_subscribers(obj_pub, alive=node)

        def send(frame: TrackedObjectFrame) -> None:
            obj_pub.publish(conversions.tracked_frame_to_msg(frame, t))
            p.spin_for(0.05)

        # warm up until the node has the map and answers with associated vehicles, then run the
        # data clock up to 100 s without a jump (a jump would need confirming: core/data_clock.py)
        stamp = 90.0
        while not any(len(m.states) for m in states_box):
            stamp += 0.1
            spat_pub.publish(conversions.spat_to_msg(lib.spat(stamp), t))
            send(lib.traffic(stamp, 9))
            p.wait(lambda: True, 0.1, "")
            assert stamp < 99.0, "node never produced approach states"
        while stamp < 99.85:
            stamp += 0.1
            spat_pub.publish(conversions.spat_to_msg(lib.spat(stamp), t))
            send(lib.traffic(stamp, 9))
        p.spin_for(0.3)
        states_box.clear()

        spat_pub.publish(conversions.spat_to_msg(lib.spat(100.0), t))
        spat_pub.publish(conversions.spat_to_msg(lib.spat(100.0, intersection_id=99), t))  # not in the map
        p.spin_for(0.2)
        good = lib.traffic(100.0, 9)
        send(good)
        nan_objects = (
            dataclasses.replace(good.objects[0], x_m=math.nan),
            dataclasses.replace(good.objects[1], speed_mps=math.nan),
            dataclasses.replace(good.objects[2], accel_mps2=math.nan),  # a tracker without it
            *good.objects[3:],
        )
        send(TrackedObjectFrame(100.1, nan_objects))
        send(lib.traffic(100.05, 9))  # timestamp going backwards
        send(TrackedObjectFrame(100.2, ()))  # empty array
        send(lib.traffic(100.3, 9, id_offset=5000))  # every id new
        send(lib.traffic(100.4, 1000))  # 10x the usual count (max_objects 100)
        send(lib.traffic(102.5, 9))  # SPaT now 2.5 s old: stale

        stamps = lambda: [round(conversions.time_from_msg(m.header.stamp), 3) for m in states_box]  # noqa: E731
        p.wait(lambda: 102.5 in stamps(), 20.0, "the last frame's approach states", alive=node)
        assert stamps() == [100.0, 100.1, 100.2, 100.3, 100.4, 102.5]
        by_stamp = dict(zip(stamps(), states_box, strict=True))
        for m in states_box:  # well-formed: every state finite where it must be
            _, states = conversions.approach_states_from_msg(m)
            for s in states:
                assert (
                    math.isfinite(s.x_m)
                    and math.isfinite(s.speed_mps)
                    and math.isfinite(s.distance_to_stop_bar_m)
                )
        assert len(by_stamp[100.0].states) == 9
        assert {1, 2} <= set(by_stamp[100.1].unassociated_ids)
        assert len(by_stamp[100.1].states) == 7  # the one without acceleration kept, estimated
        est = {st.vehicle_id: st for st in conversions.approach_states_from_msg(by_stamp[100.1])[1]}
        assert math.isfinite(est[good.objects[2].object_id].accel_mps2)
        assert len(by_stamp[100.2].states) == 0
        assert len(by_stamp[100.4].states) + len(by_stamp[100.4].unassociated_ids) <= 100
        _, stale_states = conversions.approach_states_from_msg(by_stamp[102.5])
        assert all(s.phase.name == "UNAVAILABLE" for s in stale_states)

        expected = (
            "issue timestamp went backwards",
            "issue spat for unknown intersection",
            "issue malformed object: non-finite position",
            "issue malformed object: non-finite speed",
            "issue track ids jumped",
            "issue too many objects",
            "condition stale_spat",
        )

        def seen() -> dict[str, str]:
            vals = lib.diagnostic_values(diag_box, NODE)
            return vals[-1] if vals else {}

        p.wait(lambda: all(k in seen() for k in expected), 15.0, f"diagnostics with {expected}", alive=node)
        last = seen()
        assert last["_level"] in ("1", "2"), last
        assert "intersection 99" in last["issue spat for unknown intersection last"]
        assert "1000 objects" in last["issue too many objects last"]
        assert "intersections [1]" in last["condition stale_spat"]
        assert float(last["rate tracked_objects [Hz]"]) > 0.0
        assert "association median [ms]" in last
        assert "objects with estimated acceleration" in last
        assert node.alive()


@pytest.mark.timeout(60)
def test_frames_before_the_first_map_wait_for_it(spawn) -> None:
    """A latched map and the first frames can arrive in either order: frames that came first
    are associated once the map is here, those that waited longer than map_wait_s are dropped
    and counted (the demo lost the sample's first frame to this race)."""
    node = _start(spawn, "map_wait_s:=1.0")
    with lib.Probe() as p:
        t = p.types
        states_box, diag_box, map_pub, spat_pub, obj_pub = _perception_io(p)
        p.wait_for_subscribers(obj_pub, alive=node)
        p.wait_for_subscribers(spat_pub, alive=node)

        def send(stamp: float) -> None:
            spat_pub.publish(conversions.spat_to_msg(lib.spat(stamp), t))
            obj_pub.publish(conversions.tracked_frame_to_msg(lib.traffic(stamp, 9), t))
            p.spin_for(0.05)

        send(49.0)
        p.spin_for(1.6)  # longer than map_wait_s: this frame is given up
        send(49.9)
        send(50.0)
        p.spin_for(0.2)
        assert not states_box, "approach states without a map"
        map_pub.publish(conversions.map_to_msg(lib.MAP, t))
        stamps = lambda: [round(conversions.time_from_msg(m.header.stamp), 3) for m in states_box]  # noqa: E731
        p.wait(lambda: 50.0 in stamps(), 15.0, "the waiting frames' approach states", alive=node)
        assert stamps() == [49.9, 50.0]
        assert all(len(m.states) == 9 for m in states_box)

        def seen() -> dict[str, str]:
            vals = lib.diagnostic_values(diag_box, NODE)
            return vals[-1] if vals else {}

        p.wait(lambda: "issue no map" in seen(), 15.0, "the dropped frame on /diagnostics", alive=node)
        assert seen()["issue no map"].startswith("1"), seen()
        assert "map_wait_s 1" in seen()["issue no map last"]
        assert node.alive()


@pytest.mark.timeout(60)
def test_out_of_range_parameter_is_refused_through_the_service(spawn) -> None:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    node = _start(spawn, "stale_spat_s:=1.5")
    with lib.Probe("param_client") as p:
        set_cli = p.node.create_client(SetParameters, f"{NODE}/set_parameters")
        get_cli = p.node.create_client(GetParameters, f"{NODE}/get_parameters")
        p.wait(
            lambda: set_cli.service_is_ready() and get_cli.service_is_ready(),
            20.0,
            "parameter services",
            alive=node,
        )

        def call(client, request):
            future = client.call_async(request)
            p.wait(future.done, 10.0, "service response", alive=node)
            return future.result()

        def set_one(name: str, value: ParameterValue):
            return call(
                set_cli, SetParameters.Request(parameters=[Parameter(name=name, value=value)])
            ).results[0]

        def dbl(v: float) -> ParameterValue:
            return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)

        refused = set_one("stale_spat_s", dbl(-1.0))
        assert not refused.successful
        assert "stale_spat_s" in refused.reason
        too_big = set_one("heading_tolerance_deg", dbl(400.0))
        assert not too_big.successful and too_big.reason
        wrong_type = set_one(
            "max_objects", ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="many")
        )
        assert not wrong_type.successful and wrong_type.reason
        read_only = set_one(
            "map_file", ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="x.yaml")
        )
        assert not read_only.successful and read_only.reason
        accepted = set_one("stale_spat_s", dbl(2.5))
        assert accepted.successful, accepted.reason

        values = call(get_cli, GetParameters.Request(names=["stale_spat_s", "heading_tolerance_deg"])).values
        assert values[0].double_value == 2.5
        assert values[1].double_value == 60.0
        assert node.alive()


@pytest.mark.timeout(60)
def test_incompatible_qos_names_the_topic_and_the_parameter(spawn) -> None:
    """A best-effort tracker against the default reliable input: /diagnostics says which topic
    and which parameter fixes it."""
    from diagnostic_msgs.msg import DiagnosticArray

    node = _start(spawn)
    with lib.Probe() as p:
        diag_box = p.collect(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        p.publisher(p.types.TrackedObjectArray, topics.TRACKED_OBJECTS, qos.TRACKED_OBJECTS_BEST_EFFORT_QOS)

        def issue() -> str:
            vals = lib.diagnostic_values(diag_box, NODE)
            return vals[-1].get("issue incompatible qos last", "") if vals else ""

        p.wait(lambda: bool(issue()), 20.0, "an incompatible-QoS issue on /diagnostics", alive=node)
        text = issue()
        assert "/tracked_objects" in text and "input_best_effort" in text, text
        assert node.alive()


@pytest.mark.timeout(90)
def test_spat_best_effort_hears_a_sensor_data_spat_source(spawn) -> None:
    """A SPaT bridge publishing best effort and volatile: the default (reliable, transient
    local) subscription does not match it and /diagnostics names /spat and the parameter;
    with spat_best_effort the node hears it and the approach states carry the signal state."""
    from diagnostic_msgs.msg import DiagnosticArray

    sensor_qos = qos._profile(10, best_effort=True)
    default = _start(spawn)
    with lib.Probe() as p:
        diag_box = p.collect(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        p.publisher(p.types.SignalPhaseAndTiming, topics.SPAT, sensor_qos)

        def issue() -> str:
            vals = lib.diagnostic_values(diag_box, NODE)
            return vals[-1].get("issue incompatible qos last", "") if vals else ""

        p.wait(lambda: bool(issue()), 20.0, "an incompatible-QoS issue for /spat", alive=default)
        assert "/spat" in issue() and "spat_best_effort" in issue(), issue()
    default.stop()

    node = _start(spawn, "spat_best_effort:=true")
    with lib.Probe() as p:
        t = p.types
        states_box = p.collect(t.ApproachStateArray, topics.APPROACH_STATES, qos.APPROACH_STATES_QOS)
        p.publisher(t.IntersectionMap, topics.INTERSECTION_MAP, qos.MAP_QOS).publish(
            conversions.map_to_msg(lib.MAP, t)
        )
        spat_pub = p.publisher(t.SignalPhaseAndTiming, topics.SPAT, sensor_qos)
        obj_pub = p.publisher(t.TrackedObjectArray, topics.TRACKED_OBJECTS, qos.TRACKED_OBJECTS_QOS)
        p.wait_for_subscribers(obj_pub, alive=node)
        p.wait_for_subscribers(spat_pub, alive=node)

        def known() -> bool:
            return any(s.phase_state != 0 for m in states_box for s in m.states)

        stamp = 100.0
        while not known():
            stamp += 0.1
            spat_pub.publish(conversions.spat_to_msg(lib.spat(stamp), t))
            p.spin_for(0.02)
            obj_pub.publish(conversions.tracked_frame_to_msg(lib.traffic(stamp, 3), t))
            p.spin_for(0.08)
            assert stamp < 115.0, "approach states never carried the best-effort SPaT"
        assert node.alive()


@pytest.mark.timeout(90)
def test_diagnostics_say_how_far_behind_the_data_the_node_is(spawn) -> None:
    """Tracked objects stamped 2 s before the node's clock: /diagnostics shows the input age and
    warns (above input_age_warn_s); an error threshold below the warning one is refused."""
    import time as _time

    from diagnostic_msgs.msg import DiagnosticArray

    bad = spawn("-m", "yieldpred_ros.ros.perception_node", "--ros-args", "-p", "input_age_warn_s:=2.0",
                "-p", "input_age_error_s:=1.0")  # fmt: skip
    bad.wait(timeout=30.0)  # refuses to start, on its own
    code, _out, err = bad.stop()
    node = _start(spawn, "input_age_warn_s:=1.0", "input_age_error_s:=30.0")
    with lib.Probe() as p:
        t = p.types
        diag_box = p.collect(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        p.publisher(t.IntersectionMap, topics.INTERSECTION_MAP, qos.MAP_QOS).publish(
            conversions.map_to_msg(lib.MAP, t)
        )
        obj_pub = p.publisher(t.TrackedObjectArray, topics.TRACKED_OBJECTS, qos.TRACKED_OBJECTS_QOS)
        p.wait_for_subscribers(obj_pub, alive=node)

        def behind() -> dict[str, str] | None:
            vals = [v for v in lib.diagnostic_values(diag_box, NODE) if "behind" in v["_message"]]
            return vals[-1] if vals else None

        deadline = _time.monotonic() + 30.0
        while behind() is None:
            obj_pub.publish(conversions.tracked_frame_to_msg(lib.traffic(_time.time() - 2.0, 3), t))
            p.spin_for(0.1)
            assert _time.monotonic() < deadline and node.alive(), "no 'behind' status on /diagnostics"
        status = behind()
        assert status is not None and status["_level"] == "1", status  # WARN, below the error level
        assert 1.8 < float(status["input age tracked_objects median [s]"]) < 3.0, status
    assert code == 1 and "input_age_error_s" in err and "Traceback" not in err, err
