"""A turning vehicle's path through the junction, from the map's own approaches.

Past the stop bar the approach's axis no longer describes the road for a vehicle that turns.
When its measured heading is already ``TURN_MIN_HEADING_RAD`` or more off the axis, it is taken
to be turning that way, left or right, by a quarter turn, onto the road of the intersection's
approach that runs in the direction it turns to (that approach's traffic crosses the junction
the same way; its axis, continued past its stop bar, is the departure road). The path is the
quadratic Bezier curve from the vehicle along its heading to the corner where that heading meets
the departure axis, and out along the axis as far from the corner as the vehicle is; then
straight on. Along it the speed is held to what a comfortable lateral acceleration allows on the
curve (``TURN_LATERAL_ACCEL_MPS2``). Map data the file already has; no lanelets through the
junction are needed. Numpy only, no ROS.
"""

from __future__ import annotations

import math

import numpy as np

from yieldpred_ros.core.geometry import Approach, IntersectionMap, wrap_angle
from yieldpred_ros.core.types import FloatArray

TURN_MIN_HEADING_RAD = 0.15
"""A moving vehicle past the bar at least this far off its approach's axis is turning. On the
real CommonRoad clips 0.3 and 0.08 were worse (``tools/real_check.sh``'s bags, dev script)."""
TURN_LATERAL_ACCEL_MPS2 = 3.0
"""The lateral acceleration the speed on the curve is held to (about 0.3 g, a comfortable
turn); 2 and 4 m/s^2 were tried beside it on the same clips."""
TURN_BRAKE_MPS2 = 3.0
"""The hardest deceleration the curve's speed cap asks for [m/s^2]."""
_MAX_CORNER_M = 60.0
_CURVE_SAMPLES = 201
_STRAIGHT_M = 200.0


def exit_approach(imap: IntersectionMap, ap: Approach, side: float) -> Approach | None:
    """The approach of ``ap``'s intersection whose travel heading is a quarter turn to the left
    (``side`` > 0) or right of ``ap``'s, within 35 degrees; None when the map has none."""
    want = ap.heading_rad + math.copysign(math.pi / 2.0, side)
    best: tuple[float, Approach] | None = None
    for e in imap.approaches:
        if e.intersection_id != ap.intersection_id:
            continue
        off = abs(wrap_angle(e.heading_rad - want))
        if off < math.radians(35.0) and (best is None or off < best[0]):
            best = (off, e)
    return best[1] if best is not None else None


def turn_curve(
    ap: Approach, exit_ap: Approach, s0: float, l0: float, psi0: float
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """The turn from (``s0``, ``l0``) heading ``psi0`` (``ap``'s road frame) onto ``exit_ap``'s
    axis, densely sampled: (s, l, arc length), with a long straight run on the axis after it.
    None when the heading does not meet the axis ahead within 60 m."""
    qs, ql = ap.to_road(*exit_ap.to_map(0.0, 0.0))
    rel = wrap_angle(exit_ap.heading_rad - ap.heading_rad)
    ux, uy = math.cos(rel), math.sin(rel)
    hx, hy = math.cos(psi0), math.sin(psi0)
    det = -hx * uy + hy * ux  # (s0, l0) + t (hx, hy) = (qs, ql) + r (ux, uy)
    if abs(det) < 1e-6:
        return None
    bx, by = qs - s0, ql - l0
    t = (-bx * uy + by * ux) / det
    if not 0.5 < t < _MAX_CORNER_M:
        return None
    cs, cl = s0 + t * hx, l0 + t * hy
    es, el = cs + t * ux, cl + t * uy
    tau = np.linspace(0.0, 1.0, _CURVE_SAMPLES)
    w0, w1, w2 = (1.0 - tau) ** 2, 2.0 * (1.0 - tau) * tau, tau**2
    run = np.linspace(0.0, _STRAIGHT_M, 201)[1:]
    s = np.concatenate([w0 * s0 + w1 * cs + w2 * es, es + run * ux])
    lat = np.concatenate([w0 * l0 + w1 * cl + w2 * el, el + run * uy])
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(s), np.diff(lat)))])
    return s, lat, arc


def along_curve(
    s: FloatArray,
    lat: FloatArray,
    arc: FloatArray,
    steps: FloatArray,
    v0: float,
    dt: float,
    lateral_accel_mps2: float = TURN_LATERAL_ACCEL_MPS2,
    brake_mps2: float = TURN_BRAKE_MPS2,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """A solved path's step lengths ``steps`` laid along the curve (``turn_curve``), each step's
    speed held to sqrt(lateral accel / curvature) there, braking no harder than ``brake_mps2``
    to reach it: (s, l, heading, speed, acceleration) per step, in the curve's road frame."""
    heading = np.unwrap(np.arctan2(np.gradient(lat), np.gradient(s)))
    curvature = np.abs(np.gradient(heading) / np.maximum(np.gradient(arc), 1e-9))
    n = len(steps)
    dist, v = np.empty(n), np.empty(n)
    d, v_prev = 0.0, max(v0, 0.0)
    for k in range(n):
        kappa = float(np.interp(d, arc, curvature))
        v_cap = math.sqrt(lateral_accel_mps2 / kappa) if kappa > 1e-6 else math.inf
        v[k] = min(steps[k] / dt, max(v_cap, v_prev - brake_mps2 * dt))
        d += v[k] * dt
        dist[k] = d
        v_prev = v[k]
    accel = np.diff(v, prepend=max(v0, 0.0)) / dt
    return (
        np.interp(dist, arc, s),
        np.interp(dist, arc, lat),
        np.interp(dist, arc, heading),
        v,
        accel,
    )
