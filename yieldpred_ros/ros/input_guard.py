"""Frame-level sanity checks on live perception input (no ROS types; the node reports them).

Per-object problems (NaN fields, negative speed, duplicate ids, off the map) are the
associator's job and come back as its ``reasons``; this guard judges what only a stream can
show: stamps going backwards or repeating, gaps, a flood of objects, track ids churning, and
SPaT for intersections the map does not serve. It never raises: it returns what to do and why.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

from yieldpred_ros.core.types import SpatSnapshot, TrackedObjectFrame

OK, WARN, ERROR = 0, 1, 2


@dataclass(frozen=True)
class Finding:
    category: str
    detail: str
    level: int = WARN


@dataclass
class FrameVerdict:
    """``frame`` is what to process (None: drop it); ``reset`` means time restarted (loop)."""

    frame: TrackedObjectFrame | None
    findings: list[Finding] = field(default_factory=list)
    reset: bool = False


@dataclass
class GuardConfig:
    max_objects: int = 500
    """More objects than this in one frame: the excess (in message order) is dropped."""
    reset_backjump_s: float = 5.0
    """A stamp this far behind the last one is a restarted replay/clock: state is reset."""
    gap_warn_s: float = 1.0
    """A gap between frames longer than this is reported."""
    churn_fraction: float = 0.5
    """Reported when more than this share of a frame's ids were not in the previous frame."""
    churn_min_objects: int = 6


class InputGuard:
    """Remembers the last stamp and ids; judges each new frame and SPaT snapshot."""

    def __init__(self, config: GuardConfig | None = None) -> None:
        self.config = config or GuardConfig()
        self.reset()

    def reset(self) -> None:
        self._last_stamp = -math.inf
        self._last_ids: set[int] = set()
        self._spat_stamp: dict[int, float] = {}

    def check_frame(self, frame: TrackedObjectFrame) -> FrameVerdict:
        cfg = self.config
        verdict = FrameVerdict(frame=frame)
        stamp = frame.stamp_s
        if not math.isfinite(stamp) or stamp <= 0.0:
            verdict.frame = None
            verdict.findings.append(Finding("invalid stamp", f"header.stamp = {stamp!r}; frame dropped"))
            return verdict
        if stamp < self._last_stamp:
            back = self._last_stamp - stamp
            if back >= cfg.reset_backjump_s:
                verdict.reset = True
                verdict.findings.append(
                    Finding("time jumped back", f"{back:.1f} s (replay restarted?); state reset", OK)
                )
                self.reset()
            else:
                verdict.frame = None
                verdict.findings.append(
                    Finding(
                        "timestamp went backwards",
                        f"stamp {stamp:.3f} s is {back:.3f} s before the previous {self._last_stamp:.3f} s;"
                        " frame dropped",
                    )
                )
                return verdict
        elif stamp == self._last_stamp:
            verdict.frame = None
            verdict.findings.append(Finding("repeated stamp", f"stamp {stamp:.3f} s seen twice; dropped"))
            return verdict
        elif math.isfinite(self._last_stamp) and stamp - self._last_stamp > cfg.gap_warn_s:
            verdict.findings.append(
                Finding("input gap", f"{stamp - self._last_stamp:.2f} s without tracked objects", OK)
            )
        objects = frame.objects
        if len(objects) > cfg.max_objects:
            verdict.findings.append(
                Finding(
                    "too many objects",
                    f"{len(objects)} objects > max_objects {cfg.max_objects}; first {cfg.max_objects} kept",
                )
            )
            objects = objects[: cfg.max_objects]
            verdict.frame = TrackedObjectFrame(stamp_s=stamp, objects=objects)
        ids = {int(o.object_id) for o in objects}
        if self._last_ids and len(ids) >= cfg.churn_min_objects:
            new = len(ids - self._last_ids)
            if new > cfg.churn_fraction * len(ids):
                verdict.findings.append(
                    Finding(
                        "track ids jumped",
                        f"{new} of {len(ids)} ids are new since the previous frame (tracker reset?)",
                    )
                )
        self._last_ids = ids
        self._last_stamp = stamp
        return verdict

    def check_spat(self, snapshot: SpatSnapshot, served: Iterable[int]) -> tuple[bool, list[Finding]]:
        """Whether to use one SPaT snapshot, and what was odd about it."""
        iid = snapshot.intersection_id
        served_ids = set(served)
        if served_ids and iid not in served_ids:
            return False, [
                Finding(
                    "spat for unknown intersection",
                    f"intersection {iid} is not in the map (serves {sorted(served_ids)}); ignored",
                )
            ]
        if not math.isfinite(snapshot.stamp_s) or snapshot.stamp_s <= 0.0:
            return False, [
                Finding("invalid spat stamp", f"intersection {iid}: stamp {snapshot.stamp_s!r}; ignored")
            ]
        last = self._spat_stamp.get(iid, -math.inf)
        if snapshot.stamp_s < last - self.config.reset_backjump_s:
            self._spat_stamp[iid] = snapshot.stamp_s  # restarted replay: accept the new timeline
            return True, []
        if snapshot.stamp_s < last:
            return False, [
                Finding(
                    "spat went backwards",
                    f"intersection {iid}: stamp {snapshot.stamp_s:.3f} s before {last:.3f} s; ignored",
                )
            ]
        bad = [m.signal_group for m in snapshot.movements if not math.isfinite(m.time_since_phase_start_s)]
        self._spat_stamp[iid] = snapshot.stamp_s
        if bad:
            return True, [
                Finding(
                    "spat without phase start",
                    f"intersection {iid}: time_since_phase_start is not finite for groups {bad}",
                    OK,
                )
            ]
        return True, []
