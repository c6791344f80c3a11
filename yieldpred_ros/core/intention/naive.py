"""The paper's naive baseline (section V-A, after Liu et al. 2009): pass iff reachable.

"Maximum travel distance within the remaining yellow time" is defined here as: accelerate at
``a_max`` from the current speed until ``v_max`` and hold it (a vehicle already faster holds
its speed), for the remaining yellow ``T``::

    t_a = clip((v_max - v0) / a_max, 0, T)
    d_max = v0 t_a + a_max t_a² / 2 + max(v_max, v0) (T - t_a)

``v_max`` is ``speed_limit_factor`` x the approach's speed limit (drivers rarely exceed the
limit by more than ~10 % while clearing); P(pass) = 1 iff d_max >= distance to bar + margin.
Outside yellow it answers with the same rules as the learned model, so the same metric code
serves both. Its yellow answers are marked source RULE with reason "naive".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.intention.evidence import SPEED, EvidenceColumns, evidence_from_states
from yieldpred_ros.core.intention.model import IntentionArrays, estimates_from_arrays
from yieldpred_ros.core.intention.rules import YELLOW_REMAINING, apply_rules
from yieldpred_ros.core.types import ApproachState, FloatArray, IntentionEstimate, IntentionSource

NAIVE_REASON = "naive"


@dataclass(frozen=True)
class NaiveConfig:
    """Parameters of the reachability rule."""

    #: Maximum acceleration a driver would use to clear the intersection [m/s^2].
    a_max_mps2: float = 2.0
    #: v_max = this x the approach's speed limit.
    speed_limit_factor: float = 1.1
    #: Speed limit [m/s] when a state has none (Lankershim Blvd: 35 mph).
    default_speed_limit_mps: float = 15.65
    #: Extra distance [m] the vehicle must cover beyond the stop bar to count as passing.
    margin_m: float = 0.0

    def validate(self) -> None:
        if not self.a_max_mps2 > 0:
            raise ConfigError(f"a_max_mps2 must be > 0, got {self.a_max_mps2}")
        if not self.speed_limit_factor > 0:
            raise ConfigError(f"speed_limit_factor must be > 0, got {self.speed_limit_factor}")
        if not self.default_speed_limit_mps > 0:
            raise ConfigError(f"default_speed_limit_mps must be > 0, got {self.default_speed_limit_mps}")
        if not np.isfinite(self.margin_m):
            raise ConfigError(f"margin_m must be finite, got {self.margin_m}")


def max_travel_distance(
    speed_mps: FloatArray, remaining_s: FloatArray, v_max_mps: FloatArray, a_max_mps2: float
) -> FloatArray:
    """Distance covered accelerating at a_max up to v_max then holding, over remaining_s."""
    v0 = np.maximum(speed_mps, 0.0)
    T = np.maximum(remaining_s, 0.0)
    t_a = np.clip((v_max_mps - v0) / a_max_mps2, 0.0, T)
    out: FloatArray = v0 * t_a + 0.5 * a_max_mps2 * t_a**2 + np.maximum(v_max_mps, v0) * (T - t_a)
    return out


class NaivePredictor:
    """Pass iff the maximum travel distance in the remaining yellow reaches the stop bar."""

    def __init__(self, config: NaiveConfig | None = None) -> None:
        self.config = config or NaiveConfig()
        self.config.validate()

    @property
    def version(self) -> str:
        c = self.config
        return f"naive-a{c.a_max_mps2:g}-f{c.speed_limit_factor:g}-m{c.margin_m:g}"

    def predict_evidence(self, ev: EvidenceColumns) -> IntentionArrays:
        rules = apply_rules(ev, (SPEED, YELLOW_REMAINING))
        p_pass = rules.p_pass.copy()
        source = rules.source.copy()
        reason = list(rules.reason)
        idx = np.flatnonzero(rules.learned)
        if idx.size:
            c = self.config
            limit = ev.f("speed_limit_mps")[idx]
            limit = np.where(np.isfinite(limit) & (limit > 0), limit, c.default_speed_limit_mps)
            v0, remaining = ev.f("speed_mps")[idx], ev.f("yellow_remaining_s")[idx]
            d = max_travel_distance(v0, remaining, c.speed_limit_factor * limit, c.a_max_mps2)
            p_pass[idx] = (d >= ev.f("distance_to_stop_bar_m")[idx] + c.margin_m).astype(np.float64)
            source[idx] = int(IntentionSource.RULE)
            for k in idx:
                reason[k] = NAIVE_REASON
        p_stop = np.where(np.isfinite(p_pass), 1.0 - p_pass, np.nan)
        return IntentionArrays(p_pass, p_stop, source, reason, np.zeros(len(ev), dtype=bool))

    def predict(self, states: Sequence[ApproachState]) -> list[IntentionEstimate]:
        ev = evidence_from_states(states)
        return estimates_from_arrays(ev, self.predict_evidence(ev))
