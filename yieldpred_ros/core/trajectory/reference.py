"""A driver's own reference speed: what the PASS mode's speed feature (a) pulls towards.

The paper's feature (a) is the deviation from the speed limit. Drivers do not cruise at the
limit: the simulator's desired speeds spread by 7-8 % around 0.95-1.02 x the limit, and a real
corridor's more. A cost that pulls every driver to the limit makes the pass mode speed up slow
cruisers and slow down fast ones, and is why constant velocity beat the pass mode on vehicles
that went through (issue 11). The observed reference is the highest speed the vehicle was seen
at over the last ``window_s``, unless it is still getting up to speed (its speed trend over
``trend_window_s`` above ``accel_mps2``: a queue discharging on green), when the limit is kept;
either way no higher than the speed ceiling.

One function serves the predictor (from the vehicle's observed history, causal) and the IRL
demonstrations (from the track's rows up to the demonstration's start), so the cost is learned
with the reference it is used with. Numpy and two compiled kernels (``kernels``), no ROS.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from yieldpred_ros.core.trajectory.kernels import kernel_array, trend_k, window_max_k
from yieldpred_ros.core.types import FloatArray

KINDS = ("limit", "observed")


def trailing_mean(t: FloatArray, v: FloatArray, window_s: float) -> FloatArray:
    """Each speed replaced by the mean of the speeds observed over the ``window_s`` up to it
    (causal; ``t`` ascending): the observed reference's highest speed is then not the highest
    noise sample of a tracker whose speeds are noisy."""
    t, v = np.asarray(t, dtype=np.float64), np.asarray(v, dtype=np.float64)
    if len(v) < 2 or not window_s > 0.0:
        return v
    csum = np.concatenate(([0.0], np.cumsum(v)))
    first = np.searchsorted(t, t - window_s + 1e-9, side="left")
    upto = np.arange(1, len(v) + 1)
    out: FloatArray = (csum[upto] - csum[first]) / (upto - first)
    return out


@dataclass(frozen=True)
class ReferenceSpeedConfig:
    """How the PASS mode's target speed is chosen (saved with the weights it was learned with)."""

    kind: str = "observed"
    """"limit" (the paper's feature (a)) or "observed" (module docstring)."""
    window_s: float = 4.0
    """How far back the highest observed speed is taken [s]."""
    trend_window_s: float = 1.0
    """Window of the least-squares speed trend [s]."""
    accel_mps2: float = 0.3
    """Above this trend the vehicle is still getting up to speed: the limit is its target."""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"reference speed kind must be one of {', '.join(KINDS)}, not {self.kind!r}")
        for name in ("window_s", "trend_window_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"reference speed {name} must be a positive time in seconds, not {value!r}")
        if not math.isfinite(self.accel_mps2):
            raise ValueError(f"reference speed accel_mps2 must be finite, not {self.accel_mps2!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Any) -> ReferenceSpeedConfig:
        """From a weights file's ``config.irl.reference``; files without one learned against the
        limit."""
        if data is None:
            return cls(kind="limit")
        if not isinstance(data, dict):
            raise ValueError(f"reference speed must be a mapping, not {type(data).__name__}")
        unknown = set(data) - {f.name for f in fields(cls)}
        if unknown:
            raise ValueError(f"reference speed has unknown keys: {', '.join(sorted(unknown))}")
        return cls(**data)


LIMIT = ReferenceSpeedConfig(kind="limit")


def speed_trend(t: FloatArray, v: FloatArray, now_s: float, window_s: float) -> float | None:
    """Least-squares slope of the speeds ``v`` at times ``t`` over ``window_s`` up to ``now_s``;
    None with fewer than 3 points or under half a window."""
    slope = trend_k(kernel_array(t), kernel_array(v), float(now_s), float(window_s))
    return None if math.isnan(slope) else slope


def reference_speed(
    t: FloatArray, v: FloatArray, now_s: float, ceiling: float, cfg: ReferenceSpeedConfig
) -> float:
    """The target speed at ``now_s`` from the speeds ``v`` observed at times ``t`` (up to and
    including ``now_s``; later rows are ignored), or NaN for "the limit" (``kind`` "limit", too
    little history, or still accelerating). ``ceiling``: the highest target allowed [m/s]."""
    if cfg.kind == "limit":
        return math.nan
    t, v = kernel_array(t), kernel_array(v)
    trend = trend_k(t, v, float(now_s), cfg.trend_window_s)
    if math.isnan(trend) or trend > cfg.accel_mps2:
        return math.nan
    top = window_max_k(t, v, float(now_s), cfg.window_s)
    if math.isnan(top):
        return math.nan
    return min(top, ceiling) if math.isfinite(ceiling) else top
