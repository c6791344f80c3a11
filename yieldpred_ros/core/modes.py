"""Which modes a vehicle's trajectories are published in, and with what probabilities.

* past the stop bar, or on green: PASS only, probability 1 (rule);
* yellow: PASS and STOP with the intention's probabilities (rule P = 1/0 without one: it can
  reach the bar within the remaining yellow at its current speed -> PASS);
* red, upstream of the bar: STOP with the intention's P(stop) (1 without one), plus PASS only
  if the intention gives it a non-zero probability;
* no usable signal state (SPaT missing, stale or UNAVAILABLE), upstream of the bar: PASS and
  STOP with probability 0.5 each (nothing says which; never PASS p = 1).

``intention_modes`` is that table. ``with_cannot_stop`` then moves the share of the STOP
hypothesis that physics says cannot or does not stop before the bar (the red-light model's
stopping term, ``core.red_light.p_no_stop``) to PASS: P(PASS) = P(pass) + P(stop) x P(no stop).
The intention is the driver's choice; the published modes are what the vehicle will do, and a
driver who chose to stop 10 m before the bar at 15 m/s on red goes through anyway. The
red-light risk is computed from the intention's own P(pass) (``intention_modes``), so the stopping
term is not counted twice. Plain Python, no ROS.
"""

from __future__ import annotations

import math

from yieldpred_ros.core.types import ApproachState, Intention, IntentionEstimate, IntentionSource

Modes = list[tuple[Intention, float]]

MIN_CANNOT_STOP_P = 0.05
"""A PASS hypothesis is added (on red, where the intention has none) only when the physics
gives it at least this probability: every vehicle on red would otherwise get a second solve for
a probability of ~0.5 %."""


def intention_modes(state: ApproachState, est: IntentionEstimate | None) -> Modes:
    """Modes and probabilities from the signal state and the intention alone (module docstring)."""
    learned = est is not None and est.source != IntentionSource.NONE and math.isfinite(est.p_pass)
    if state.distance_to_stop_bar_m <= 0.0 or state.phase.is_green:
        return [(Intention.PASS, 1.0)]
    if state.phase.is_yellow:
        if learned and est is not None:
            return [(Intention.PASS, est.p_pass), (Intention.STOP, est.p_stop)]
        rem = state.yellow_remaining_s if math.isfinite(state.yellow_remaining_s) else 0.0
        p = 1.0 if state.speed_mps * rem >= state.distance_to_stop_bar_m else 0.0
        return [(Intention.PASS, p), (Intention.STOP, 1.0 - p)]
    if state.phase.is_red:
        if learned and est is not None and est.p_pass > 0.0:
            return [(Intention.PASS, est.p_pass), (Intention.STOP, est.p_stop)]
        return [(Intention.STOP, 1.0 if not learned or est is None else est.p_stop)]
    return [(Intention.PASS, 0.5), (Intention.STOP, 0.5)]


def pass_probability(modes: Modes) -> float:
    """The PASS hypothesis' probability in ``modes`` (0 without one)."""
    return next((p for m, p in modes if m == Intention.PASS), 0.0)


def with_cannot_stop(modes: Modes, p_no_stop: float, min_p: float = MIN_CANNOT_STOP_P) -> Modes:
    """``modes`` with the STOP share that cannot stop (``p_no_stop``) moved to PASS; unchanged
    when there is no STOP hypothesis, nothing to move, or the PASS probability would stay below
    ``min_p`` where there was no PASS hypothesis."""
    if not (math.isfinite(p_no_stop) and p_no_stop > 0.0) or all(m != Intention.STOP for m, _ in modes):
        return modes
    p_pass = pass_probability(modes)
    p = p_pass + (1.0 - p_pass) * min(p_no_stop, 1.0)
    had_pass = any(m == Intention.PASS for m, _ in modes)
    if not had_pass and p < min_p:
        return modes
    return [(Intention.PASS, p), (Intention.STOP, 1.0 - p)]
