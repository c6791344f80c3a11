"""RViz / Foxglove markers of the predictions: a path per published mode, coloured by mode, and
the 95 % position ellipses (``visualization_msgs/MarkerArray``)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from yieldpred_ros import cdr
from yieldpred_ros.conversions.messages import stamp_parts
from yieldpred_ros.core.types import (
    FloatArray,
    IntArray,
    Intention,
    PredictedTrajectory,
)

# --- visualisation --------------------------------------------------------------------

#: RGB of each mode's path: pass green, stop red, unknown grey
MODE_COLOURS: dict[Intention, tuple[float, float, float]] = {
    Intention.PASS: (0.1, 0.8, 0.2),
    Intention.STOP: (0.9, 0.15, 0.1),
    Intention.UNKNOWN: (0.6, 0.6, 0.6),
}


#: one marker as flat field values (``cdr.MessagePlan`` names; ``points``: x, y columns)
MarkerSpec = dict[str, Any]

_ADD, _DELETE, _DELETEALL, _LINE_STRIP, _CYLINDER = 0, 2, 3, 4, 3
"""visualization_msgs/Marker constants (checked against the message in the tests)."""


def _alpha(prob: float) -> float:
    return float(min(1.0, max(0.15, prob if math.isfinite(prob) else 0.15)))


def marker_specs(
    stamp_s: float,
    predictions: Sequence[PredictedTrajectory],
    frame_id: str = "map",
    lifetime_s: float = 0.0,
    line_width_m: float = 0.4,
    deleted: Iterable[tuple[str, int]] = (),
) -> list[MarkerSpec]:
    """The markers of ``trajectory_markers_to_msg``/``_to_cdr`` as flat field values.

    One LINE_STRIP per vehicle and mode (namespace ``pass``/``stop``, id = vehicle id), coloured
    by mode, alpha by the mode's probability (floor 0.15 so an unlikely mode stays visible); a
    strip starts at the first predicted point (trajectories do not repeat the current state).
    With ``lifetime_s`` 0 (the default) a path stays until the next cycle replaces it, so a late
    cycle does not make the paths flicker; the (namespace, id) pairs in ``deleted`` (paths of the
    previous cycle that this one no longer has) get DELETE markers. An empty prediction set
    gives a single DELETEALL. Then the 95 % ellipses (``_ellipse_specs``).
    """
    if not predictions:
        return [{"header.frame_id": frame_id, "action": _DELETEALL}]
    head = _header(stamp_s, frame_id)
    l_sec, l_nsec = math.floor(lifetime_s), round((lifetime_s - math.floor(lifetime_s)) * 1e9)
    life = {"lifetime.sec": int(l_sec), "lifetime.nanosec": int(min(l_nsec, 999_999_999))}
    out: list[MarkerSpec] = []
    for p in predictions:
        r, g, b = MODE_COLOURS.get(p.mode, MODE_COLOURS[Intention.UNKNOWN])
        x, y = np.asarray(p.x_m, dtype=np.float64), np.asarray(p.y_m, dtype=np.float64)
        ok = np.isfinite(x) & np.isfinite(y)
        out.append(
            {
                **head,
                "ns": p.mode.name.lower(),
                "id": int(p.vehicle_id) % 2**31,
                "type": _LINE_STRIP,
                "action": _ADD,
                "pose.orientation.w": 1.0,
                "scale.x": float(line_width_m),
                "color.r": r,
                "color.g": g,
                "color.b": b,
                "color.a": _alpha(float(p.probability)),
                **life,
                "points": {"x": x[ok], "y": y[ok]},
            }
        )
    out += _ellipse_specs(predictions, head, life)
    return out + _deletes(head, deleted)


def _header(stamp_s: float, frame_id: str) -> MarkerSpec:
    sec, nanosec = stamp_parts(stamp_s)
    return {"header.stamp.sec": sec, "header.stamp.nanosec": nanosec, "header.frame_id": frame_id}


def _deletes(head: MarkerSpec, keys: Iterable[tuple[str, int]]) -> list[MarkerSpec]:
    """DELETE markers for the (namespace, id) pairs of paths and ellipses no longer drawn."""
    return [{**head, "ns": ns, "id": int(mid), "action": _DELETE} for ns, mid in keys]


def trajectory_markers_to_msg(
    stamp_s: float,
    predictions: Sequence[PredictedTrajectory],
    marker_types: Any,
    frame_id: str = "map",
    lifetime_s: float = 0.0,
    line_width_m: float = 0.4,
    deleted: Iterable[tuple[str, int]] = (),
) -> Any:
    """visualization_msgs/MarkerArray of the predicted paths and ellipses (``marker_specs``), as
    rclpy objects. ``marker_types`` needs ``Marker``, ``MarkerArray`` and ``Point`` attributes
    of rclpy classes (``visualization_msgs.msg``/``geometry_msgs.msg``). The node publishes
    ``trajectory_markers_to_cdr``, the same message as bytes (~3 x faster to build)."""
    Marker, MarkerArray, Point = marker_types.Marker, marker_types.MarkerArray, marker_types.Point
    out = MarkerArray()
    markers = []
    for spec in marker_specs(stamp_s, predictions, frame_id, lifetime_s, line_width_m, deleted):
        m = Marker()
        for name, value in spec.items():
            if name == "points":
                m.points = [
                    Point(x=float(x), y=float(y), z=0.0) for x, y in zip(value["x"], value["y"], strict=True)
                ]
                continue
            *path, leaf = name.split(".")
            obj = m
            for part in path:
                obj = getattr(obj, part)
            setattr(obj, leaf, value)
        markers.append(m)
    out.markers = markers
    return out


@lru_cache(maxsize=1)
def _marker_plan() -> cdr.MessagePlan:
    from yieldpred_ros.typestore import yieldpred_typestore

    # the one .msg default a Marker holds: geometry_msgs/Quaternion's w 1
    return cdr.MessagePlan(
        yieldpred_typestore(), "visualization_msgs/msg/Marker", {"pose.orientation.w": 1.0}
    )


def trajectory_markers_to_cdr(
    stamp_s: float,
    predictions: Sequence[PredictedTrajectory],
    frame_id: str = "map",
    lifetime_s: float = 0.0,
    line_width_m: float = 0.4,
    deleted: Iterable[tuple[str, int]] = (),
) -> bytes:
    """``trajectory_markers_to_msg`` serialised (the bytes rclpy would publish), without one
    rclpy object per marker and point: the layout comes from the typestore's Marker definition
    (``cdr.MessagePlan``)."""
    return _encode(marker_specs(stamp_s, predictions, frame_id, lifetime_s, line_width_m, deleted))


def trajectory_markers_update_cdr(
    stamp_s: float,
    predictions: Sequence[PredictedTrajectory],
    shown_before: set[tuple[str, int]],
    frame_id: str = "map",
    line_width_m: float = 0.4,
) -> tuple[bytes, set[tuple[str, int]]]:
    """One cycle's markers for a publisher that keeps what it drew: (the serialised
    MarkerArray with DELETE markers for what ``shown_before`` has and this cycle does not, the
    (namespace, id) this cycle draws) — ``trajectory_markers_to_cdr`` with ``deleted`` from
    ``marker_keys``, each ellipse computed once."""
    specs = marker_specs(stamp_s, predictions, frame_id, line_width_m=line_width_m)
    shown = {(sp["ns"], sp["id"]) for sp in specs if sp["action"] == _ADD}
    if predictions:
        specs += _deletes(_header(stamp_s, frame_id), sorted(shown_before - shown))
    return _encode(specs), shown


def _encode(specs: Sequence[MarkerSpec]) -> bytes:
    plan = _marker_plan()
    w = cdr.Writer()
    w.uint32(len(specs))
    for spec in specs:
        plan.encode(w, spec)
    return w.getvalue()


def marker_keys(predictions: Sequence[PredictedTrajectory]) -> set[tuple[str, int]]:
    """The (namespace, id) of every path and ellipse ``trajectory_markers_to_msg`` draws."""
    keys = {(p.mode.name.lower(), int(p.vehicle_id) % 2**31) for p in predictions}
    return keys | {(ns, mid) for ns, mid, *_ in _ellipses(predictions)}


# --- uncertainty ellipses (issue 15 item 3) ------------------------------------------------

ELLIPSE_LEVEL_CHI2 = 5.991464547107979
"""Squared Mahalanobis radius of the drawn ellipses: the 95 % region of a 2-D Gaussian."""
ELLIPSE_EVERY_S = 1.0
"""An ellipse at every this much horizon (1, 2, 3 s; the horizons ``evaluate`` scores)."""


_Ellipse = tuple[str, int, int, float, float, float, float, float]


def _ellipses(predictions: Sequence[PredictedTrajectory]) -> list[_Ellipse]:
    """(ns, id, prediction index, x, y, yaw, semi-major, semi-minor) of every 95 % ellipse:
    namespace ``<mode>_ellipse_<horizon>s``, id the vehicle's, as the paths'. The eigen-
    decompositions of all predictions' chosen points at once (one numpy pass per cycle)."""
    rows: list[tuple[int, int, float]] = []  # (prediction index, point index, horizon)
    covs: list[FloatArray] = []
    picks: dict[tuple[int, float, float], tuple[IntArray, FloatArray]] = {}
    for i, p in enumerate(predictions):
        cov = p.position_cov
        if cov is None or not len(p.t_s):
            continue
        t = np.asarray(p.t_s, dtype=np.float64)
        key = (len(t), float(t[0]), float(t[-1]))  # one horizon pattern for (almost) all
        got = picks.get(key)
        if got is None:
            want = ELLIPSE_EVERY_S * np.arange(1, math.floor(t[-1] / ELLIPSE_EVERY_S + 1e-6) + 1)
            got = picks[key] = (np.clip(np.searchsorted(t, want - 1e-6), 0, len(t) - 1), want)
        idx, want = got
        covs.append(np.asarray(cov, dtype=np.float64)[idx])
        rows += [(i, int(j), float(h)) for j, h in zip(idx, want, strict=True)]
    if not rows:
        return []
    c = np.concatenate(covs)
    a, b, d = c[:, 0, 0], c[:, 0, 1], c[:, 1, 1]
    mid, rad = 0.5 * (a + d), np.sqrt((0.5 * (a - d)) ** 2 + b * b)
    major = np.sqrt(np.maximum(mid + rad, 0.0) * ELLIPSE_LEVEL_CHI2).tolist()
    minor = np.sqrt(np.maximum(mid - rad, 0.0) * ELLIPSE_LEVEL_CHI2).tolist()
    yaw = (0.5 * np.arctan2(2.0 * b, a - d)).tolist()
    out = []
    names: dict[tuple[Intention, float], str] = {}
    for k, (i, j, h) in enumerate(rows):
        p = predictions[i]
        x, y = float(p.x_m[j]), float(p.y_m[j])
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(major[k]):
            ns = names.get((p.mode, h))
            if ns is None:
                ns = names[(p.mode, h)] = f"{p.mode.name.lower()}_ellipse_{h:g}s"
            out.append((ns, int(p.vehicle_id) % 2**31, i, x, y, yaw[k], major[k], minor[k]))
    return out


def _ellipse_specs(
    predictions: Sequence[PredictedTrajectory], head: MarkerSpec, life: MarkerSpec
) -> list[MarkerSpec]:
    """A flat CYLINDER per ellipse (RViz and Foxglove draw a cylinder with unequal x/y scale
    as an elliptic disc), the path's colour at a third of its alpha."""
    out: list[MarkerSpec] = []
    for ns, mid, i, x, y, yaw, major, minor in _ellipses(predictions):
        p = predictions[i]
        r, g, b = MODE_COLOURS.get(p.mode, MODE_COLOURS[Intention.UNKNOWN])
        out.append(
            {
                **head,
                "ns": ns,
                "id": mid,
                "type": _CYLINDER,
                "action": _ADD,
                "pose.position.x": x,
                "pose.position.y": y,
                "pose.orientation.z": math.sin(yaw / 2.0),
                "pose.orientation.w": math.cos(yaw / 2.0),
                "scale.x": max(2.0 * major, 1e-3),
                "scale.y": max(2.0 * minor, 1e-3),
                "scale.z": 0.05,
                "color.r": r,
                "color.g": g,
                "color.b": b,
                "color.a": _alpha(float(p.probability)) / 3.0,
                **life,
            }
        )
    return out


def rclpy_marker_namespace() -> Any:
    """``Marker``/``MarkerArray``/``Point``/``Time`` rclpy classes for trajectory_markers_to_msg."""
    import importlib
    from types import SimpleNamespace

    vis = importlib.import_module("visualization_msgs.msg")
    geo = importlib.import_module("geometry_msgs.msg")
    bi = importlib.import_module("builtin_interfaces.msg")
    return SimpleNamespace(Marker=vis.Marker, MarkerArray=vis.MarkerArray, Point=geo.Point, Time=bi.Time)
