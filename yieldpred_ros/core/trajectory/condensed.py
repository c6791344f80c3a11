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
the longitudinal problem *is* a QP: one iteration. The QP is solved by

1. an active-set guess checked for optimality (one KKT linear solve in numpy): the warm
   start's active set, or none (the unconstrained minimiser), then a few primal/dual
   corrections of it; the KKT conditions of a convex QP are sufficient, so a guess that
   passes is the optimum;
2. otherwise a CasADi ``conic`` solver (``SolverSettings.dense_qpsol``, DAQP: a dual
   active-set method for small dense QPs).

Measured on 188 QPs recorded from 60 bench cases (cold multipliers, loaded 2-core box): the
guess alone solves 163, guess + DAQP median 45 us; conic alone: daqp 280 us (exact, 0
failures), proxqp 455 us (objective off by up to 1.8e-2 at default tolerances), qrqp 846 us
(8 failures, wrong optima), osqp 926 us (10 failures), highs > 60 s for the set.

Multipliers are reported in the layout of the uncondensed (multiple-shooting) NLPs (bounds of
``v``, ``a`` as the rows' multipliers), so warm starts are interchangeable between the paths.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from yieldpred_ros.core.trajectory.features import FeatureConfig
from yieldpred_ros.core.types import FloatArray

_INF = 1e20
_BLAS: list[Any] = []  # threadpoolctl controller, created on first use


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the block with one BLAS thread (~8 us to enter).

    The condensed problems are ~30-90 wide: OpenBLAS's threading makes such solves slower, and
    on a busy 2-core box a threaded LAPACK call that waits for the second core took ~1 ms
    instead of ~30 us. No-op without threadpoolctl.
    """
    if not _BLAS:
        try:
            from threadpoolctl import ThreadpoolController

            _BLAS.append(ThreadpoolController())
        except Exception:
            _BLAS.append(None)
    ctl = _BLAS[0]
    if ctl is None:
        yield
        return
    with ctl.limit(limits=1, user_api="blas"):
        yield


_ACTIVE_LAM = 1e-9  # |multiplier| above which a warm start's constraint counts as active


@dataclass(frozen=True)
class QpResult:
    z: FloatArray
    lam_x: FloatArray
    lam_a: FloatArray
    ok: bool
    status: str
    by_guess: bool


class DenseQp:
    """``min 1/2 z'Hz + g'z  s.t.  lba <= A z <= uba,  lbx <= z <= ubx`` (H positive definite)."""

    def __init__(self, plugin: str, guess_rounds: int = 3, tol: float = 1e-9) -> None:
        self.plugin = plugin
        self.guess_rounds = guess_rounds
        self.tol = tol
        self._solvers: dict[tuple[int, int], ca.Function] = {}
        self.n_guess = 0
        self.n_conic = 0

    def _solver(self, nz: int, na: int) -> ca.Function:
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

    def _try(
        self,
        H: FloatArray,
        g: FloatArray,
        A: FloatArray,
        lba: FloatArray,
        uba: FloatArray,
        lbx: FloatArray,
        ubx: FloatArray,
        act_x: FloatArray,
        act_a: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, bool]:
        """KKT solve for one active set; returns z, lam_x, lam_a, corrected sets, optimal?"""
        nz = H.shape[0]
        ix, ia = np.flatnonzero(act_x), np.flatnonzero(act_a)
        lam_x, lam_a = np.zeros(nz), np.zeros(len(lba))
        z: FloatArray
        if not len(ix) and not len(ia):
            z = np.asarray(np.linalg.solve(H, -g), dtype=np.float64)
        else:
            # variables at an active bound are fixed: only the free ones and the active rows
            # enter the KKT system (keeps it ~N x N, where small dense LAPACK calls are cheap)
            fr = np.flatnonzero(act_x == 0)
            z = np.asarray(np.where(act_x > 0, ubx, np.where(act_x < 0, lbx, 0.0)), dtype=np.float64)
            zb = z[ix]
            Hf = H[fr]
            rhs_g = -g[fr] - Hf[:, ix] @ zb
            m, nf = len(ia), len(fr)
            if m:
                Aa = A[ia]
                Cf = Aa[:, fr]
                d = np.where(act_a[ia] > 0, uba[ia], lba[ia]) - Aa[:, ix] @ zb
                K = np.zeros((nf + m, nf + m))
                K[:nf, :nf] = Hf[:, fr]
                K[:nf, nf:] = Cf.T
                K[nf:, :nf] = Cf
                sol = np.linalg.solve(K, np.concatenate([rhs_g, d]))
                z[fr] = sol[:nf]
                lam_a[ia] = sol[nf:]
                # stationarity H z + g + lam_x + A' lam_a = 0: the fixed variables' multipliers
                lam_x[ix] = -(H[ix] @ z + g[ix] + Aa[:, ix].T @ lam_a[ia])
            else:
                z[fr] = np.linalg.solve(Hf[:, fr], rhs_g)
                lam_x[ix] = -(H[ix] @ z + g[ix])
        tol = self.tol
        Az = A @ z
        free_x, free_a = act_x == 0, act_a == 0
        lo_x, hi_x = free_x & (z < lbx - tol), free_x & (z > ubx + tol)
        lo_a, hi_a = free_a & (Az < lba - tol), free_a & (Az > uba + tol)
        dtol = tol * (1.0 + float(np.max(np.abs(g))))
        wrong_x = act_x * lam_x < -dtol
        wrong_a = act_a * lam_a < -dtol
        ok = not (lo_x.any() or hi_x.any() or lo_a.any() or hi_a.any() or wrong_x.any() or wrong_a.any())
        if ok:
            return z, lam_x, lam_a, act_x, act_a, True
        # primal: add every violated constraint; dual: drop those with a wrong-sign multiplier
        new_x, new_a = act_x.copy(), act_a.copy()
        new_x[lo_x], new_x[hi_x], new_x[wrong_x] = -1, 1, 0
        new_a[lo_a], new_a[hi_a], new_a[wrong_a] = -1, 1, 0
        return z, lam_x, lam_a, new_x, new_a, False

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
        nz, na = H.shape[0], A.shape[0]
        if lam_x0 is None or lam_a0 is None:
            act_x, act_a = np.zeros(nz), np.zeros(na)
        else:
            # sign of the multiplier; never active at an infinite bound
            act_x = np.where((lam_x0 > _ACTIVE_LAM) & (ubx < _INF), 1.0, 0.0)
            act_x[(lam_x0 < -_ACTIVE_LAM) & (lbx > -_INF)] = -1.0
            act_a = np.where((lam_a0 > _ACTIVE_LAM) & (uba < _INF), 1.0, 0.0)
            act_a[(lam_a0 < -_ACTIVE_LAM) & (lba > -_INF)] = -1.0
        tried: list[tuple[bytes, bytes]] = []
        for _ in range(self.guess_rounds):
            key = (act_x.tobytes(), act_a.tobytes())
            if key in tried:
                break
            tried.append(key)
            try:
                z, lx, la, act_x, act_a, ok = self._try(H, g, A, lba, uba, lbx, ubx, act_x, act_a)
            except np.linalg.LinAlgError:
                break
            if ok:
                self.n_guess += 1
                return QpResult(z, lx, la, True, "ok", True)
        self.n_conic += 1
        solver = self._solver(nz, na)
        args: dict[str, Any] = {"h": H, "g": g, "a": A, "lba": lba, "uba": uba, "lbx": lbx, "ubx": ubx}
        if lam_x0 is not None and lam_a0 is not None:
            args.update({"lam_x0": lam_x0, "lam_a0": lam_a0})
        res = solver(**args)
        st = solver.stats()
        z = np.asarray(res["x"], dtype=np.float64).reshape(-1)
        lx = np.asarray(res["lam_x"], dtype=np.float64).reshape(-1)
        la = np.asarray(res["lam_a"], dtype=np.float64).reshape(-1)
        ok = bool(st.get("success", False)) and bool(np.all(np.isfinite(z)))
        return QpResult(z, lx, la, ok, str(st.get("return_status", "unknown")), False)


def _smax(a: FloatArray, b: float, eps: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Soft maximum of the features and its first and second derivatives in ``a``."""
    r = np.sqrt((a - b) ** 2 + eps * eps)
    return 0.5 * (a + b + r), 0.5 * (1.0 + (a - b) / r), 0.5 * eps * eps / r**3


def headway_residual(
    x: FloatArray, v: FloatArray, lead: FloatArray, cfg: FeatureConfig
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``phi = w(v) / sqrt(d(lead - x)^2 + c^2)`` (f3 = mean phi^2) and d phi/dv, d phi/dx."""
    phi, pv, px, _ = headway_derivatives(x, v, lead, cfg, second=False)
    return phi, pv, px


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


def gauss_newton(
    qp: DenseQp,
    Q: FloatArray,
    q: FloatArray,
    lin: FloatArray,
    nonlinear: Any,
    objective: Any,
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

    ``nonlinear(z) -> (r, J, C)`` or None when there is no nonlinear residual (one QP is then the
    exact solution); ``C()`` gives the PSD curvature of ``||r||^2 / 2`` to use (None: Gauss-Newton's
    ``J'J``; the longitudinal problem passes the exact one with its 2x2 blocks clipped to PSD,
    which converges in a few iterations where Gauss-Newton crawls behind a close leader).
    Steps that increase the cost are backtracked (every QP solution is feasible and the
    feasible set convex, so the segment between two iterates is too). ``objective`` is unused
    (the merit is ``z'Qz + 2q'z + lin'z + ||r||^2``, the cost up to a constant).
    """
    z = np.clip(z0, lbx, ubx)
    lx, la = lam_x0, lam_a0
    res = None if nonlinear is None else nonlinear(z)

    def merit(zz: FloatArray, rr: FloatArray) -> float:
        return float(zz @ (Q @ zz) + 2.0 * q @ zz + lin @ zz + rr @ rr)

    f = math.inf if res is None else merit(z, res[0])
    have_qp = False  # lx, la are the multipliers of a QP solved at the current z
    for it in range(1, max_iter + 1):
        if res is None:
            H, g = 2.0 * Q, 2.0 * q + lin
        else:
            r, J, curv = res
            grad = 2.0 * (Q @ z + q + J.T @ r) + lin
            if have_qp and lx is not None and la is not None:
                # KKT of the NLP at z with the last QP's multipliers (the constraints are
                # linear and z feasible): converged without solving the confirming QP
                du = grad + lx + A.T @ la
                if float(np.max(np.abs(du))) <= tol * max(1.0, float(np.max(np.abs(grad)))):
                    return GnResult(z, lx, la, True, "ok", it - 1)
            H = 2.0 * (Q + (J.T @ J if curv is None else curv()))
            g = grad - H @ z
        sol = qp.solve(H, g, A, lba, uba, lbx, ubx, lx, la)
        if not sol.ok:
            return GnResult(z, np.zeros_like(z), np.zeros(A.shape[0]), False, "QP: " + sol.status, it)
        lx, la = sol.lam_x, sol.lam_a
        if nonlinear is None:
            return GnResult(sol.z, lx, la, True, "ok", it)
        step = sol.z - z
        alpha, z_new = 1.0, sol.z
        res_new = nonlinear(z_new)
        f_new = merit(z_new, res_new[0])
        while f_new > f + 1e-12 * abs(f) and alpha > 1.0 / 32.0:
            alpha *= 0.5
            z_new = z + alpha * step
            res_new = nonlinear(z_new)
            f_new = merit(z_new, res_new[0])
        z, res, f = z_new, res_new, f_new
        have_qp = alpha == 1.0
        if float(np.max(np.abs(step))) <= tol * (1.0 + float(np.max(np.abs(z)))):
            return GnResult(z, lx, la, True, "ok", it)
    lx = np.zeros_like(z) if lx is None else lx
    la = np.zeros(A.shape[0]) if la is None else la
    return GnResult(z, lx, la, False, "Maximum_Iterations_Exceeded", max_iter)
