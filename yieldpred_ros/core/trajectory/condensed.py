"""Condensed (single-shooting) form of the optimiser's two sub-problems, solved in numpy.

With the heading fixed the longitudinal dynamics are linear, so the states are affine in the
jerk given the initial state::

    a = a0 + Ma j      v = bv + Mv j      x = bx + Mx(cos psi) j

``Ma``, ``Mv`` are built once per horizon; ``Mx`` needs the fixed ``cos psi`` and is one
cumulative sum per solve. The decision variables are then only the jerks and the slacks of
the capped points (30-60 instead of 150), every cost term except car following (f3) is a
fixed quadratic, and the bounds ``v >= 0``, ``a in [a_min, a_max]`` and the stop cap become
linear inequality rows. The lateral problem is the same with ``psi = psi0 + Ml omega``.

Both are solved by Gauss-Newton SQP on the condensed variables: the quadratic part is formed
once per solve, each iteration adds the linearised nonlinear residual (f3, or f5's
``a sin psi`` in the lateral problem) and solves one dense strictly convex QP. Without a leader
the longitudinal problem *is* a QP: one iteration. Each QP goes to DAQP
(``SolverSettings.dense_qpsol``), a dual active-set method for small dense QPs, through its own
Python package, warm-started from the previous QP's multipliers.

Measured on the 517 QPs of 200 warm-started bench solves (``tools/bench_trajectory.py``
cases, 2-core box): DAQP direct with the multiplier warm start median 12 us, mean 68 us; the
earlier numpy active-set guess (one KKT solve per guess, DAQP when it failed) median 62 us,
mean 130 us; the same DAQP through CasADi's ``conic`` median ~850 us on the hard QPs (its
interface copies and re-creates the workspace per call), identical solutions and
multipliers. Earlier, on cold QPs via ``conic``: proxqp objective off by up to 1.8e-2 at
default tolerances, qrqp and osqp 8-10 failures of 188, highs > 60 s for the set.

Multipliers are reported in the layout of the uncondensed (multiple-shooting) NLPs (bounds of
``v``, ``a`` as the rows' multipliers), so warm starts are interchangeable between the paths.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

try:  # the fast interface to DAQP; CasADi's conic("daqp") is the fallback
    import daqp as _daqp
except ImportError:  # pragma: no cover - daqp is a declared dependency
    _daqp = None

from yieldpred_ros.core.trajectory.features import FeatureConfig
from yieldpred_ros.core.types import FloatArray

_BLAS: list[Any] = []  # threadpoolctl controller, created on first use


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the block with one BLAS thread (~25 us to enter; nested entries are free).

    The condensed problems are ~30-90 wide: OpenBLAS's threading makes such solves slower, and
    on a busy 2-core box a threaded LAPACK call that waits for the second core took ~1 ms
    instead of ~30 us. Callers that solve many problems (a predictor cycle, IRL) enter it once
    around the loop, so each solve's own entry is only a counter. No-op without threadpoolctl.
    """
    if _BLAS_DEPTH[0] > 0:
        _BLAS_DEPTH[0] += 1
        try:
            yield
        finally:
            _BLAS_DEPTH[0] -= 1
        return
    if not _BLAS:
        try:
            from threadpoolctl import ThreadpoolController

            _BLAS.append(ThreadpoolController())
        except Exception:
            _BLAS.append(None)
    ctl = _BLAS[0]
    _BLAS_DEPTH[0] += 1
    try:
        if ctl is None:
            yield
        else:
            with ctl.limit(limits=1, user_api="blas"):
                yield
    finally:
        _BLAS_DEPTH[0] -= 1


_BLAS_DEPTH = [0]  # nesting depth of single_threaded_blas (the limit is set by the outermost)


@dataclass(frozen=True)
class QpResult:
    z: FloatArray
    lam_x: FloatArray
    lam_a: FloatArray
    ok: bool
    status: str


class DenseQp:
    """``min 1/2 z'Hz + g'z  s.t.  lba <= A z <= uba,  lbx <= z <= ubx`` (H positive definite).

    ``daqp`` (default) calls DAQP's own Python interface, warm-started from the multipliers of
    the previous QP (their signs give the initial active set); a warm start DAQP rejects is
    retried cold. Any other name is a CasADi ``conic`` plugin (slower per call, kept to compare
    solvers). Multipliers are signed as CasADi's: positive at an upper bound.
    """

    def __init__(self, plugin: str = "daqp") -> None:
        self.plugin = plugin
        self._solvers: dict[tuple[int, int], ca.Function] = {}
        self.n_solved = 0
        self.n_retried_cold = 0

    def _conic(self, nz: int, na: int) -> ca.Function:
        key = (nz, na)
        sol = self._solvers.get(key)
        if sol is None:
            opts: dict[str, Any] = {"error_on_fail": False}
            if self.plugin == "qrqp":
                opts.update({"print_iter": False, "print_header": False, "print_info": False})
            elif self.plugin == "osqp":
                opts.update({"osqp": {"verbose": False, "eps_abs": 1e-10, "eps_rel": 1e-10, "polish": True}})
            elif self.plugin == "highs":
                opts.update({"highs": {"output_flag": False}})
            sp = {"h": ca.Sparsity.dense(nz, nz), "a": ca.Sparsity.dense(na, nz)}
            sol = ca.conic(f"dense_qp_{nz}_{na}", self.plugin, sp, opts)
            self._solvers[key] = sol
        return sol

    def solve(
        self,
        H: FloatArray,
        g: FloatArray,
        A: FloatArray,
        lba: FloatArray,
        uba: FloatArray,
        lbx: FloatArray,
        ubx: FloatArray,
        lam_x0: FloatArray | None = None,
        lam_a0: FloatArray | None = None,
    ) -> QpResult:
        self.n_solved += 1
        if self.plugin == "daqp" and _daqp is not None:
            return self._daqp(H, g, A, lba, uba, lbx, ubx, lam_x0, lam_a0)
        solver = self._conic(H.shape[0], A.shape[0])
        args: dict[str, Any] = {"h": H, "g": g, "a": A, "lba": lba, "uba": uba, "lbx": lbx, "ubx": ubx}
        if lam_x0 is not None and lam_a0 is not None:
            args.update({"lam_x0": lam_x0, "lam_a0": lam_a0})
        res = solver(**args)
        st = solver.stats()
        z = np.asarray(res["x"], dtype=np.float64).reshape(-1)
        lx = np.asarray(res["lam_x"], dtype=np.float64).reshape(-1)
        la = np.asarray(res["lam_a"], dtype=np.float64).reshape(-1)
        ok = bool(st.get("success", False)) and bool(np.all(np.isfinite(z)))
        return QpResult(z, lx, la, ok, str(st.get("return_status", "unknown")))

    def _daqp(
        self,
        H: FloatArray,
        g: FloatArray,
        A: FloatArray,
        lba: FloatArray,
        uba: FloatArray,
        lbx: FloatArray,
        ubx: FloatArray,
        lam_x0: FloatArray | None,
        lam_a0: FloatArray | None,
    ) -> QpResult:
        """DAQP directly: simple bounds first, then the rows."""
        nz = H.shape[0]
        bu = np.concatenate([ubx, uba])
        bl = np.concatenate([lbx, lba])
        Hc, gc, Ac = np.ascontiguousarray(H), np.ascontiguousarray(g), np.ascontiguousarray(A)
        flag = 0
        if lam_x0 is not None and lam_a0 is not None:
            x, _f, flag, info = _daqp.solve(Hc, gc, Ac, bu, bl, dual_start=np.concatenate([lam_x0, lam_a0]))
        if flag != 1:
            if lam_x0 is not None and lam_a0 is not None:
                self.n_retried_cold += 1
            x, _f, flag, info = _daqp.solve(Hc, gc, Ac, bu, bl)
        z = np.asarray(x, dtype=np.float64).reshape(-1)
        lam = np.asarray(info["lam"], dtype=np.float64).reshape(-1)
        ok = int(flag) == 1 and bool(np.all(np.isfinite(z)))
        return QpResult(z, lam[:nz], lam[nz:], ok, "ok" if ok else f"daqp exit flag {int(flag)}")


def _smax(a: FloatArray, b: float, eps: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Soft maximum of the features and its first and second derivatives in ``a``."""
    r = np.sqrt((a - b) ** 2 + eps * eps)
    return 0.5 * (a + b + r), 0.5 * (1.0 + (a - b) / r), 0.5 * eps * eps / r**3


def headway_residual(x: FloatArray, v: FloatArray, lead: FloatArray, cfg: FeatureConfig) -> FloatArray:
    """``phi = w(v) / sqrt(d(lead - x)^2 + c^2)`` (f3 = mean phi^2), the soft maxima inline."""
    eps_v, eps_d = cfg.v_blend_mps, cfg.gap_smoothing_m
    dv = v - cfg.v_min_mps
    w = 0.5 * (v + cfg.v_min_mps + np.sqrt(dv * dv + eps_v * eps_v))
    g = lead - x
    d = 0.5 * (g + np.sqrt(g * g + eps_d * eps_d))
    out: FloatArray = w / np.sqrt(d * d + cfg.headway_floor_m**2)
    return out


def headway_derivatives(
    x: FloatArray, v: FloatArray, lead: FloatArray, cfg: FeatureConfig, second: bool = True
) -> tuple[FloatArray, FloatArray, FloatArray, tuple[FloatArray, FloatArray, FloatArray] | None]:
    """``phi``, its gradient (d/dv, d/dx) and, with ``second``, its Hessian (vv, vx, xx)."""
    w, dw, ddw = _smax(v, cfg.v_min_mps, cfg.v_blend_mps)
    d, dd, ddd = _smax(lead - x, 0.0, cfg.gap_smoothing_m)
    den2 = d * d + cfg.headway_floor_m**2
    e = 1.0 / np.sqrt(den2)
    e3 = e / den2
    ex = d * dd * e3  # dE/dx (the gap shrinks with x)
    phi = w * e
    hess = None
    if second:
        exx = -(dd * dd + d * ddd) * e3 + 3.0 * (d * dd) ** 2 * e3 / den2
        hess = (ddw * e, dw * ex, w * exx)
    return phi, dw * e, w * ex, hess


def psd_2x2(a: FloatArray, b: FloatArray, c: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Nearest positive semidefinite ``[[a, b], [b, c]]`` (eigenvalues clipped at 0), vectorised."""
    m, dlt = 0.5 * (a + c), np.sqrt(0.25 * (a - c) ** 2 + b * b)
    l1, l2 = np.maximum(m + dlt, 0.0), np.maximum(m - dlt, 0.0)
    # unit eigenvector of l1: (cos t, sin t), t = atan2(2b, a - c) / 2
    t = 0.5 * np.arctan2(2.0 * b, a - c)
    cs, sn = np.cos(t), np.sin(t)
    return l1 * cs * cs + l2 * sn * sn, (l1 - l2) * cs * sn, l1 * sn * sn + l2 * cs * cs


@dataclass(frozen=True)
class GnResult:
    z: FloatArray
    lam_x: FloatArray
    lam_a: FloatArray
    ok: bool
    status: str
    iterations: int


def _rows_hold(A: FloatArray, z: FloatArray, lba: FloatArray, uba: FloatArray, tol: float = 1e-9) -> bool:
    Az = A @ z
    return bool(np.all(Az >= lba - tol) and np.all(Az <= uba + tol))


def gauss_newton(
    qp: DenseQp,
    Q: FloatArray,
    q: FloatArray,
    lin: FloatArray,
    residual: Callable[[FloatArray], FloatArray] | None,
    linearise: Callable[[FloatArray], tuple[FloatArray, Callable[[], FloatArray] | None]] | None,
    A: FloatArray,
    lba: FloatArray,
    uba: FloatArray,
    lbx: FloatArray,
    ubx: FloatArray,
    z0: FloatArray,
    lam_x0: FloatArray | None,
    lam_a0: FloatArray | None,
    max_iter: int,
    tol: float,
) -> GnResult:
    """Gauss-Newton SQP of ``z'Qz + 2q'z + lin'z + ||r(z)||^2`` over linear constraints.

    ``residual(z) -> r`` and ``linearise(z) -> (J, C)`` (both None when there is no nonlinear
    residual: one QP is then the exact solution); ``C()`` gives the PSD curvature of
    ``||r||^2 / 2`` to use (None: Gauss-Newton's ``J'J``; the longitudinal problem passes the
    exact one with its 2x2 blocks clipped to PSD, which converges in a few iterations where
    Gauss-Newton crawls behind a close leader). Steps that increase the cost are backtracked
    on the residual alone (every QP solution is feasible and the feasible set convex, so the
    segment between two iterates is too); a step already below the tolerance is taken whole.
    """
    z = np.clip(z0, lbx, ubx)
    lx, la = lam_x0, lam_a0

    def merit(zz: FloatArray, rr: FloatArray) -> float:
        return float(zz @ (Q @ zz) + 2.0 * q @ zz + lin @ zz + rr @ rr)

    if residual is None or linearise is None:
        sol = qp.solve(2.0 * Q, 2.0 * q + lin, A, lba, uba, lbx, ubx, lx, la)
        if not sol.ok:
            return GnResult(z, np.zeros_like(z), np.zeros(A.shape[0]), False, "QP: " + sol.status, 1)
        return GnResult(sol.z, sol.lam_x, sol.lam_a, True, "ok", 1)
    r = residual(z)
    f = merit(z, r)
    have_qp = False  # lx, la are the multipliers of a QP solved at the current z
    for it in range(1, max_iter + 1):
        J, curv = linearise(z)
        grad = 2.0 * (Q @ z + q + J.T @ r) + lin
        if have_qp and lx is not None and la is not None:
            # KKT of the NLP at z with the last QP's multipliers (the constraints are
            # linear and z feasible): converged without solving the confirming QP
            du = grad + lx + A.T @ la
            if float(np.abs(du).max()) <= tol * max(1.0, float(np.abs(grad).max())):
                return GnResult(z, lx, la, True, "ok", it - 1)
        H = 2.0 * (Q + (J.T @ J if curv is None else curv()))
        sol = qp.solve(H, grad - H @ z, A, lba, uba, lbx, ubx, lx, la)
        if not sol.ok:
            return GnResult(z, np.zeros_like(z), np.zeros(A.shape[0]), False, "QP: " + sol.status, it)
        lx, la = sol.lam_x, sol.lam_a
        step = sol.z - z
        if float(np.abs(step).max()) <= tol * (1.0 + float(np.abs(sol.z).max())):
            return GnResult(sol.z, lx, la, True, "ok", it)
        alpha, z_new = 1.0, sol.z
        r_new = residual(z_new)
        f_new = merit(z_new, r_new)
        # from an infeasible z (a shifted warm start can violate a row) the QP step also
        # restores feasibility and may raise the cost: backtracking it only crawls (1/32 of
        # the way per iteration, 20 iterations measured), so it is taken whole, once
        feasible = it > 1 or _rows_hold(A, z, lba, uba)
        while feasible and f_new > f + 1e-12 * abs(f) and alpha > 1.0 / 32.0:
            alpha *= 0.5
            z_new = z + alpha * step
            r_new = residual(z_new)
            f_new = merit(z_new, r_new)
        z, r, f = z_new, r_new, f_new
        have_qp = alpha == 1.0
    lx = np.zeros_like(z) if lx is None else lx
    la = np.zeros(A.shape[0]) if la is None else la
    return GnResult(z, lx, la, False, "Maximum_Iterations_Exceeded", max_iter)
