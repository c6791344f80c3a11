"""The paper's baseline: constant speed and constant heading over the horizon (road frame)."""

from __future__ import annotations

import numpy as np

from yieldpred_ros.core.types import FloatArray


def constant_velocity(
    x0: float, y0: float, v0: float, psi0: float, n: int, dt_s: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Front-bumper ``(s, l, v)`` at points 1..N; NaN speed counts as standing."""
    v = 0.0 if not np.isfinite(v0) else max(v0, 0.0)
    psi = 0.0 if not np.isfinite(psi0) else psi0
    t = dt_s * np.arange(1, n + 1, dtype=np.float64)
    return x0 + v * np.cos(psi) * t, y0 + v * np.sin(psi) * t, np.full(n, v)
