"""The six trajectory features of the paper, eqs. (3)-(8), defined once as a CasADi function.

One symbolic definition serves the optimiser (called on SX symbols, so it is inlined) and the
demonstrations (called on numbers), so the features IRL matches are exactly the ones the
optimiser minimises. Every feature is a mean over the ``N`` predicted points ``i = 1..N`` (the
initial state is given, not chosen).

Smoothing of the car-following feature (5), so Newton-type solvers see a C-infinity cost:

* ``h_i = d_i / w_i`` with ``w_i = smax(v_i, v_min)``, a soft maximum. With ``v_min = 1 m/s``
  the paper's two branches (time headway ``d/v`` above ``v_min``, space headway ``d`` below)
  are the same number at ``v_min``, so the blend reproduces (5) everywhere except a
  ``eps_v``-wide band around ``v_min``.
* ``d_i`` (leader's rear minus own front) enters as ``smax(d_i, 0)`` (softplus-like, stays
  positive) and ``1/h^2 = w^2 / (d_eff^2 + c^2)`` is bounded by ``w^2 / c^2``: an overlapping
  leader (perception glitch) gives a large but finite cost instead of a division by zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from yieldpred_ros.core.types import FloatArray

#: Feature names in the order of theta (paper's (a)-(f)).
FEATURE_NAMES: tuple[str, ...] = (
    "speed_limit",
    "acceleration",
    "car_following",
    "heading",
    "lateral_acceleration",
    "stop_position",
)
N_FEATURES = len(FEATURE_NAMES)

#: Features the pass mode uses ((a)-(e)) and the stop mode uses ((b)-(f)).
PASS_MASK: FloatArray = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.0])
STOP_MASK: FloatArray = np.array([0.0, 1.0, 1.0, 1.0, 1.0, 1.0])

#: Leader rear position used when there is no leader [m] (far enough that f3 is ~0).
NO_LEADER_REAR_M = 1.0e4


@dataclass(frozen=True)
class FeatureConfig:
    """Constants inside the feature definitions (shared by optimiser and demonstrations)."""

    v_min_mps: float = 1.0
    """Speed below which car following uses space instead of time headway (eq. 5) [m/s]."""
    v_blend_mps: float = 0.3
    """Width of the soft maximum that blends the two headway branches around v_min [m/s]."""
    gap_smoothing_m: float = 0.5
    """Width of the soft maximum that keeps the gap d_i positive [m]."""
    headway_floor_m: float = 0.5
    """c in w^2/(d^2 + c^2): bounds 1/h^2 for a touching or overlapping leader [m]."""


def _smax(a: ca.SX, b: ca.SX | float, eps: float) -> ca.SX:
    return 0.5 * (a + b + ca.sqrt((a - b) ** 2 + eps**2))


def feature_residuals(
    x: ca.SX,
    v: ca.SX,
    a: ca.SX,
    psi: ca.SX,
    lead_rear: ca.SX,
    has_leader: ca.SX,
    v_lim: ca.SX,
    x_queue: ca.SX,
    stop_mask: ca.SX,
    cfg: FeatureConfig,
) -> list[ca.SX]:
    """Residual blocks ``r_k`` with ``f_k = ||r_k||^2`` (all six features are means of squares).

    The optimiser needs the residual form for its Gauss-Newton Hessian; the features are
    defined from it, so both can never disagree. ``has_leader`` and ``stop_mask`` are 0/1, so
    multiplying the residual by them switches the squared term on and off.
    """
    n = x.shape[0]
    inv_n = 1.0 / math.sqrt(n)
    w = _smax(v, cfg.v_min_mps, cfg.v_blend_mps)
    d_eff = _smax(lead_rear - x, 0.0, cfg.gap_smoothing_m)
    return [
        (v - v_lim) * inv_n,
        a * inv_n,
        has_leader * w / ca.sqrt(d_eff**2 + cfg.headway_floor_m**2) * inv_n,
        psi * inv_n,
        a * ca.sin(psi) * inv_n,
        stop_mask * (x - x_queue) / ca.sqrt(ca.fmax(ca.sum1(stop_mask), 1.0)),
    ]


def build_feature_function(n: int, cfg: FeatureConfig) -> ca.Function:
    """``features(x, v, a, psi, lead_rear, has_leader, v_lim, x_queue, stop_mask) -> f[6]``.

    Vectors have length ``n`` (points 1..N); ``stop_mask[i]`` is 1 before the launch step.
    """
    names = ["x", "v", "a", "psi", "lead_rear", "has_leader", "v_lim", "x_queue", "stop_mask"]
    sizes = [n, n, n, n, n, 1, 1, 1, n]
    syms = [ca.SX.sym(nm, sz) for nm, sz in zip(names, sizes, strict=True)]
    x, v, a, psi, lead, has, v_lim, x_queue, mask = syms
    res = feature_residuals(x, v, a, psi, lead, has, v_lim, x_queue, mask, cfg)
    f = ca.vertcat(*[ca.sumsqr(r) for r in res])
    return ca.Function("features", syms, [f], names, ["f"])


class FeatureEvaluator:
    """Numeric features of a given trajectory (demonstrations, baselines), in numpy
    (:func:`feature_values`; the CasADi ``function`` is kept for symbolic use and checks)."""

    def __init__(self, n: int, cfg: FeatureConfig | None = None) -> None:
        self.n = n
        self.cfg = cfg or FeatureConfig()
        self.function = build_feature_function(n, self.cfg)

    def __call__(
        self,
        x: FloatArray,
        v: FloatArray,
        a: FloatArray,
        psi: FloatArray,
        lead_rear: FloatArray | None,
        v_lim: float,
        x_queue: float,
        stop_mask: FloatArray,
    ) -> FloatArray:
        has = 0.0 if lead_rear is None else 1.0
        lead = np.full(self.n, NO_LEADER_REAR_M) if lead_rear is None else lead_rear
        return feature_values(
            np.asarray(x, dtype=np.float64),
            np.asarray(v, dtype=np.float64),
            np.asarray(a, dtype=np.float64),
            np.asarray(psi, dtype=np.float64),
            np.asarray(lead, dtype=np.float64),
            has,
            v_lim,
            x_queue,
            np.asarray(stop_mask, dtype=np.float64),
            self.cfg,
        )


def _smax_np(a: FloatArray, b: float, eps: float) -> FloatArray:
    out: FloatArray = 0.5 * (a + b + np.sqrt((a - b) ** 2 + eps * eps))
    return out


def feature_values(
    x: FloatArray,
    v: FloatArray,
    a: FloatArray,
    psi: FloatArray,
    lead_rear: FloatArray,
    has_leader: float,
    v_lim: float,
    x_queue: float,
    stop_mask: FloatArray,
    cfg: FeatureConfig,
) -> FloatArray:
    """The six features in numpy, the same formulas as :func:`feature_residuals` (a test checks
    them against the CasADi function); ~10x cheaper to call from Python than the Function."""
    n = x.shape[0]
    w = _smax_np(v, cfg.v_min_mps, cfg.v_blend_mps)
    d_eff = _smax_np(lead_rear - x, 0.0, cfg.gap_smoothing_m)
    f3 = has_leader * has_leader * float(np.sum(w * w / (d_eff * d_eff + cfg.headway_floor_m**2)))
    k = max(float(np.sum(stop_mask)), 1.0)
    out: FloatArray = np.array(
        [
            float(np.sum((v - v_lim) ** 2)) / n,
            float(np.sum(a * a)) / n,
            f3 / n,
            float(np.sum(psi * psi)) / n,
            float(np.sum((a * np.sin(psi)) ** 2)) / n,
            float(np.sum((stop_mask * (x - x_queue)) ** 2)) / k,
        ]
    )
    return out
