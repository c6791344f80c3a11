"""The paper's trajectory optimisation problem (2), built once in CasADi and solved many times.

States ``(x, y, v, a, psi)`` in the approach's road frame: ``x`` the front bumper's ``s``
(0 at the stop bar, increasing with travel), ``y`` the lateral offset, ``psi`` the heading
relative to the road. Controls are jerk ``j`` and heading rate ``omega`` so that every bound
is drivable. Dynamics (forward Euler, ``tau = 0.1 s``)::

    x+ = x + v tau cos(psi)   y+ = y + v tau sin(psi)   v+ = v + a tau
    a+ = a + j tau            psi+ = psi + omega tau

Cost: ``w^T f + r_j mean(j^2) + r_w mean(omega^2) + penalty(slack)`` with the six features
of ``features.py`` (``w`` = theta / normaliser, mode mask and lambda applied). The tiny
control regularisers make the Hessian regular where the paper's cost leaves the last controls
free. Stop mode caps ``x_i <= x_queue`` before launch through a slack with a heavy penalty
(soft: a vehicle that cannot stop in time still gets a drivable, minimally overshooting path).

Split (why): the lateral states only reach the longitudinal cost through ``cos psi`` in the
``x`` update and ``sin psi`` in f5, and ``|psi|`` is a few hundredths of a radian. Solving
one 5-state problem is ~3x the variables of the longitudinal one and misses the 1 ms budget,
so each solve is two small multiple-shooting NLPs, one block-coordinate pass:

1. lateral ``(psi; omega)``: ``w4 f4 + w5 f5 + r_w mean(omega^2)`` with ``a`` fixed to the
   warm start's accelerations (or the observed one, released to 0 at the jerk bound);
2. longitudinal ``(x, v, a; j, slack)``: ``w1 f1 + w2 f2 + w3 f3 + w5 f5 + w6 f6 + ...``
   with ``psi`` fixed to step 1's result, so its dynamics are exact and linear.

``y`` then follows from the dynamics. The reported objective is the full cost of the final
trajectory (not of the sub-problems).

Fast path (``SolverSettings.method = "condensed"``, default): both sub-problems condensed to
their controls (with heading fixed the longitudinal dynamics are linear, so ``x, v, a`` are
affine in the jerk) and solved by Gauss-Newton SQP in numpy with dense QPs, see
``condensed.py``; the optimum is the same, only its posing to the solver differs. The
multiple-shooting NLPs above stay as the reference: IPOPT with the exact Hessian
(``method = "ipopt"``, what the tests and ``tools/bench_trajectory.py`` compare the condensed
objective with, so they also check the condensing) and ``sqpmethod`` + ``qrqp`` with a
Gauss-Newton Hessian (``method = "sqpmethod"``, the former fast path and the condensed path's
fallback on failure). All nlpsol settings live in ``SolverSettings`` and become solver options
in one place, ``SolverSettings.to_options``.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.trajectory import kernels
from yieldpred_ros.core.trajectory.condensed import (
    COMPILED_GN,
    DenseQp,
    LatResidual,
    LonResidual,
    blas_single_threaded,
    compiled_settings,
    daqp_compiled_available,
    gauss_newton,
    gn_status,
    lat_setup,
    lon_finish,
    lon_setup,
    single_threaded_blas,
    solve_problem_k,
)
from yieldpred_ros.core.trajectory.features import (
    NO_LEADER_REAR_M,
    FeatureConfig,
    feature_residuals,
    feature_values,
)
from yieldpred_ros.core.trajectory.kernels import shift_warm_k
from yieldpred_ros.core.types import FloatArray

#: Cap used where the stop-position constraint is inactive [m].
NO_CAP_M = 1.0e4


@dataclass(frozen=True)
class SolverSettings:
    """Solver choice and its settings; ``to_options`` is the only place that makes options."""

    method: str = "condensed"
    """``condensed`` (fast path: the sub-problems condensed to the controls, Gauss-Newton SQP
    in numpy, see ``condensed.py``), ``sqpmethod`` (the multiple-shooting NLPs with ``qpsol``)
    or ``ipopt`` (reference, on the multiple-shooting NLPs)."""
    qpsol: str = "qrqp"
    """QP solver inside sqpmethod."""
    dense_qpsol: str = "daqp"
    """QP solver of the condensed path: ``daqp`` (DAQP's own Python package, warm-started) or the
    name of a CasADi ``conic`` plugin (slower per call; kept to compare solvers)."""
    fallback_nlp: bool = True
    """condensed: on failure, retry with ``sqpmethod`` on the multiple-shooting NLPs (warm
    started from the condensed iterate) before reporting a failure."""
    max_iter: int = 20
    """Iteration limit; reaching it is reported as a failure (-> fallback). With a shifted warm
    start the median is 1-2 Gauss-Newton iterations; 20 bounds the rare hard case."""
    tol: float = 1e-6
    """Primal and dual stopping tolerance (1e-6 reaches IPOPT's objective to ~1e-5 relative,
    median; 1e-8 only costs iterations). Condensed: largest Gauss-Newton step, relative to
    ``1 + max |z|``."""
    max_cpu_time_s: float = 0.05
    """IPOPT wall-time limit per solve [s] (sqpmethod is bounded by max_iter)."""
    gauss_newton: bool = True
    """sqpmethod: Gauss-Newton Hessian (PSD by construction) instead of the exact one."""
    max_iter_ls: int = 0
    """sqpmethod line-search iterations. 0 = full Gauss-Newton steps: the least-squares cost is
    mildly nonlinear and the constraints linear, so full steps converge; with a line search,
    warm-started solves ended with ``Search_Direction_Becomes_Too_Small`` (58 of 342 solves of
    one bench cycle) at points that were in fact optimal."""

    def to_options(self) -> dict[str, Any]:
        """Options of the multiple-shooting NLP solver (condensed: of its sqpmethod fallback)."""
        if self.method in ("sqpmethod", "condensed"):
            return {
                "qpsol": self.qpsol,
                "qpsol_options": {
                    "print_iter": False,
                    "print_header": False,
                    "print_info": False,
                    "error_on_fail": False,
                },
                "max_iter": self.max_iter,
                "max_iter_ls": self.max_iter_ls,
                "tol_pr": self.tol,
                "tol_du": self.tol,
                "print_header": False,
                "print_iteration": False,
                "print_status": False,
                "print_time": False,
                "error_on_fail": False,
                "calc_lam_p": False,
            }
        if self.method == "ipopt":
            return {
                "ipopt": {
                    "print_level": 0,
                    "max_iter": self.max_iter * 25,
                    "tol": self.tol,
                    "acceptable_tol": self.tol,
                    "max_cpu_time": self.max_cpu_time_s * 20,
                    "sb": "yes",
                },
                "print_time": False,
                "error_on_fail": False,
                "calc_lam_p": False,
            }
        raise ConfigError(f"SolverSettings.method: {self.method!r} is not 'sqpmethod' or 'ipopt'")


@dataclass(frozen=True)
class OptimizerConfig:
    """Problem size, physical bounds and regularisation of problem (2)."""

    horizon_steps: int = 30
    """N, number of predicted points."""
    dt_s: float = 0.1
    """tau, time step [s]."""
    a_min_mps2: float = -7.0
    """Hardest braking [m/s^2]."""
    a_max_mps2: float = 3.5
    """Strongest acceleration [m/s^2]."""
    jerk_max_mps3: float = 10.0
    """|j| bound [m/s^3]."""
    psi_max_rad: float = 0.35
    """|heading relative to road| bound [rad]."""
    omega_max_radps: float = 0.5
    """|heading rate| bound [rad/s]."""
    jerk_regulariser: float = 1e-3
    """Weight of mean(j^2) [per (m/s^3)^2]; numerical only, small against the features."""
    omega_regulariser: float = 1e-3
    """Weight of mean(omega^2) [per (rad/s)^2]; numerical only."""
    cap_penalty: float = 1e3
    """Weight of mean(slack^2) + mean(slack) of the stop cap x <= x_queue [per m^2]."""
    speed_ceiling_factor: float = 1.15
    """Hard bound v <= factor * speed limit at every point, raised to the fastest speed the
    vehicle can still reach from (v0, a0) (``speed_ceiling``). Without it the stop mode, whose
    cost has no speed-limit feature (paper's mask), sped far-away vehicles up towards their
    queue slot (up to 1.3x the limit). ``inf`` switches it off."""
    features: FeatureConfig = field(default_factory=FeatureConfig)
    """Constants of the feature definitions."""
    solver: SolverSettings = field(default_factory=SolverSettings)
    """Solver choice and settings."""

    def __post_init__(self) -> None:
        if self.horizon_steps < 2:
            raise ConfigError(f"OptimizerConfig.horizon_steps: {self.horizon_steps} < 2")
        if not self.dt_s > 0.0:
            raise ConfigError(f"OptimizerConfig.dt_s: {self.dt_s} must be > 0")
        if not self.a_min_mps2 < 0.0 < self.a_max_mps2:
            raise ConfigError("OptimizerConfig: need a_min_mps2 < 0 < a_max_mps2")
        if not self.speed_ceiling_factor >= 1.0:
            raise ConfigError(
                f"OptimizerConfig.speed_ceiling_factor: {self.speed_ceiling_factor} must be >= 1"
            )


@dataclass(frozen=True)
class ProblemInput:
    """Initial state (road frame, front bumper) and environment ``u`` of one solve."""

    x0: float
    y0: float
    v0: float
    a0: float
    psi0: float
    v_lim: float
    weights: FloatArray
    """Effective weights of the six features (theta / normaliser, mode mask, lambda applied)."""
    lead_rear: FloatArray | None = None
    """Leader's rear s at points 1..N, None without a leader."""
    x_queue: float = 0.0
    """Stop target (end of queue) [m]; used by f6 and the cap."""
    i_launch: int = 0
    """Points 1..i_launch are before launch: f6 and the cap x <= x_queue apply there."""
    cap: bool = False
    """Whether to cap x <= x_queue before launch (stop mode)."""
    v_ref: float = math.nan
    """The speed feature's target when it is not the limit (a driver's own reference speed,
    ``PredictorConfig.reference_speed``); NaN: ``v_lim``. The speed ceiling stays on ``v_lim``."""

    @property
    def v_target(self) -> float:
        """What the speed feature (a) pulls towards: ``v_ref`` if set, else ``v_lim``."""
        return self.v_ref if math.isfinite(self.v_ref) else self.v_lim


@dataclass(frozen=True)
class WarmStart:
    """Primal and dual values of both sub-problems, for the next solve of the same vehicle."""

    lon: tuple[FloatArray, FloatArray, FloatArray]
    """Longitudinal (x, lam_g, lam_x), stage-interleaved."""
    lat: tuple[FloatArray, FloatArray, FloatArray]
    """Lateral (x, lam_g, lam_x), stage-interleaved."""

    def shifted(self, steps: int, n: int) -> WarmStart:
        """Shift by ``steps`` points (time moved on), repeating the last stage."""
        if steps <= 0:
            return self
        c = kernels.kernel_array
        (l0, l1, l2), (t0, t1, t2) = self.lon, self.lat
        a, b, d, e, f, g = shift_warm_k(c(l0), c(l1), c(l2), c(t0), c(t1), c(t2), n, int(steps))
        return WarmStart((a, b, d), (e, f, g))


@dataclass(frozen=True)
class Solution:
    """Optimal (or failed) trajectory at points 1..N.

    The objective and the six features are computed on first access: the online predictor
    never reads them, and evaluating them was ~15 % of a warm-started solve.
    """

    x: FloatArray
    y: FloatArray
    v: FloatArray
    a: FloatArray
    psi: FloatArray
    success: bool
    status: str
    iterations: int
    solve_time_s: float
    warm: WarmStart
    cost: Callable[[], tuple[float, FloatArray]] = field(repr=False, compare=False)
    """``() -> (objective, features)``, evaluated once by ``objective`` / ``features``."""

    @functools.cached_property
    def _cost_value(self) -> tuple[float, FloatArray]:
        return self.cost()

    @property
    def objective(self) -> float:
        return self._cost_value[0]

    @property
    def features(self) -> FloatArray:
        return self._cost_value[1]


def feasible_initial_accel(v0: float, a0: float, cfg: OptimizerConfig) -> float:
    """Project the observed acceleration onto the set from which ``v >= 0`` stays possible.

    With ``v+ = v + a tau`` and the jerk bound ``J``, braking at ``-A`` can be released no
    faster than ``J tau`` per step, so the speed still drops by ``tau (A^2/(2 J tau) + A/2)``
    before ``a`` reaches 0: ``A <= J (-tau/2 + sqrt(tau^2/4 + 2 v0 / J))``. A noisy measured
    deceleration at a near standstill would otherwise make the problem infeasible.
    """
    a = min(max(a0, cfg.a_min_mps2), cfg.a_max_mps2)
    jm, tau = cfg.jerk_max_mps3, cfg.dt_s
    a_floor = -0.95 * jm * (-tau / 2.0 + math.sqrt(tau * tau / 4.0 + 2.0 * max(v0, 0.0) / jm))
    return max(a, a_floor)


def speed_ceiling(v0: float, a0: float, v_lim: float, cfg: OptimizerConfig) -> float:
    """Upper speed bound of one solve: ``factor * v_lim``, or what the vehicle reaches anyway.

    With ``v+ = v + a tau`` the first step is fixed (``v1 = v0 + a0 tau``) and a positive
    ``a0`` can be released no faster than ``J tau`` per step, which adds about
    ``a0^2 / (2 J) + a0 tau / 2``; the bound is never below that, so it cannot make a problem
    infeasible. A vehicle already faster than the ceiling keeps its own speed as the bound.
    """
    a = max(a0, 0.0)
    reach = v0 + a * 1.5 * cfg.dt_s + a * a / (2.0 * cfg.jerk_max_mps3) + 1e-3
    return max(cfg.speed_ceiling_factor * v_lim, reach)


def _released_accel(a0: float, n: int, cfg: OptimizerConfig) -> FloatArray:
    """Accelerations at points 1..N when ``a0`` is released to 0 at the jerk bound."""
    step = cfg.jerk_max_mps3 * cfg.dt_s
    k = np.arange(1, n + 1, dtype=np.float64)
    out: FloatArray = math.copysign(1.0, a0) * np.maximum(abs(a0) - step * k, 0.0)
    return out


class _Nlp:
    """One NLP built once: solver, bounds, and the stage width for warm-start shifting."""

    def __init__(
        self,
        name: str,
        w: ca.SX,
        p: ca.SX,
        residual: ca.SX,
        linear_cost: ca.SX,
        g: ca.SX,
        settings: SolverSettings,
    ) -> None:
        nlp = {"x": w, "p": p, "f": ca.sumsqr(residual) + linear_cost, "g": g}
        opts = settings.to_options()
        if settings.method == "sqpmethod" and settings.gauss_newton:
            lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
            jr = ca.jacobian(residual, w)
            hess = 2.0 * lam_f * ca.mtimes(jr.T, jr)
            opts["hess_lag"] = ca.Function(
                name + "_gn_hess", [w, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["hess"]
            )
        self.solver = ca.nlpsol(name + "_" + settings.method, settings.method, nlp, opts)
        self.nx = int(w.shape[0])
        self.ng = int(g.shape[0])

    def __call__(
        self,
        x0: FloatArray,
        p: FloatArray,
        lbx: FloatArray,
        ubx: FloatArray,
        lbg: FloatArray,
        ubg: FloatArray,
        warm: tuple[FloatArray, FloatArray, FloatArray] | None,
    ) -> tuple[tuple[FloatArray, FloatArray, FloatArray], bool, str, int]:
        if warm is not None and warm[0].shape == (self.nx,):
            x0, lam_g0, lam_x0 = warm
        else:
            lam_g0, lam_x0 = np.zeros(self.ng), np.zeros(self.nx)
        res = self.solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, lam_g0=lam_g0, lam_x0=lam_x0)
        st = self.solver.stats()
        out = tuple(np.asarray(res[k], dtype=np.float64).reshape(-1) for k in ("x", "lam_g", "lam_x"))
        return (
            (out[0], out[1], out[2]),
            bool(st.get("success", False)),
            str(st.get("return_status", "unknown")),
            int(st.get("iter_count", -1)),
        )


def _solution(
    states: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    lat: tuple[bool, str],
    lon: tuple[bool, str],
    finite: bool,
    iterations: int,
    dt: float,
    warm: WarmStart,
    cost: Callable[[], tuple[float, FloatArray]],
) -> Solution:
    """A Solution from both sub-problems' outcomes; the longitudinal failure is named first."""
    success = lat[0] and lon[0]
    status = "ok" if success else (lon[1] if not lon[0] else "lateral: " + lat[1])
    if not finite:
        success, status = False, "non-finite solution"
    x, y, v, a, psi = states
    return Solution(x, y, v, a, psi, success, status, iterations, dt, warm, cost)


class TrajectoryOptimizer:
    """Problem (2), split in a lateral and a longitudinal NLP built once; see module docstring."""

    LON_W = 5  # stage: j_k, x_k+1, v_k+1, a_k+1, slack_k+1
    LON_G = 4
    LAT_W = 2  # stage: omega_k, psi_k+1
    LAT_G = 1

    def __init__(self, config: OptimizerConfig | None = None) -> None:
        self.config = cfg = config or OptimizerConfig()
        n, tau = cfg.horizon_steps, cfg.dt_s
        self.n = n
        if cfg.solver.method not in ("condensed", "sqpmethod", "ipopt"):
            raise ConfigError(
                f"SolverSettings.method: {cfg.solver.method!r} is not 'condensed', 'sqpmethod' or 'ipopt'"
            )
        # condensed matrices (see condensed.py): a = a0 + Ma j, v = bv + Mv j, psi = psi0 + Ml w
        tri = np.tril(np.ones((n, n)))
        shift = np.eye(n, k=-1)
        self._Ma = tau * tri
        self._Mv = tau * tri @ (shift @ self._Ma)
        self._ShMv = shift @ self._Mv
        self._MvtMv = self._Mv.T @ self._Mv
        self._k = np.arange(1, n + 1, dtype=np.float64)
        self._Ml = tau * tri
        self._MltMl = self._Ml.T @ self._Ml
        self._Ml_sum = self._Ml.sum(axis=0)
        self._eye = np.eye(n)
        self._empty = np.zeros(0)
        fc = cfg.features
        self._feat = np.array([fc.v_min_mps, fc.v_blend_mps, fc.gap_smoothing_m, fc.headway_floor_m])
        limits = (cfg.jerk_regulariser, cfg.cap_penalty, cfg.a_min_mps2, cfg.a_max_mps2, cfg.jerk_max_mps3)
        self._limits = np.array([*limits, NO_CAP_M])
        self._lat_limits = np.array([cfg.omega_regulariser, cfg.psi_max_rad, cfg.omega_max_radps])
        self.qp = DenseQp(cfg.solver.dense_qpsol)
        warm_up()  # the condensed kernels, once per process
        self._nlp_built = False
        if cfg.solver.method != "condensed":
            self._build_nlps(cfg.solver)

    def _build_nlps(self, settings: SolverSettings) -> None:
        """The two multiple-shooting NLPs (sqpmethod / IPOPT, and the condensed path's fallback)."""
        cfg, n, tau = self.config, self.n, self.config.dt_s
        self._nlp_built = True

        # --- longitudinal -------------------------------------------------------------
        W = ca.SX.sym("w_lon", self.LON_W * n)
        st = ca.reshape(W, self.LON_W, n)  # column k = stage k
        jerk, X, V, A, S = (st[r, :].T for r in range(self.LON_W))
        self._np_lon = 12 + 5 * n
        P = ca.SX.sym("p_lon", self._np_lon)
        x0, v0, a0, v_lim = P[0], P[1], P[2], P[3]
        sw = P[4:10]  # square roots of the effective weights (keeps d/dp finite at 0)
        x_queue, has_leader = P[10], P[11]
        lead, mask, cap, cos_psi, psi = (P[12 + k * n : 12 + (k + 1) * n] for k in range(5))
        Xp = ca.vertcat(x0, X[:-1])
        Vp = ca.vertcat(v0, V[:-1])
        Ap = ca.vertcat(a0, A[:-1])
        dyn = ca.horzcat(
            X - Xp - tau * Vp * cos_psi,
            V - Vp - tau * Ap,
            A - Ap - tau * jerk,
            X - S - cap,
        ).T
        res = feature_residuals(X, V, A, psi, lead, has_leader, v_lim, x_queue, mask, cfg.features)
        R = ca.vertcat(
            *[sw[k] * res[k] for k in (0, 1, 2, 4, 5)],
            math.sqrt(cfg.jerk_regulariser / n) * jerk,
            math.sqrt(cfg.cap_penalty / n) * S,
        )
        self._lon = _Nlp("lon", W, P, R, cfg.cap_penalty * ca.sum1(S) / n, ca.vec(dyn), settings)
        inf = np.inf
        lo = [-cfg.jerk_max_mps3, -inf, 0.0, cfg.a_min_mps2, 0.0]
        hi = [cfg.jerk_max_mps3, inf, inf, cfg.a_max_mps2, inf]
        self._lbx_lon, self._ubx_lon = np.tile(lo, n), np.tile(hi, n)
        self._lbg_lon = np.tile([0.0, 0.0, 0.0, -inf], n)
        self._ubg_lon = np.tile([0.0, 0.0, 0.0, 0.0], n)
        # per solve, at points without a cap (pass mode, stop points after launch) the slack is
        # fixed at 0 and the cap row is free, so qrqp's active set starts right instead of
        # discovering up to N slack bounds one per iteration (see ``solve``)

        # --- lateral --------------------------------------------------------------------
        Wl = ca.SX.sym("w_lat", self.LAT_W * n)
        stl = ca.reshape(Wl, self.LAT_W, n)
        omega, PSI = stl[0, :].T, stl[1, :].T
        self._np_lat = 3 + n
        Pl = ca.SX.sym("p_lat", self._np_lat)
        psi0, sw4, sw5, a_fix = Pl[0], Pl[1], Pl[2], Pl[3 : 3 + n]
        inv_n = 1.0 / math.sqrt(n)
        Rl = ca.vertcat(
            sw4 * PSI * inv_n,
            sw5 * a_fix * ca.sin(PSI) * inv_n,
            math.sqrt(cfg.omega_regulariser / n) * omega,
        )
        gl = PSI - ca.vertcat(psi0, PSI[:-1]) - tau * omega
        self._lat = _Nlp("lat", Wl, Pl, Rl, ca.SX(0), gl, settings)
        self._lbx_lat = np.tile([-cfg.omega_max_radps, -cfg.psi_max_rad], n)
        self._ubx_lat = np.tile([cfg.omega_max_radps, cfg.psi_max_rad], n)
        self._lbg_lat = np.zeros(n)
        self._ubg_lat = np.zeros(n)

    # -- helpers -----------------------------------------------------------------------------
    def _initial(self, inp: ProblemInput) -> tuple[float, float, float]:
        cfg = self.config
        v0 = max(inp.v0, 0.0)
        return (
            v0,
            feasible_initial_accel(v0, inp.a0, cfg),
            min(max(inp.psi0, -cfg.psi_max_rad), cfg.psi_max_rad),
        )

    def _mask_cap(self, inp: ProblemInput) -> tuple[FloatArray, FloatArray]:
        n = self.n
        k = max(0, min(n, int(inp.i_launch)))
        mask = np.zeros(n)
        mask[:k] = 1.0
        cap = np.full(n, NO_CAP_M)
        if inp.cap:
            cap[:k] = inp.x_queue
        return mask, cap

    def _lead(self, inp: ProblemInput) -> tuple[float, FloatArray]:
        if inp.lead_rear is None:
            return 0.0, np.full(self.n, NO_LEADER_REAR_M)
        return 1.0, np.ascontiguousarray(inp.lead_rear, dtype=np.float64)  # kernels take C arrays

    def full_cost(self, traj: dict[str, FloatArray], inp: ProblemInput) -> tuple[float, FloatArray]:
        """Objective of problem (2) and the six features of a trajectory at points 1..N.

        ``traj`` has ``x, v, a, psi`` and the controls ``jerk, omega, slack`` (missing controls
        count as 0).
        """
        n, cfg = self.n, self.config
        has, lead = self._lead(inp)
        mask, _ = self._mask_cap(inp)
        f = feature_values(
            traj["x"],
            traj["v"],
            traj["a"],
            traj["psi"],
            lead,
            has,
            inp.v_target,
            inp.x_queue,
            mask,
            cfg.features,
        )
        zero = np.zeros(n)
        # s >= 0 is a bound: IPOPT ends with each slack up to ~1e-8 below it (bound_relax_factor),
        # which the linear penalty would count as a -1e-5 "better" objective with 30 slacks
        slack = np.maximum(traj.get("slack", zero), 0.0)
        reg = (
            cfg.jerk_regulariser * float(np.sum(traj.get("jerk", zero) ** 2))
            + cfg.omega_regulariser * float(np.sum(traj.get("omega", zero) ** 2))
            + cfg.cap_penalty * float(np.sum(slack**2) + np.sum(slack))
        ) / n
        return float(np.dot(np.maximum(inp.weights, 0.0), f)) + reg, f

    # -- solve -----------------------------------------------------------------------------
    def solve(self, inp: ProblemInput, warm: WarmStart | None = None) -> Solution:
        """Solve one instance; never raises for numerical trouble (``success`` says it)."""
        if self.config.solver.method != "condensed":
            return self._solve_nlp(inp, warm)
        t0 = time.perf_counter()
        sol: Solution | None = None
        try:
            if blas_single_threaded():
                sol = self._solve_condensed(inp, warm)
            else:
                with single_threaded_blas():
                    sol = self._solve_condensed(inp, warm)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
            status = f"condensed: {exc}"
        else:
            status = sol.status
        first = sol
        if (sol is None or not sol.success) and self.config.solver.fallback_nlp:
            values = (inp.x0, inp.y0, inp.v0, inp.a0, inp.psi0, inp.v_lim)
            if all(math.isfinite(x) for x in values):
                if not self._nlp_built:
                    self._build_nlps(replace(self.config.solver, method="sqpmethod"))
                retry = self._solve_nlp(inp, sol.warm if sol is not None else warm)
                sol = retry if retry.success or sol is None else sol
                status = sol.status if sol.success else f"{status}; sqpmethod: {retry.status}"
        if sol is None:
            return self._failed(inp, status, time.perf_counter() - t0)
        if sol.success and sol is first:  # as the fast path made it (timed from ~1 us later)
            return sol
        return replace(
            sol, status=status if not sol.success else sol.status, solve_time_s=time.perf_counter() - t0
        )

    def _solve_nlp(self, inp: ProblemInput, warm: WarmStart | None = None) -> Solution:
        """The multiple-shooting NLPs with the configured nlpsol (sqpmethod or IPOPT)."""
        cfg, n, tau = self.config, self.n, self.config.dt_s
        t0 = time.perf_counter()
        v0, a0, psi0 = self._initial(inp)
        wts = np.sqrt(np.maximum(np.asarray(inp.weights, dtype=np.float64), 0.0))
        # 1. lateral, with the accelerations of the warm start (or a0 released)
        if warm is not None and warm.lon[0].shape == (self.LON_W * n,):
            a_guess = warm.lon[0].reshape(n, self.LON_W)[:, 3]
        else:
            a_guess = _released_accel(a0, n, cfg)
        p_lat = np.concatenate([[psi0, wts[3], wts[4]], a_guess])
        psi_guess = psi0 * np.maximum(
            1.0 - np.arange(1, n + 1) * tau * cfg.omega_max_radps / max(abs(psi0), 1e-9), 0.0
        )
        x0_lat = np.column_stack([np.zeros(n), psi_guess]).reshape(-1)
        lat, ok_lat, st_lat, it_lat = self._lat(
            x0_lat,
            p_lat,
            self._lbx_lat,
            self._ubx_lat,
            self._lbg_lat,
            self._ubg_lat,
            None if warm is None else warm.lat,
        )
        stl = lat[0].reshape(n, self.LAT_W)
        omega, psi = stl[:, 0], stl[:, 1]
        # 2. longitudinal, with psi fixed
        psi_prev = np.concatenate([[psi0], psi[:-1]])
        has, lead = self._lead(inp)
        mask, cap = self._mask_cap(inp)
        p_lon = np.concatenate(
            [[inp.x0, v0, a0, inp.v_target], wts, [inp.x_queue, has], lead, mask, cap, np.cos(psi_prev), psi]
        )
        x0_lon = self._cold_lon(inp.x0, v0, a0, psi_prev)
        capped = cap < NO_CAP_M
        ubx_lon = self._ubx_lon.copy()
        ubx_lon[self.LON_W - 1 :: self.LON_W] = np.where(capped, np.inf, 0.0)
        ubx_lon[2 :: self.LON_W] = speed_ceiling(v0, a0, float(inp.v_lim), cfg)
        ubg_lon = self._ubg_lon.copy()
        ubg_lon[self.LON_G - 1 :: self.LON_G] = np.where(capped, 0.0, np.inf)
        lon, ok_lon, st_lon, it_lon = self._lon(
            x0_lon,
            p_lon,
            self._lbx_lon,
            ubx_lon,
            self._lbg_lon,
            ubg_lon,
            None if warm is None else warm.lon,
        )
        st = lon[0].reshape(n, self.LON_W)
        jerk, x, v, a, slack = (st[:, k] for k in range(self.LON_W))
        v_prev = np.concatenate([[v0], v[:-1]])
        y = inp.y0 + np.cumsum(tau * v_prev * np.sin(psi_prev))
        dt = time.perf_counter() - t0
        traj = {"x": x, "v": v, "a": a, "psi": psi, "jerk": jerk, "omega": omega, "slack": slack}
        obj, f = self.full_cost(traj, inp)
        finite = bool(np.all(np.isfinite(lon[0])) and np.all(np.isfinite(lat[0])) and math.isfinite(obj))
        return _solution(
            (x, y, v, a, psi), (ok_lat, st_lat), (ok_lon, st_lon), finite, it_lat + it_lon, dt,
            WarmStart(lon, lat), lambda: (obj, f),
        )  # fmt: skip

    def _cold_lon(self, x0: float, v0: float, a0: float, psi_prev: FloatArray) -> FloatArray:
        """Cold start: ``a0`` released to 0 at the jerk bound, speed floored at 0."""
        n, cfg, tau = self.n, self.config, self.config.dt_s
        a = _released_accel(a0, n, cfg)
        a_prev = np.concatenate([[a0], a[:-1]])
        v = np.maximum(v0 + np.cumsum(tau * a_prev), 0.0)
        v_prev = np.concatenate([[v0], v[:-1]])
        x = x0 + np.cumsum(tau * v_prev * np.cos(psi_prev))
        jerk = (a - a_prev) / tau
        return np.column_stack([jerk, x, v, a, np.zeros(n)]).reshape(-1)

    # -- condensed fast path -----------------------------------------------------------------
    def _failed(self, inp: ProblemInput, status: str, dt: float) -> Solution:
        n = self.n
        nan = np.full(n, math.nan)
        z5, z2 = np.zeros(self.LON_W * n), np.zeros(self.LAT_W * n)
        warm = WarmStart((z5, np.zeros(self.LON_G * n), z5.copy()), (z2, np.zeros(n), z2.copy()))
        return Solution(
            x=nan,
            y=nan.copy(),
            v=nan.copy(),
            a=nan.copy(),
            psi=nan.copy(),
            success=False,
            status=status,
            iterations=0,
            solve_time_s=dt,
            warm=warm,
            cost=lambda: (math.nan, np.full(6, math.nan)),
        )

    def _solve_condensed(self, inp: ProblemInput, warm: WarmStart | None) -> Solution:
        """Both sub-problems condensed to their controls (``condensed.py``)."""
        cfg, n, tau = self.config, self.n, self.config.dt_s
        st_cfg = cfg.solver
        t0 = time.perf_counter()
        vals = (inp.x0, inp.y0, inp.v0, inp.a0, inp.psi0, inp.v_lim)
        if not all(math.isfinite(x) for x in vals):
            return self._failed(inp, "non-finite input", time.perf_counter() - t0)
        v0, a0, psi0 = self._initial(inp)
        w = np.maximum(np.asarray(inp.weights, dtype=np.float64), 0.0)
        lon_w = warm.lon if warm is not None and warm.lon[0].shape == (self.LON_W * n,) else None
        lat_w = warm.lat if warm is not None and warm.lat[0].shape == (self.LAT_W * n,) else None
        if COMPILED_GN[0] and self.qp.plugin == "daqp" and daqp_compiled_available():
            return self._solve_compiled(inp, v0, a0, psi0, w, lon_w, lat_w, t0)

        # 1. lateral: psi = psi0 + Ml omega; f5's a sin(psi) is the only nonlinear residual
        if lon_w is not None:
            a_fix = lon_w[0].reshape(n, self.LON_W)[:, 3].copy()
        else:
            a_fix = _released_accel(a0, n, cfg)
        Ml = self._Ml
        Ql, ql, lba_l, uba_l, lbx_l, ubx_l = lat_setup(psi0, w, self._MltMl, self._Ml_sum, self._lat_limits)
        c5 = w[4] / n
        has_lat_nl = c5 > 0.0 and bool(np.any(a_fix != 0.0))
        lam_x0: FloatArray | None = None
        lam_a0: FloatArray | None = None
        if lat_w is not None:
            om0 = lat_w[0][0 :: self.LAT_W].copy()
            lam_x0, lam_a0 = lat_w[2][0 :: self.LAT_W].copy(), lat_w[2][1 :: self.LAT_W].copy()
        else:
            om0 = np.zeros(n)
        lat = gauss_newton(
            self.qp,
            Ql,
            ql,
            np.zeros(n),
            LatResidual(psi0, Ml, math.sqrt(c5) * a_fix) if has_lat_nl else None,
            Ml,
            lba_l,
            uba_l,
            lbx_l,
            ubx_l,
            om0,
            lam_x0,
            lam_a0,
            st_cfg.max_iter,
            st_cfg.tol,
        )
        omega = lat.z
        psi = psi0 + Ml @ omega

        # 2. longitudinal: z = (jerk, slack of the capped points)
        has, lead = self._lead(inp)
        mask, cap = self._mask_cap(inp)
        Ma, Mv = self._Ma, self._Mv
        Q, q, lin, A, lba, uba, lbx, ubx, Mx, bx, bv, idx = lon_setup(
            float(inp.x0), v0, a0, float(inp.v_target), w, psi0, psi, mask, cap, float(inp.x_queue), tau,
            speed_ceiling(v0, a0, float(inp.v_lim), cfg), Ma, Mv, self._ShMv, self._MvtMv, self._limits,
        )  # fmt: skip
        s3 = math.sqrt(w[2] / n) * has
        if lon_w is not None:
            j0 = lon_w[0][0 :: self.LON_W].copy()
            lx = lon_w[2].reshape(n, self.LON_W)
            lg = lon_w[1].reshape(n, self.LON_G)
            lam_x0_lon: FloatArray | None = np.concatenate([lx[:, 0], lx[idx, 4]])
            lam_a0_lon: FloatArray | None = np.concatenate([lx[:, 2], lx[:, 3], lg[idx, 3]])
        else:
            a_rel = _released_accel(a0, n, cfg)
            j0 = (a_rel - np.concatenate([[a0], a_rel[:-1]])) / tau
            lam_x0_lon = lam_a0_lon = None
        z0 = np.concatenate([j0, np.maximum(bx[idx] + Mx[idx] @ j0 - cap[idx], 0.0)])
        lon = gauss_newton(
            self.qp,
            Q,
            q,
            lin,
            LonResidual(bx, Mx, bv, Mv, lead, s3, self._feat) if s3 > 0.0 else None,
            A,
            lba,
            uba,
            lbx,
            ubx,
            z0,
            lam_x0_lon,
            lam_a0_lon,
            st_cfg.max_iter,
            st_cfg.tol,
        )
        x, y, v, a, jerk, slack, primal, lam_g_lon, lam_x_lon = lon_finish(
            lon.z, lon.lam_x, lon.lam_a, idx, a0, v0, float(inp.y0), tau, bv, bx, Ma, Mv, Mx, psi0, psi
        )
        dt = time.perf_counter() - t0
        traj = {"x": x, "v": v, "a": a, "psi": psi, "jerk": jerk, "omega": omega, "slack": slack}
        lat_primal = np.empty((n, 2))
        lat_primal[:, 0], lat_primal[:, 1] = omega, psi
        lat_lam = np.empty((n, 2))
        lat_lam[:, 0], lat_lam[:, 1] = lat.lam_x, lat.lam_a
        warm_out = WarmStart(
            (primal, lam_g_lon, lam_x_lon), (lat_primal.reshape(-1), np.zeros(n), lat_lam.reshape(-1))
        )
        # finite states and (validated, finite) weights give a finite objective
        finite = bool(np.isfinite(x).all() and np.isfinite(v).all() and np.isfinite(psi).all())
        return _solution(
            (x, y, v, a, psi), (lat.ok, lat.status), (lon.ok, lon.status), finite,
            lat.iterations + lon.iterations, dt, warm_out, lambda: self.full_cost(traj, inp),
        )  # fmt: skip

    def _solve_compiled(
        self,
        inp: ProblemInput,
        v0: float,
        a0: float,
        psi0: float,
        w: FloatArray,
        lon_w: tuple[FloatArray, FloatArray, FloatArray] | None,
        lat_w: tuple[FloatArray, FloatArray, FloatArray] | None,
        t0: float,
    ) -> Solution:
        """``_solve_condensed`` as one compiled call (``solve_condensed_k``); the same steps."""
        cfg, n, tau = self.config, self.n, self.config.dt_s
        st_cfg = cfg.solver
        e = self._empty
        c = kernels.kernel_array  # one compiled specialisation, whatever layout a warm start has
        lon0 = (e, e, e) if lon_w is None else (c(lon_w[0]), c(lon_w[1]), c(lon_w[2]))
        lat0 = (e, e) if lat_w is None else (c(lat_w[0]), c(lat_w[2]))
        lead = e if inp.lead_rear is None else c(inp.lead_rear)
        out = solve_problem_k(
            float(inp.x0), float(inp.y0), v0, a0, psi0, float(inp.v_target), w, float(inp.x_queue), tau,
            speed_ceiling(v0, a0, float(inp.v_lim), cfg), lead, NO_LEADER_REAR_M, int(inp.i_launch),
            bool(inp.cap), cfg.jerk_max_mps3 * tau, lat_w is not None, lat0[0], lat0[1], lon_w is not None,
            lon0[0], lon0[1], lon0[2], self._Ml, self._MltMl, self._Ml_sum, self._lat_limits, self._Ma,
            self._Mv, self._ShMv, self._MvtMv, self._limits, self._feat, int(st_cfg.max_iter),
            float(st_cfg.tol), compiled_settings(),
        )  # fmt: skip
        x, y, v, a, psi, jerk, omega, slack, primal, lam_g, lam_x, lat_primal, lat_lam, info = out
        self.qp.n_solved += int(info[6])
        self.qp.n_retried_cold += int(info[7])
        lat_ok = gn_status(int(info[0]), int(info[1]))
        lon_ok = gn_status(int(info[3]), int(info[4]))
        warm_out = WarmStart((primal, lam_g, lam_x), (lat_primal, np.zeros(n), lat_lam))
        traj = {"x": x, "v": v, "a": a, "psi": psi, "jerk": jerk, "omega": omega, "slack": slack}
        return _solution(
            (x, y, v, a, psi), lat_ok, lon_ok, bool(info[8]), int(info[2] + info[5]),
            time.perf_counter() - t0, warm_out, lambda: self.full_cost(traj, inp),
        )  # fmt: skip


_COMPILED = [False]


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) every kernel of ``condensed``, once per process.

    Every optimiser calls this when built, so no solve (and no cycle budget) pays the ~20 s
    compile or the ~0.5 s cache load. The solves cover both sub-problems, with and without
    a leader and a stop cap, so each kernel meets the argument types the solver gives it.
    """
    if _COMPILED[0]:
        return
    _COMPILED[0] = True
    kernels.warm_up()
    opt = TrajectoryOptimizer(OptimizerConfig(horizon_steps=5))
    w = np.ones(6)
    lead = np.arange(1.0, 6.0) + 10.0
    first = opt.solve(ProblemInput(-30.0, 0.0, 10.0, 0.0, 0.01, 15.0, w, lead, -5.0, 5, True))
    opt.solve(ProblemInput(-29.0, 0.0, 10.0, 0.0, 0.01, 15.0, w), first.warm.shifted(1, 5))
