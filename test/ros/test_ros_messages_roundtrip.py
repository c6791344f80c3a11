"""Every yieldpred_msgs type crosses a process boundary over Fast DDS unchanged, field for field.

The values (non-default everywhere, NaN in some floats, unicode strings, nested arrays) are
generated from each class's slot types, so a field added to a .msg file is covered
automatically; the list of types comes from msg_defs/msg, so a new .msg file is too.
"""

from __future__ import annotations

import time

import pytest
import ros_msg_values as values

pytestmark = pytest.mark.ros


def test_generated_values_are_non_default() -> None:
    """Guard for the round trip: a field left at its default would prove nothing."""
    for name in values.message_type_names():
        assert values.default_differs(name) == [], name


def test_all_message_types_listed() -> None:
    assert len(values.message_type_names()) >= 13
    assert "TrackedObjectArray" in values.message_type_names()


@pytest.mark.timeout(90)
def test_every_message_roundtrips_between_processes(spawn) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    names = values.message_type_names()
    publisher = spawn(str(values.__file__), "60")
    rclpy.init()
    try:
        node = rclpy.create_node("roundtrip_subscriber")
        received: dict[str, object] = {}
        for name in names:
            cls = values.message_class(f"{values.PACKAGE}/msg/{name}")
            node.create_subscription(
                cls,
                values.topic_for(name),
                lambda msg, name=name: received.setdefault(name, msg),
                values.roundtrip_qos(),
            )
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        deadline = time.monotonic() + 60.0
        while len(received) < len(names) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            assert publisher.alive(), publisher.stop()
        missing = sorted(set(names) - set(received))
        assert not missing, f"never received: {missing}"
        for name in names:
            diffs = values.differences(values.message_for(name), received[name], name)
            assert diffs == [], "\n".join(diffs)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
