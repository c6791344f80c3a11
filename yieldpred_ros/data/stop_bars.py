"""Find the stop bars a map file leaves out, from where queues stand during red.

NGSIM publishes no stop-bar coordinates, and measuring them off aerial photos is tedious. The
front of a standing queue during red is a good proxy: the lead vehicle of each lane stops
with its front bumper at (typically 0.5-2 m behind) the bar. For one approach (intersection I,
direction of travel D, movement M) we take every row of a vehicle that is heading for I with
movement M (its next row with Int_ID != 0 has Int_ID I and Movement M), travels in D, stands
(v < ``standing_speed_mps``) and sees red on the approach's signal group. The queue head of
each (red interval, lane) is the largest along-road front position; the bar lies at a high
percentile of those heads, across the lanes perpendicular to the direction of travel, as wide
as the lateral spread of the standing vehicles (at least one lane).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from yieldpred_ros.core.errors import ConfigError, MapError
from yieldpred_ros.core.types import FloatArray, IntArray, PhaseState, signal_group_for
from yieldpred_ros.data.mapfile import ApproachKey, ApproachSpec, MapSpec, StopBar
from yieldpred_ros.data.ngsim import NgsimTable
from yieldpred_ros.data.signal_timing import SignalTimeline

_UNIT = {1: (1.0, 0.0), 2: (0.0, 1.0), 3: (-1.0, 0.0), 4: (0.0, -1.0)}


@dataclass(frozen=True)
class StopBarConfig:
    """Parameters of the queue-front stop bar estimate."""

    standing_speed_mps: float = 0.3
    """Below this speed a vehicle counts as standing in the queue [m/s]."""
    head_percentile: float = 85.0
    """Percentile of the per-(red, lane) queue-head positions taken as the bar [%]."""
    spread_percentiles: tuple[float, float] = (2.0, 98.0)
    """Percentiles of the standing vehicles' lateral edges that bound the bar [%]."""

    def __post_init__(self) -> None:
        if not self.standing_speed_mps > 0.0:
            raise ConfigError(f"StopBarConfig.standing_speed_mps must be > 0, got {self.standing_speed_mps}")
        if not 0.0 <= self.head_percentile <= 100.0:
            raise ConfigError(
                f"StopBarConfig.head_percentile must be in [0, 100], got {self.head_percentile}"
            )
        lo, hi = self.spread_percentiles
        if not 0.0 <= lo < hi <= 100.0:
            raise ConfigError(f"StopBarConfig.spread_percentiles must be 0 <= lo < hi <= 100, got {lo}, {hi}")


@dataclass(frozen=True)
class StopBarEstimate:
    """A stop bar found from the data, with the evidence behind it."""

    stop_bar: StopBar
    standing_rows: int
    queue_heads: int
    """(red interval, lane) queues whose head was seen."""


def _next_at_intersection(table: NgsimTable) -> tuple[IntArray, IntArray]:
    """Per row: Int_ID and Movement of the vehicle's next row (this one included) inside an
    intersection (Int_ID != 0); 0 where the vehicle enters none later."""
    n = len(table)
    inside = table.int_id != 0
    idx = np.where(inside, np.arange(n), n)
    nxt = np.minimum.accumulate(idx[::-1])[::-1]
    starts, stops = table.vehicle_bounds()
    stop_of_row = np.repeat(stops, stops - starts)
    ok = nxt < stop_of_row
    safe = np.minimum(nxt, n - 1)
    return (
        np.where(ok, table.int_id[safe], 0).astype(np.int64),
        np.where(ok, table.movement[safe], 0).astype(np.int64),
    )


def _unit(spec: ApproachSpec) -> tuple[float, float]:
    if spec.travel_heading_rad is not None:
        return math.cos(spec.travel_heading_rad), math.sin(spec.travel_heading_rad)
    return _UNIT[spec.direction]


def estimate_stop_bar(
    table: NgsimTable,
    spec: ApproachSpec,
    timeline: SignalTimeline,
    config: StopBarConfig | None = None,
    *,
    next_intersection: tuple[IntArray, IntArray] | None = None,
    map_path: str | None = None,
) -> StopBarEstimate:
    """Stop bar of one approach from its standing queues (MapError if none was seen)."""
    cfg = config or StopBarConfig()
    next_int, next_mov = next_intersection or _next_at_intersection(table)
    sg = spec.signal_group if spec.signal_group >= 0 else signal_group_for(spec.direction, spec.movement)
    phase = timeline.phase_at(spec.intersection_id, sg, table.stamp_s)
    red = np.isin(phase, [int(PhaseState.STOP_AND_REMAIN), int(PhaseState.STOP_THEN_PROCEED)])
    sel = (
        (table.direction == spec.direction)
        & (next_int == spec.intersection_id)
        & (next_mov == spec.movement)
        & (table.speed_mps < cfg.standing_speed_mps)
        & red
    )
    rows = np.flatnonzero(sel)
    if rows.size == 0:
        raise MapError(
            f"{spec.key_path}.stop_bar: missing, and no vehicle bound for intersection "
            f"{spec.intersection_id} (direction {spec.direction}, movement {spec.movement}) stood "
            f"(v < {cfg.standing_speed_mps} m/s) during red, so --estimate-stop-bars cannot place it; "
            "give stop_bar in the map",
            path=map_path,
            line=spec.line,
        )
    ux, uy = _unit(spec)
    x, y = table.x_m[rows], table.y_m[rows]
    s_front = x * ux + y * uy
    lateral = -x * uy + y * ux
    half_w = table.width_m[rows] / 2.0
    starts = timeline.groups[spec.intersection_id][sg].starts_s
    red_interval = np.searchsorted(starts, table.stamp_s[rows] + 1e-6, side="right")
    keys = red_interval.astype(np.int64) * 1000 + table.lane_id[rows]
    uniq, inverse = np.unique(keys, return_inverse=True)
    heads: FloatArray = np.full(uniq.shape, -np.inf)
    np.maximum.at(heads, inverse, s_front)
    s_bar = float(np.percentile(heads, cfg.head_percentile))
    lo_p, hi_p = cfg.spread_percentiles
    right = float(np.percentile(lateral - half_w, lo_p))
    left = float(np.percentile(lateral + half_w, hi_p))
    if left - right < spec.lane_width_m:
        mid = (left + right) / 2.0
        left, right = mid + spec.lane_width_m / 2.0, mid - spec.lane_width_m / 2.0

    def point(s: float, lat: float) -> tuple[float, float]:
        return (s * ux - lat * uy, s * uy + lat * ux)

    return StopBarEstimate(
        stop_bar=(point(s_bar, left), point(s_bar, right)),
        standing_rows=int(rows.size),
        queue_heads=int(uniq.size),
    )


def estimate_stop_bars(
    table: NgsimTable, spec: MapSpec, timeline: SignalTimeline, config: StopBarConfig | None = None
) -> dict[ApproachKey, StopBarEstimate]:
    """Estimates for every approach of ``spec`` that has no stop bar."""
    nxt = _next_at_intersection(table)
    return {
        a.key: estimate_stop_bar(table, a, timeline, config, next_intersection=nxt, map_path=spec.path)
        for a in spec.missing_stop_bars()
    }
