"""A rosbags typestore that knows ROS 2 Jazzy's standard types and yieldpred_msgs.

The custom types are registered from the same ``.msg`` files colcon builds, so a bag written
offline and a live node use one definition. The files are found in the installed interface
package (``<prefix>/share/yieldpred_msgs/msg``) or, in a source checkout, in ``msg_defs/msg``.
"""

from __future__ import annotations

import os
import sys
from functools import cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from yieldpred_ros.core.errors import YieldpredError

PACKAGE = "yieldpred_msgs"


def msg_dir() -> Path:
    """Directory holding yieldpred_msgs' ``.msg`` files."""
    candidates = [Path(__file__).resolve().parents[2] / "msg_defs" / "msg"]
    prefixes = [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]
    candidates += [Path(p) / "share" / PACKAGE / "msg" for p in prefixes if p]
    for c in candidates:
        if any(c.glob("*.msg")):
            return c
    raise YieldpredError(
        f"cannot find the {PACKAGE} .msg files; looked in: " + ", ".join(str(c) for c in candidates)
    )


@cache
def yieldpred_typestore() -> Typestore:
    """Jazzy typestore with every yieldpred_msgs type registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{PACKAGE}/msg/{path.stem}"))
    store.register(types)
    return store
