"""Stop target ``x_queue`` and launch step ``i_launch`` of the stop mode (paper's f6).

Queue position (front bumper of vehicle ``n`` counted from the bar, ``n = 0`` first)::

    x_queue(0) = -stop_line_setback
    x_queue(n) = x_queue_leader - leader_length - standstill_gap       (leader queued)
    x_queue(n) = leader_front - leader_length - standstill_gap         (leader standing)

A leader is "queued" when it stands upstream of the bar or its own stop-mode target is set
(it is predicted to stop); otherwise the vehicle is first in the queue. This is the jam-density
form of the shock-wave model: the queue grows upstream by one vehicle length plus the
standstill gap per queued vehicle.

Launch (shock-wave start-up): the start wave travels upstream at ``w = spacing / h_s``, so the
``n``-th queued vehicle starts at::

    t_launch(n) = t_red_end + t_lost + n * h_s        (= t_red_end + t_lost + |x_queue| / w)

and ``i_launch = min(N, ceil((t_launch - now) / tau))``. The red end is ``now +
phase_remaining`` when red, ``now + yellow_remaining + red_duration`` during yellow (the red
duration is not in the current phase's SPaT), and unknown (no stop target) on green.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from yieldpred_ros.core.types import ApproachState


@dataclass(frozen=True)
class QueueConfig:
    """Constants of the queue model."""

    standstill_gap_m: float = 2.0
    """Gap between queued vehicles at standstill [m]."""
    stop_line_setback_m: float = 1.0
    """Where the first vehicle's front bumper stops, upstream of the bar [m]."""
    startup_headway_s: float = 1.8
    """Discharge headway h_s between consecutive launches [s]."""
    startup_lost_time_s: float = 1.0
    """Reaction time of the first vehicle after the red ends [s]."""
    red_duration_s: float = 30.0
    """Assumed red duration when only the yellow's remaining time is known [s]."""
    standing_speed_mps: float = 0.5
    """Below this a vehicle counts as standing [m/s]."""


@dataclass(frozen=True)
class QueueSlot:
    """One vehicle's stop target."""

    x_queue_m: float
    """Front-bumper stop position (road s) [m]."""
    position: int
    """0 = first at the bar."""
    t_launch_s: float
    """Predicted launch time [s of data time]; inf if unknown."""


def red_end_time(state: ApproachState, cfg: QueueConfig) -> float:
    """Absolute end of the red facing ``state``, from its SPaT fields (inf if unknown)."""
    now = state.stamp_s
    if state.phase.is_red and math.isfinite(state.phase_remaining_s):
        return now + state.phase_remaining_s
    if state.phase.is_yellow:
        rem = state.yellow_remaining_s if math.isfinite(state.yellow_remaining_s) else state.phase_remaining_s
        if math.isfinite(rem):
            return now + rem + cfg.red_duration_s
    return math.inf


def queue_slot(
    state: ApproachState,
    leader: ApproachState | None,
    leader_slot: QueueSlot | None,
    red_end_s: float,
    cfg: QueueConfig,
) -> QueueSlot:
    """This vehicle's slot behind ``leader`` (``leader_slot`` if the leader is predicted to stop)."""
    if leader is not None and leader.distance_to_stop_bar_m > 0.0:
        behind = leader.length_m + cfg.standstill_gap_m
        if leader.speed_mps < cfg.standing_speed_mps:
            pos = 0 if leader_slot is None else leader_slot.position
            x_q, n = -leader.distance_to_stop_bar_m - behind, pos + 1
        elif leader_slot is not None:
            x_q, n = leader_slot.x_queue_m - behind, leader_slot.position + 1
        else:
            x_q, n = -cfg.stop_line_setback_m, 0
    else:
        x_q, n = -cfg.stop_line_setback_m, 0
    t_launch = red_end_s + cfg.startup_lost_time_s + n * cfg.startup_headway_s
    return QueueSlot(x_q, n, t_launch)


def launch_step(t_launch_s: float, now_s: float, n: int, dt_s: float) -> int:
    """``i_launch = min(N, ceil((t_launch - now) / tau))``, at least 0."""
    if not math.isfinite(t_launch_s):
        return n
    return max(0, min(n, math.ceil((t_launch_s - now_s) / dt_s - 1e-9)))
