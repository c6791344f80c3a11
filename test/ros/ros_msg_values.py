"""Deterministic non-default values for any ROS 2 message class, and a recursive comparison.

Both derive from the class's ``SLOT_TYPES``/``get_fields_and_field_types()``, so a field added
to a ``.msg`` file is covered without touching the tests. Imported by the test process and by
the publisher subprocess, which must build the identical message from the same seed.
"""

from __future__ import annotations

import importlib
import math
import random
import struct
import sys
import time
from pathlib import Path
from typing import Any

from rosidl_parser import definition as d

MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"
PACKAGE = "yieldpred_msgs"

_INT_RANGES = {
    "int8": (-(2**7), 2**7 - 1),
    "uint8": (0, 2**8 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
    "byte": (0, 255),
    "octet": (0, 255),
    "char": (0, 255),
}
#: Strings that stress UTF-8 handling: accents, CJK, emoji (4-byte), RTL.
_UNICODE = ("Grün→Gelb ✓", "交差点 黄信号", "stop 🚦 go", "שלום", "naïve café")


def message_type_names() -> list[str]:
    """Every message of the interface package, from the .msg files themselves."""
    return sorted(p.stem for p in MSG_DIR.glob("*.msg"))


def message_class(namespaced: str) -> Any:
    """``pkg/msg/Name`` or ``pkg/Name`` to the rclpy class."""
    parts = namespaced.split("/")
    module = importlib.import_module(f"{parts[0]}.msg")
    return getattr(module, parts[-1])


def _class_of(t: d.NamespacedType) -> Any:
    return message_class("/".join([*t.namespaces, t.name]))


def _float(rng: random.Random, typename: str, allow_nan: bool) -> float:
    if allow_nan and rng.random() < 0.25:
        return math.nan
    value = rng.choice([-1.0, 1.0]) * rng.uniform(0.001, 1e4)
    if typename == "float":
        value = struct.unpack("f", struct.pack("f", value))[0]
    return value


def _basic(rng: random.Random, typename: str, allow_nan: bool) -> Any:
    if typename == "boolean":
        return True  # default is False
    if typename in ("float", "double"):
        return _float(rng, typename, allow_nan)
    if typename in ("byte", "octet"):
        return bytes([rng.randint(1, 255)])
    if typename == "char":
        return rng.randint(1, 127)
    lo, hi = _INT_RANGES[typename]
    value = 0
    while value == 0:
        value = rng.randint(lo, hi)
    return value


def _value(rng: random.Random, slot: Any, field_name: str, allow_nan: bool) -> Any:
    if isinstance(slot, d.BasicType):
        return _basic(rng, slot.typename, allow_nan)
    if isinstance(slot, d.AbstractGenericString):
        return rng.choice(_UNICODE)
    if isinstance(slot, d.NamespacedType):
        return make_message(_class_of(slot), rng, allow_nan=allow_nan)
    if isinstance(slot, d.AbstractNestedType):
        if isinstance(slot, d.Array):
            n = slot.size
        else:
            n = rng.randint(2, 3)
            if isinstance(slot, d.BoundedSequence):
                n = min(n, slot.maximum_size)
        return [_value(rng, slot.value_type, field_name, allow_nan) for _ in range(n)]
    raise TypeError(f"field {field_name}: unsupported slot type {slot!r}")


def make_message(cls: Any, rng: random.Random, *, allow_nan: bool = True) -> Any:
    """An instance of ``cls`` with every field set to a non-default value (recursively)."""
    msg = cls()
    for name, slot in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES, strict=True):
        # builtin_interfaces/Time.nanosec must stay below 1e9 to be a valid stamp
        if cls.__name__ in ("Time", "Duration") and name == "nanosec":
            setattr(msg, name, rng.randint(1, 999_999_999))
            continue
        setattr(msg, name, _value(rng, slot, name, allow_nan))
    return msg


def message_for(type_name: str, seed: int = 1234) -> Any:
    """The deterministic test message for ``yieldpred_msgs/msg/<type_name>``."""
    rng = random.Random(f"{seed}:{type_name}")
    return make_message(message_class(f"{PACKAGE}/msg/{type_name}"), rng)


def _same_scalar(a: Any, b: Any) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        fa, fb = float(a), float(b)
        return (math.isnan(fa) and math.isnan(fb)) or fa == fb
    return bool(a == b)


def differences(expected: Any, actual: Any, path: str = "msg") -> list[str]:
    """Every field path where two messages (or values) differ; empty when they are equal."""
    if hasattr(expected, "get_fields_and_field_types"):
        if type(expected) is not type(actual):
            return [f"{path}: type {type(actual).__name__} != {type(expected).__name__}"]
        out: list[str] = []
        for name in expected.get_fields_and_field_types():
            out += differences(getattr(expected, name), getattr(actual, name), f"{path}.{name}")
        return out
    if isinstance(expected, str | bytes) or not hasattr(expected, "__len__"):
        return [] if _same_scalar(expected, actual) else [f"{path}: {actual!r} != {expected!r}"]
    exp, act = list(expected), list(actual)
    if len(exp) != len(act):
        return [f"{path}: length {len(act)} != {len(exp)}"]
    out = []
    for i, (e, a) in enumerate(zip(exp, act, strict=True)):
        out += differences(e, a, f"{path}[{i}]")
    return out


def default_differs(type_name: str) -> list[str]:
    """Fields whose generated value equals the default (should be none)."""
    cls = message_class(f"{PACKAGE}/msg/{type_name}")
    generated, default = message_for(type_name), cls()
    same = []
    for name in cls.get_fields_and_field_types():
        if not differences(getattr(default, name), getattr(generated, name)):
            same.append(name)
    return same


def roundtrip_qos() -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def topic_for(type_name: str) -> str:
    return f"/roundtrip/{type_name}"


def publish_all(seconds: float = 60.0) -> None:
    """Subprocess entry: publish every test message latched, then spin until killed."""
    import rclpy

    rclpy.init()
    node = rclpy.create_node("roundtrip_publisher")
    pubs = []
    for name in message_type_names():
        cls = message_class(f"{PACKAGE}/msg/{name}")
        pub = node.create_publisher(cls, topic_for(name), roundtrip_qos())
        pub.publish(message_for(name))
        pubs.append(pub)
    print("published", len(pubs), flush=True)
    deadline = time.monotonic() + seconds
    try:
        while rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    publish_all(float(sys.argv[1]) if len(sys.argv) > 1 else 60.0)
