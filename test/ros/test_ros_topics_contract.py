"""The ROS layer's topic names and the bag layer's agree (two modules, one contract)."""

from __future__ import annotations

from yieldpred_ros.ros import topics


def test_topic_names_match_bagio() -> None:
    from yieldpred_ros.data import bagio
    assert bagio.TOPIC_TRACKED_OBJECTS == topics.TRACKED_OBJECTS
    assert bagio.TOPIC_SPAT == topics.SPAT
    assert bagio.TOPIC_MAP == topics.INTERSECTION_MAP
    assert topics.TOPIC_TYPES[topics.TRACKED_OBJECTS] == bagio.TYPE_TRACKED_OBJECTS


def test_bag_names_reroot_under_a_namespace() -> None:
    assert topics.bag_to_relative("/spat") == "spat"
    assert topics.bag_to_relative("/rsu1/spat", "/rsu1") == "spat"
    assert topics.bag_to_relative("/diagnostics") == "/diagnostics"
    assert topics.resolve("spat", "/rsu2") == "/rsu2/spat"
    assert topics.resolve("spat") == "/spat"
