"""Condensed (single-shooting) form of the optimiser's two sub-problems, and its solver.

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

The arithmetic around the QPs (set-up, linearisation, residuals, warm-start layout) runs in
numba kernels: in numpy the same solve was ~100 array calls of a few us each (warm-started
median 0.63 ms; 0.41 ms with the kernels). The Gauss-Newton loop itself, DAQP included, is one
compiled call (``gauss_newton_k``, DAQP's C API called by name): in Python it cost ~25 calls
per step around each QP. ``COMPILED_GN`` switches back to the Python loop, which stays as the
reference the compiled one is tested against.

Multipliers are reported in the layout of the uncondensed (multiple-shooting) NLPs (bounds of
``v``, ``a`` as the rows' multipliers), so warm starts are interchangeable between the paths.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Protocol

import casadi as ca
import numpy as np
from numba import njit
from numba import types as nb_types

try:  # the fast interface to DAQP; CasADi's conic("daqp") is the fallback
    import daqp as _daqp
except ImportError:  # pragma: no cover - daqp is a declared dependency
    _daqp = None

from yieldpred_ros.core.types import FloatArray, IntArray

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


def blas_single_threaded() -> bool:
    """Whether a ``single_threaded_blas`` block is open (a caller inside one need not enter
    another: even a nested entry costs a generator's ~2 us)."""
    return _BLAS_DEPTH[0] > 0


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
        warm = None if lam_x0 is None or lam_a0 is None else (lam_x0, lam_a0)
        if self.plugin == "daqp" and _daqp is not None:
            # DAQP directly: simple bounds first, then the rows
            return self._daqp(H, g, A, np.concatenate([ubx, uba]), np.concatenate([lbx, lba]), warm)
        args: dict[str, Any] = {"h": H, "g": g, "a": A, "lba": lba, "uba": uba, "lbx": lbx, "ubx": ubx}
        if warm is not None:
            args.update({"lam_x0": warm[0], "lam_a0": warm[1]})
        solver = self._conic(H.shape[0], A.shape[0])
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
        bu: FloatArray,
        bl: FloatArray,
        warm: tuple[FloatArray, FloatArray] | None,
    ) -> QpResult:
        """DAQP on bounds ``bl <= (z, Az) <= bu``, from the multipliers ``warm`` if given."""
        nz = H.shape[0]
        Hc, gc, Ac = np.ascontiguousarray(H), np.ascontiguousarray(g), np.ascontiguousarray(A)
        flag = 0
        if warm is not None:
            x, _f, flag, info = _daqp.solve(Hc, gc, Ac, bu, bl, dual_start=np.concatenate(warm))
        if flag != 1:
            if warm is not None:
                self.n_retried_cold += 1
            x, _f, flag, info = _daqp.solve(Hc, gc, Ac, bu, bl)
        z = np.asarray(x, dtype=np.float64).reshape(-1)
        lam = np.asarray(info["lam"], dtype=np.float64).reshape(-1)
        ok = int(flag) == 1 and bool(np.all(np.isfinite(z)))
        return QpResult(z, lam[:nz], lam[nz:], ok, "ok" if ok else f"daqp exit flag {int(flag)}")


# -- compiled kernels ---------------------------------------------------------------------------
# The sub-problems are ~30-60 wide: in numpy a solve was ~100 small array calls of a few us
# each, several times the arithmetic. These kernels do the same arithmetic in one compiled call
# per step (numba, cached on disk: the first process compiles them once, ``optimizer.warm_up``).


@njit(cache=True)
def _smax_k(a: FloatArray, b: float, eps: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Soft maximum of ``a`` and ``b`` and its first and second derivatives in ``a``."""
    r = np.sqrt((a - b) ** 2 + eps * eps)
    return 0.5 * (a + b + r), 0.5 * (1.0 + (a - b) / r), 0.5 * eps * eps / r**3


@njit(cache=True)
def headway_residual(
    x: FloatArray, v: FloatArray, lead: FloatArray, v_min: float, v_blend: float, gap_eps: float, floor: float
) -> FloatArray:
    """``phi = w(v) / sqrt(d(lead - x)^2 + c^2)`` (f3 = mean phi^2)."""
    w = _smax_k(v, v_min, v_blend)[0]
    d = _smax_k(lead - x, 0.0, gap_eps)[0]
    return w / np.sqrt(d * d + floor * floor)


@njit(cache=True)
def psd_2x2(a: FloatArray, b: FloatArray, c: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Nearest positive semidefinite ``[[a, b], [b, c]]`` (eigenvalues clipped at 0), vectorised."""
    m, dlt = 0.5 * (a + c), np.sqrt(0.25 * (a - c) ** 2 + b * b)
    l1, l2 = np.maximum(m + dlt, 0.0), np.maximum(m - dlt, 0.0)
    # unit eigenvector of l1: (cos t, sin t), t = atan2(2b, a - c) / 2
    t = 0.5 * np.arctan2(2.0 * b, a - c)
    cs, sn = np.cos(t), np.sin(t)
    return l1 * cs * cs + l2 * sn * sn, (l1 - l2) * cs * sn, l1 * sn * sn + l2 * cs * cs


@njit(cache=True)
def lon_setup(
    x0: float,
    v0: float,
    a0: float,
    v_lim: float,
    w: FloatArray,
    psi0: float,
    psi: FloatArray,
    mask: FloatArray,
    cap: FloatArray,
    x_queue: float,
    tau: float,
    v_ceiling: float,
    Ma: FloatArray,
    Mv: FloatArray,
    ShMv: FloatArray,
    MvtMv: FloatArray,
    limits: FloatArray,
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
    FloatArray, FloatArray, FloatArray, IntArray,
]:  # fmt: skip
    """The longitudinal QP part in z = (jerk, slack of the capped points), see module docstring.

    ``limits`` = (jerk regulariser, cap penalty, a_min, a_max, jerk_max, no-cap value); the
    speed rows are ``v <= v_ceiling``. Returns Q, q, lin, A, lba, uba, lbx, ubx, Mx, bx, bv and
    the indices of the capped points that get a cap row and a slack: those that the fastest
    feasible motion (acceleration and jerk bounds, the ceiling) can bring to their cap. The
    others' rows could never be active, so leaving them out changes no optimum; a STOP solve
    far from its queue slot is then the size of a PASS one (30 instead of 60 variables).
    """
    n = psi.shape[0]
    cj, cs = limits[0] / n, limits[1] / n
    a_min, a_max, jm, no_cap = limits[2], limits[3], limits[4], limits[5]
    c = np.empty(n)
    c[0] = math.cos(psi0)
    c[1:] = np.cos(psi[:-1])
    # upper bound of x at points 1..N over every feasible jerk sequence (x_k = x_k-1 + tau c v_k-1,
    # v_k = v_k-1 + tau a_k-1, a_k <= min(a_max, a0 + k tau jm), v_k <= v_ceiling from point 2)
    x_hi = np.empty(n)
    xu, vu, au = x0, v0, a0
    for i in range(n):
        xu += tau * max(c[i], 0.0) * max(vu, 0.0)
        x_hi[i] = xu
        vu = vu + tau * au if i == 0 else min(vu + tau * au, max(v_ceiling, 0.0))
        au = min(a_max, a0 + (i + 1) * tau * jm)
    idx = np.nonzero((cap < no_cap) & (x_hi >= cap - 1e-3))[0]
    K = idx.shape[0]
    nz = n + K
    Mx = np.empty((n, n))
    Mx[0, :] = tau * c[0] * ShMv[0, :]
    for i in range(1, n):
        Mx[i, :] = Mx[i - 1, :] + tau * c[i] * ShMv[i, :]
    bv = np.empty(n)
    bx = np.empty(n)
    vp, xp = v0, x0
    for i in range(n):
        bv[i] = v0 + tau * a0 * (i + 1)
        xp += tau * c[i] * vp
        bx[i] = xp
        vp = bv[i]
    c1 = w[0] / n
    ca_ = (w[1] + w[4] * np.sin(psi) ** 2) / n
    n_mask = max(mask.sum(), 1.0)
    # Ma' diag(ca) Ma [i, k] = tau^2 sum_{m >= max(i, k)} ca_m (Ma is tau * lower ones)
    tail = np.empty(n)
    acc = 0.0
    for i in range(n - 1, -1, -1):
        acc += ca_[i]
        tail[i] = acc
    Q = np.zeros((nz, nz))
    q = np.zeros(nz)
    for i in range(n):
        for k in range(n):
            Q[i, k] = c1 * MvtMv[i, k] + tau * tau * tail[max(i, k)]
        Q[i, i] += cj
    qj = c1 * (Mv.T @ (bv - v_lim)) + (tau * a0) * tail
    if w[5] > 0.0 and mask.sum() > 0.0:
        c6 = w[5] * mask / n_mask
        Q[:n, :n] += Mx.T @ (c6.reshape((n, 1)) * Mx)
        qj += Mx.T @ (c6 * (bx - x_queue))
    q[:n] = qj
    lin = np.zeros(nz)
    for k in range(K):
        Q[n + k, n + k] = cs
        lin[n + k] = cs
    A = np.zeros((2 * n + K, nz))
    A[:n, :n] = Mv
    A[n : 2 * n, :n] = Ma
    inf = 1e20
    lba = np.empty(2 * n + K)
    uba = np.empty(2 * n + K)
    lba[:n] = -bv
    uba[:n] = v_ceiling - bv
    lba[n : 2 * n] = a_min - a0
    uba[n : 2 * n] = a_max - a0
    for k in range(K):
        i = idx[k]
        A[2 * n + k, :n] = Mx[i, :]
        A[2 * n + k, n + k] = -1.0
        lba[2 * n + k] = -inf
        uba[2 * n + k] = cap[i] - bx[i]
    lbx = np.zeros(nz)
    ubx = np.full(nz, inf)
    lbx[:n] = -jm
    ubx[:n] = jm
    return Q, q, lin, A, lba, uba, lbx, ubx, Mx, bx, bv, idx


@njit(cache=True)
def lon_linearise(
    z: FloatArray,
    bx: FloatArray,
    Mx: FloatArray,
    bv: FloatArray,
    Mv: FloatArray,
    lead: FloatArray,
    s3: float,
    feat: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Jacobian of the car-following residual ``s3 phi`` and the PSD curvature of its square / 2.

    Per point, in (v_i, x_i): ``grad grad' + phi hess`` with its 2x2 blocks clipped to PSD (the
    exact Hessian converges in a few iterations where Gauss-Newton's ``J'J`` crawls behind a
    close leader). ``feat`` = (v_min, v_blend, gap smoothing, headway floor).
    """
    n, nz = Mx.shape[0], z.shape[0]
    J, bvv, bvx, bxx = _lon_jacobian(z, bx, Mx, bv, Mv, lead, s3, feat)
    s33 = s3 * s3
    cvx = Mv.T @ ((s33 * bvx).reshape((n, 1)) * Mx)
    C = np.zeros((nz, nz))
    C[:n, :n] = (
        Mv.T @ ((s33 * bvv).reshape((n, 1)) * Mv) + cvx + cvx.T + Mx.T @ ((s33 * bxx).reshape((n, 1)) * Mx)
    )
    return J, C


@njit(cache=True)
def _lon_jacobian(
    z: FloatArray, bx: FloatArray, Mx: FloatArray, bv: FloatArray, Mv: FloatArray, lead: FloatArray,
    s3: float, feat: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """``lon_linearise``'s Jacobian and the 2x2 blocks its curvature is built from (the
    convergence test needs only the Jacobian: the three n x n products are left to the caller)."""
    n, nz = Mx.shape[0], z.shape[0]
    j = z[:n]
    x = bx + Mx @ j
    v = bv + Mv @ j
    w, dw, ddw = _smax_k(v, feat[0], feat[1])
    d, dd, ddd = _smax_k(lead - x, 0.0, feat[2])
    den2 = d * d + feat[3] * feat[3]
    e = 1.0 / np.sqrt(den2)
    e3 = e / den2
    ex = d * dd * e3  # dE/dx (the gap shrinks with x)
    phi = w * e
    dv, dx = dw * e, w * ex
    exx = -(dd * dd + d * ddd) * e3 + 3.0 * (d * dd) ** 2 * e3 / den2
    bvv, bvx, bxx = psd_2x2(dv * dv + phi * ddw * e, dv * dx + phi * dw * ex, dx * dx + phi * w * exx)
    J = np.zeros((n, nz))
    J[:, :n] = s3 * (dv.reshape((n, 1)) * Mv + dx.reshape((n, 1)) * Mx)
    return J, bvv, bvx, bxx


@njit(cache=True)
def lon_residual(
    z: FloatArray, bx: FloatArray, Mx: FloatArray, bv: FloatArray, Mv: FloatArray, lead: FloatArray,
    s3: float, feat: FloatArray,
) -> FloatArray:  # fmt: skip
    n = Mx.shape[0]
    j = z[:n]
    return s3 * headway_residual(bx + Mx @ j, bv + Mv @ j, lead, feat[0], feat[1], feat[2], feat[3])


@njit(cache=True)
def lat_residual(z: FloatArray, psi0: float, Ml: FloatArray, s5a: FloatArray) -> FloatArray:
    """f5's ``sqrt(c5) a sin(psi)`` with ``psi = psi0 + Ml omega``."""
    return s5a * np.sin(psi0 + Ml @ z)


@njit(cache=True)
def lat_linearise(
    z: FloatArray, psi0: float, Ml: FloatArray, s5a: FloatArray
) -> tuple[FloatArray, FloatArray]:
    J = _lat_jacobian(z, psi0, Ml, s5a)
    return J, J.T @ J


@njit(cache=True)
def _lat_jacobian(z: FloatArray, psi0: float, Ml: FloatArray, s5a: FloatArray) -> FloatArray:
    n = Ml.shape[0]
    return (s5a * np.cos(psi0 + Ml @ z)).reshape((n, 1)) * Ml


@njit(cache=True)
def merit(Q: FloatArray, q: FloatArray, lin: FloatArray, z: FloatArray, r: FloatArray) -> float:
    """The cost up to a constant: ``z'Qz + 2q'z + lin'z + ||r||^2``."""
    return float(z @ (Q @ z) + 2.0 * (q @ z) + lin @ z + r @ r)


@njit(cache=True)
def gn_qp(
    Q: FloatArray,
    q: FloatArray,
    lin: FloatArray,
    z: FloatArray,
    r: FloatArray,
    J: FloatArray,
    C: FloatArray,
    A: FloatArray,
    lx: FloatArray,
    la: FloatArray,
    check_kkt: bool,
    tol: float,
) -> tuple[FloatArray, FloatArray, bool]:
    """The QP of one Gauss-Newton step at ``z`` (H, g), and whether z is already a KKT point.

    The KKT test uses the last QP's multipliers (the constraints are linear and z feasible),
    so convergence needs no confirming QP.
    """
    grad = _gn_grad(Q, q, lin, z, r, J)
    done = check_kkt and _kkt_holds(grad, A, lx, la, tol)
    H = 2.0 * (Q + C)
    return H, grad - H @ z, done


@njit(cache=True)
def _gn_grad(
    Q: FloatArray, q: FloatArray, lin: FloatArray, z: FloatArray, r: FloatArray, J: FloatArray
) -> FloatArray:
    return 2.0 * (Q @ z + q + J.T @ r) + lin


@njit(cache=True)
def _kkt_holds(grad: FloatArray, A: FloatArray, lx: FloatArray, la: FloatArray, tol: float) -> bool:
    """Stationarity with the last QP's multipliers, to ``tol`` relative to the gradient."""
    du = grad + lx + A.T @ la
    return bool(np.abs(du).max() <= tol * max(1.0, np.abs(grad).max()))


@njit(cache=True)
def rows_hold(A: FloatArray, z: FloatArray, lba: FloatArray, uba: FloatArray) -> bool:
    Az = A @ z
    return bool(np.all(Az >= lba - 1e-9) and np.all(Az <= uba + 1e-9))


@njit(cache=True)
def lat_setup(
    psi0: float, w: FloatArray, MltMl: FloatArray, Ml_sum: FloatArray, limits: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The lateral QP part in z = omega: Q, q, lba, uba (rows Ml), lbx, ubx.

    ``limits`` = (omega regulariser, psi_max, omega_max).
    """
    n = MltMl.shape[0]
    c4 = w[3] / n
    Q = c4 * MltMl
    for i in range(n):
        Q[i, i] += limits[0] / n
    pm, om = limits[1], limits[2]
    return (
        Q,
        c4 * psi0 * Ml_sum,
        np.full(n, -pm - psi0),
        np.full(n, pm - psi0),
        np.full(n, -om),
        np.full(n, om),
    )


@njit(cache=True)
def lon_finish(
    z: FloatArray,
    lam_x: FloatArray,
    lam_a: FloatArray,
    idx: IntArray,
    a0: float,
    v0: float,
    y0: float,
    tau: float,
    bv: FloatArray,
    bx: FloatArray,
    Ma: FloatArray,
    Mv: FloatArray,
    Mx: FloatArray,
    psi0: float,
    psi: FloatArray,
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray
]:
    """States of the optimum and its warm start in the multiple-shooting layout.

    Returns x, y, v, a, jerk, slack (points 1..N), and the stage-major primal vector, row
    multipliers and bound multipliers of the longitudinal NLP (interchangeable with the
    sqpmethod/IPOPT path's).
    """
    n = Ma.shape[0]
    jerk = z[:n].copy()
    slack = np.zeros(n)
    lam_x5 = np.zeros((n, 5))
    lam_g4 = np.zeros((n, 4))
    for k in range(idx.shape[0]):
        slack[idx[k]] = z[n + k]
        lam_x5[idx[k], 4] = lam_x[n + k]
        lam_g4[idx[k], 3] = lam_a[2 * n + k]
    a = a0 + Ma @ jerk
    v = bv + Mv @ jerk
    x = bx + Mx @ jerk
    y = np.empty(n)
    acc, vp = y0, v0
    for i in range(n):
        acc += tau * vp * math.sin(psi0 if i == 0 else psi[i - 1])
        y[i] = acc
        vp = v[i]
    lam_x5[:, 0] = lam_x[:n]
    lam_x5[:, 2] = lam_a[:n]
    lam_x5[:, 3] = lam_a[n : 2 * n]
    primal = np.empty((n, 5))
    primal[:, 0] = jerk
    primal[:, 1] = x
    primal[:, 2] = v
    primal[:, 3] = a
    primal[:, 4] = slack
    return x, y, v, a, jerk, slack, primal.reshape(-1), lam_g4.reshape(-1), lam_x5.reshape(-1)


# -- DAQP from compiled code ----------------------------------------------------------------------
# The daqp wheel's extension module exports DAQP's C API (daqp_quadprog, daqp_dual_init_active,
# daqp_default_settings). Loaded into LLVM's symbol table, the kernels call it by name, so the
# whole Gauss-Newton loop runs compiled and numba's on-disk cache stays valid across processes
# (a ctypes pointer would be an address baked into the code). The structs are filled by hand in
# the layout of DAQP's types.h / api.h (DAQPProblem: n, m, ms, then H, f, A, bupper, blower,
# sense, break_points, nh, problem_type; DAQPResult: x, lam, fval, soft_slack, exitflag, ...);
# the settings come from daqp_default_settings, so their layout never matters here.
# ``test_condensed`` checks the compiled path against daqp.solve, cold and warm, to the bit.

_DAQP_C = [False]
COMPILED_GN = [True]  # False: the Python loop (kept as the reference the compiled one is tested against)


def daqp_compiled_available() -> bool:
    """Whether DAQP's C API could be loaded for the compiled Gauss-Newton (once per process)."""
    if not _DAQP_C[0] and _daqp is not None:
        try:
            import llvmlite.binding as llvm

            llvm.load_library_permanently(_daqp.__file__)
            _DAQP_C[0] = True
        except Exception:  # pragma: no cover - the wheel always carries its library
            return False
    return _DAQP_C[0]


_u64 = nb_types.uint64  # a pointer, passed as its address
_c_quadprog: Any = nb_types.ExternalFunction("daqp_quadprog", nb_types.int32(_u64, _u64, _u64))
_c_dual_init: Any = nb_types.ExternalFunction("daqp_dual_init_active", nb_types.void(_u64, _u64))
_c_defaults: Any = nb_types.ExternalFunction("daqp_default_settings", nb_types.int32(_u64))


@njit(cache=True)
def daqp_settings_k() -> FloatArray:
    """DAQP's default settings, as the bytes of a DAQPSettings (256 bytes, larger than it is)."""
    s = np.zeros(32)
    _c_defaults(s.ctypes.data)
    return s


@njit(cache=True)
def _daqp_once(
    H: FloatArray, g: FloatArray, A: FloatArray, bu: FloatArray, bl: FloatArray, lam0: FloatArray,
    warm: bool, settings: FloatArray,
) -> tuple[FloatArray, FloatArray, int]:  # fmt: skip
    n, m = H.shape[0], bu.shape[0]
    sense = np.zeros(m, np.int32)
    x = np.zeros(n)
    lam = np.zeros(m)
    prob = np.zeros(32, np.int64)  # 80 bytes used; zeros past them whatever the version adds
    pi = prob.view(np.int32)
    pi[0], pi[1], pi[2] = n, m, m - A.shape[0]
    prob[2], prob[3], prob[4] = H.ctypes.data, g.ctypes.data, A.ctypes.data
    prob[5], prob[6], prob[7] = bu.ctypes.data, bl.ctypes.data, sense.ctypes.data
    res = np.zeros(16, np.int64)  # 64 bytes used
    res[0], res[1] = x.ctypes.data, lam.ctypes.data
    if warm:
        _c_dual_init(prob.ctypes.data, lam0.ctypes.data)
    _c_quadprog(res.ctypes.data, prob.ctypes.data, settings.ctypes.data)
    # numba frees an array after its last use, and an address taken with .ctypes.data is not a
    # use: without these reads after the call, ``sense`` (and ``prob``) could be freed before
    # DAQP reads them (seen: 2 % of repeated solves differed, and a pool test failed at random)
    keep = prob[0] + (sense[0] if m > 0 else 0)
    return x, lam, int(res.view(np.int32)[8]) + 0 * int(keep)


@njit(cache=True)
def daqp_k(
    H: FloatArray, g: FloatArray, A: FloatArray, bu: FloatArray, bl: FloatArray, lam0: FloatArray,
    warm: bool, settings: FloatArray,
) -> tuple[FloatArray, FloatArray, int, int]:  # fmt: skip
    """``DenseQp._daqp`` compiled: (x, lam, exit flag, 1 if a rejected warm start was retried cold)."""
    Hc, gc, Ac = np.ascontiguousarray(H), np.ascontiguousarray(g), np.ascontiguousarray(A)
    flag = 0
    if warm:
        x, lam, flag = _daqp_once(Hc, gc, Ac, bu, bl, lam0, True, settings)
    retried = 0
    if flag != 1:
        retried = 1 if warm else 0
        x, lam, flag = _daqp_once(Hc, gc, Ac, bu, bl, lam0, False, settings)
    return x, lam, flag, retried


@njit(cache=True)
def _gn_residual(
    kind: int, z: FloatArray, psi0: float, Ml: FloatArray, s5a: FloatArray, bx: FloatArray, Mx: FloatArray,
    bv: FloatArray, Mv: FloatArray, lead: FloatArray, s3: float, feat: FloatArray,
) -> FloatArray:  # fmt: skip
    if kind == 1:
        return lat_residual(z, psi0, Ml, s5a)
    return lon_residual(z, bx, Mx, bv, Mv, lead, s3, feat)


@njit(cache=True)
def _gn_linearise(
    kind: int, z: FloatArray, psi0: float, Ml: FloatArray, s5a: FloatArray, bx: FloatArray, Mx: FloatArray,
    bv: FloatArray, Mv: FloatArray, lead: FloatArray, s3: float, feat: FloatArray, curvature: bool,
) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """(Jacobian, curvature) of the sub-problem's residual; without ``curvature`` the Jacobian
    alone (the same arithmetic) and an empty curvature: the convergence test needs no more."""
    if not curvature:
        none = np.zeros((0, 0))
        if kind == 1:
            return _lat_jacobian(z, psi0, Ml, s5a), none
        return _lon_jacobian(z, bx, Mx, bv, Mv, lead, s3, feat)[0], none
    if kind == 1:
        return lat_linearise(z, psi0, Ml, s5a)
    return lon_linearise(z, bx, Mx, bv, Mv, lead, s3, feat)


@njit(cache=True)
def gauss_newton_k(
    kind: int,
    Q: FloatArray,
    q: FloatArray,
    lin: FloatArray,
    A: FloatArray,
    lba: FloatArray,
    uba: FloatArray,
    lbx: FloatArray,
    ubx: FloatArray,
    z0: FloatArray,
    lam_x0: FloatArray,
    lam_a0: FloatArray,
    warm: bool,
    max_iter: int,
    tol: float,
    psi0: float,
    Ml: FloatArray,
    s5a: FloatArray,
    bx: FloatArray,
    Mx: FloatArray,
    bv: FloatArray,
    Mv: FloatArray,
    lead: FloatArray,
    s3: float,
    feat: FloatArray,
    settings: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, int, int, int, int, int]:
    """``gauss_newton`` with DAQP as the QP solver, compiled; the same steps and answers.

    ``kind``: 0 no nonlinear residual (one QP), 1 lateral (``lat_residual``), 2 longitudinal
    (``lon_residual``); the other kind's arrays are unused. Returns z, lam_x, lam_a, status
    (0 ok, 1 QP failed, 2 iteration limit), the failing QP's exit flag, iterations, QPs solved
    and warm starts retried cold.
    """
    nz, na = z0.shape[0], A.shape[0]
    z = np.minimum(np.maximum(z0, lbx), ubx)
    bu = np.concatenate((ubx, uba))
    bl = np.concatenate((lbx, lba))
    lx = lam_x0.copy()
    la = lam_a0.copy()
    have_warm = warm
    n_qp, n_retry = 0, 0
    if kind == 0:
        lam0 = np.concatenate((lx, la))
        x, lam, flag, rt = daqp_k(2.0 * Q, 2.0 * q + lin, A, bu, bl, lam0, have_warm, settings)
        n_qp, n_retry = 1, rt
        if flag != 1 or not np.all(np.isfinite(x)):
            return z, np.zeros(nz), np.zeros(na), 1, flag, 1, n_qp, n_retry
        return x, lam[:nz].copy(), lam[nz:].copy(), 0, flag, 1, n_qp, n_retry
    r = _gn_residual(kind, z, psi0, Ml, s5a, bx, Mx, bv, Mv, lead, s3, feat)
    f = merit(Q, q, lin, z, r)
    have_qp = False
    for it in range(1, max_iter + 1):
        if have_qp and have_warm:
            # converged? (``gn_qp``'s test; the curvature, most of a linearisation, only if not)
            J, _ = _gn_linearise(kind, z, psi0, Ml, s5a, bx, Mx, bv, Mv, lead, s3, feat, False)
            if _kkt_holds(_gn_grad(Q, q, lin, z, r, J), A, lx, la, tol):
                return z, lx, la, 0, 1, it - 1, n_qp, n_retry
        J, C = _gn_linearise(kind, z, psi0, Ml, s5a, bx, Mx, bv, Mv, lead, s3, feat, True)
        H, g, _ = gn_qp(Q, q, lin, z, r, J, C, A, z, z, False, tol)
        x, lam, flag, rt = daqp_k(H, g, A, bu, bl, np.concatenate((lx, la)), have_warm, settings)
        n_qp += 1
        n_retry += rt
        if flag != 1 or not np.all(np.isfinite(x)):
            return z, np.zeros(nz), np.zeros(na), 1, flag, it, n_qp, n_retry
        lx, la = lam[:nz].copy(), lam[nz:].copy()
        have_warm = True
        step = x - z
        if np.abs(step).max() <= tol * (1.0 + np.abs(x).max()):
            return x, lx, la, 0, 1, it, n_qp, n_retry
        alpha, z_new = 1.0, x
        r_new = _gn_residual(kind, z_new, psi0, Ml, s5a, bx, Mx, bv, Mv, lead, s3, feat)
        f_new = merit(Q, q, lin, z_new, r_new)
        feasible = it > 1 or rows_hold(A, z, lba, uba)
        while feasible and f_new > f + 1e-12 * abs(f) and alpha > 1.0 / 32.0:
            alpha *= 0.5
            z_new = z + alpha * step
            r_new = _gn_residual(kind, z_new, psi0, Ml, s5a, bx, Mx, bv, Mv, lead, s3, feat)
            f_new = merit(Q, q, lin, z_new, r_new)
        z, r, f = z_new, r_new, f_new
        have_qp = alpha == 1.0
    return z, lx, la, 2, 1, max_iter, n_qp, n_retry


@njit(cache=True)
def solve_condensed_k(
    x0: float,
    y0: float,
    v0: float,
    a0: float,
    psi0: float,
    v_lim: float,
    w: FloatArray,
    x_queue: float,
    tau: float,
    v_ceiling: float,
    has: float,
    lead: FloatArray,
    mask: FloatArray,
    cap: FloatArray,
    a_fix: FloatArray,
    a_rel: FloatArray,
    lat_warm: bool,
    lat_primal0: FloatArray,
    lat_lam0: FloatArray,
    lon_warm: bool,
    lon_primal0: FloatArray,
    lon_lam_g0: FloatArray,
    lon_lam_x0: FloatArray,
    Ml: FloatArray,
    MltMl: FloatArray,
    Ml_sum: FloatArray,
    lat_limits: FloatArray,
    Ma: FloatArray,
    Mv: FloatArray,
    ShMv: FloatArray,
    MvtMv: FloatArray,
    limits: FloatArray,
    feat: FloatArray,
    max_iter: int,
    tol: float,
    settings: FloatArray,
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, IntArray,
]:  # fmt: skip
    """One whole condensed solve (``TrajectoryOptimizer._solve_condensed``'s steps) in one call.

    Lateral then longitudinal Gauss-Newton, warm starts unpacked from and packed into the
    multiple-shooting layout. Returns x, y, v, a, psi, jerk, omega, slack, the longitudinal
    primal, row and bound multipliers, the lateral primal and multipliers (stage-major), and
    ``info`` = (lateral status, its QP flag, iterations, longitudinal status, flag, iterations,
    QPs solved, warm starts retried cold, 1 if x, v and psi are all finite) with the statuses of
    ``gauss_newton_k``.
    """
    n = Ml.shape[0]
    e1 = np.zeros(1)
    e2 = np.zeros((1, 1))
    info = np.zeros(9, np.int64)
    # 1. lateral
    Ql, ql, lba_l, uba_l, lbx_l, ubx_l = lat_setup(psi0, w, MltMl, Ml_sum, lat_limits)
    c5 = w[4] / n
    kind_l = 1 if (c5 > 0.0 and np.any(a_fix != 0.0)) else 0
    if lat_warm:
        om0 = lat_primal0[0::2].copy()
        lx0, la0 = lat_lam0[0::2].copy(), lat_lam0[1::2].copy()
    else:
        om0, lx0, la0 = np.zeros(n), np.zeros(n), np.zeros(n)
    omega, lat_lx, lat_la, st, fl, it, nq, nr = gauss_newton_k(
        kind_l, Ql, ql, np.zeros(n), Ml, lba_l, uba_l, lbx_l, ubx_l, om0, lx0, la0, lat_warm, max_iter, tol,
        psi0, Ml, math.sqrt(c5) * a_fix, e1, e2, e1, e2, e1, 0.0, e1, settings,
    )  # fmt: skip
    info[0], info[1], info[2], info[6], info[7] = st, fl, it, nq, nr
    psi = psi0 + Ml @ omega
    # 2. longitudinal
    Q, q, lin, A, lba, uba, lbx, ubx, Mx, bx, bv, idx = lon_setup(
        x0, v0, a0, v_lim, w, psi0, psi, mask, cap, x_queue, tau, v_ceiling, Ma, Mv, ShMv, MvtMv, limits
    )
    s3 = math.sqrt(w[2] / n) * has
    K = idx.shape[0]
    if lon_warm:
        j0 = lon_primal0[0::5].copy()
        lxm = lon_lam_x0.reshape((n, 5))
        lgm = lon_lam_g0.reshape((n, 4))
        lxl = np.empty(n + K)
        lxl[:n] = lxm[:, 0]
        lal = np.empty(2 * n + K)
        lal[:n] = lxm[:, 2]
        lal[n : 2 * n] = lxm[:, 3]
        for k in range(K):
            lxl[n + k] = lxm[idx[k], 4]
            lal[2 * n + k] = lgm[idx[k], 3]
    else:
        prev = np.empty(n)
        prev[0] = a0
        prev[1:] = a_rel[:-1]
        j0 = (a_rel - prev) / tau
        lxl, lal = np.zeros(n + K), np.zeros(2 * n + K)
    z0 = np.empty(n + K)
    z0[:n] = j0
    for k in range(K):
        i = idx[k]
        z0[n + k] = max(bx[i] + Mx[i] @ j0 - cap[i], 0.0)
    kind = 2 if s3 > 0.0 else 0
    z, lon_lx, lon_la, st, fl, it, nq, nr = gauss_newton_k(
        kind, Q, q, lin, A, lba, uba, lbx, ubx, z0, lxl, lal, lon_warm, max_iter, tol,
        0.0, e2, e1, bx, Mx, bv, Mv, lead, s3, feat, settings,
    )  # fmt: skip
    info[3], info[4], info[5] = st, fl, it
    info[6] += nq
    info[7] += nr
    x, y, v, a, jerk, slack, primal, lam_g, lam_x = lon_finish(
        z, lon_lx, lon_la, idx, a0, v0, y0, tau, bv, bx, Ma, Mv, Mx, psi0, psi
    )
    lat_primal = np.empty((n, 2))
    lat_primal[:, 0], lat_primal[:, 1] = omega, psi
    lat_lam = np.empty((n, 2))
    lat_lam[:, 0], lat_lam[:, 1] = lat_lx, lat_la
    info[8] = 1 if (np.isfinite(x).all() and np.isfinite(v).all() and np.isfinite(psi).all()) else 0
    return (
        x, y, v, a, psi, jerk, omega, slack, primal, lam_g, lam_x, lat_primal.reshape(-1),
        lat_lam.reshape(-1), info,
    )  # fmt: skip


@njit(cache=True)
def solve_problem_k(
    x0: float,
    y0: float,
    v0: float,
    a0: float,
    psi0: float,
    v_lim: float,
    w: FloatArray,
    x_queue: float,
    tau: float,
    v_ceiling: float,
    lead_rear: FloatArray,
    no_leader: float,
    i_launch: int,
    capped: bool,
    jerk_step: float,
    lat_warm: bool,
    lat_primal0: FloatArray,
    lat_lam0: FloatArray,
    lon_warm: bool,
    lon_primal0: FloatArray,
    lon_lam_g0: FloatArray,
    lon_lam_x0: FloatArray,
    Ml: FloatArray,
    MltMl: FloatArray,
    Ml_sum: FloatArray,
    lat_limits: FloatArray,
    Ma: FloatArray,
    Mv: FloatArray,
    ShMv: FloatArray,
    MvtMv: FloatArray,
    limits: FloatArray,
    feat: FloatArray,
    max_iter: int,
    tol: float,
    settings: FloatArray,
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, IntArray,
]:  # fmt: skip
    """``solve_condensed_k`` from a ProblemInput's own terms: the leader (an empty
    ``lead_rear``: none, the rear at ``no_leader``), the f6 mask and the cap before launch
    (``i_launch``, ``capped``, ``x_queue``), ``a0`` released at the jerk bound (``jerk_step`` =
    jerk_max x tau) and the lateral problem's fixed accelerations (the warm start's, else the
    released ones) are built here instead of in Python (a few us of numpy each per solve)."""
    n = Ml.shape[0]
    has = 1.0 if lead_rear.shape[0] > 0 else 0.0
    lead = lead_rear.copy() if lead_rear.shape[0] > 0 else np.full(n, no_leader)
    k = max(0, min(n, i_launch))
    mask = np.zeros(n)
    cap = np.full(n, limits[5])
    for i in range(k):
        mask[i] = 1.0
        if capped:
            cap[i] = x_queue
    sign = 1.0 if a0 >= 0.0 else -1.0  # math.copysign(1.0, a0) for the a0 this can be
    a_rel = np.empty(n)
    for i in range(n):
        a_rel[i] = sign * max(abs(a0) - jerk_step * (i + 1), 0.0)
    a_fix = lon_primal0.reshape((n, 5))[:, 3].copy() if lon_warm else a_rel
    return solve_condensed_k(
        x0, y0, v0, a0, psi0, v_lim, w, x_queue, tau, v_ceiling, has, lead, mask, cap, a_fix, a_rel,
        lat_warm, lat_primal0, lat_lam0, lon_warm, lon_primal0, lon_lam_g0, lon_lam_x0,
        Ml, MltMl, Ml_sum, lat_limits, Ma, Mv, ShMv, MvtMv, limits, feat, max_iter, tol, settings,
    )  # fmt: skip


def gn_status(code: int, flag: int) -> tuple[bool, str]:
    """(ok, status) of a ``gauss_newton_k`` status code, worded as ``gauss_newton``'s."""
    if code == 1:
        return False, f"QP: daqp exit flag {flag}"
    if code == 2:
        return False, "Maximum_Iterations_Exceeded"
    return True, "ok"


def compiled_settings() -> FloatArray:
    """DAQP's default settings for the compiled kernels (built once per process)."""
    if not _SETTINGS:
        _SETTINGS.append(daqp_settings_k())
    return _SETTINGS[0]


_SETTINGS: list[FloatArray] = []


class Residual(Protocol):
    """The nonlinear residual of a sub-problem: ``r(z)`` and ``(J, curvature)`` at z."""

    def residual(self, z: FloatArray) -> FloatArray: ...

    def linearise(self, z: FloatArray) -> tuple[FloatArray, FloatArray]: ...


@dataclass(frozen=True)
class LonResidual:
    bx: FloatArray
    Mx: FloatArray
    bv: FloatArray
    Mv: FloatArray
    lead: FloatArray
    s3: float
    feat: FloatArray

    def residual(self, z: FloatArray) -> FloatArray:
        out: FloatArray = lon_residual(z, self.bx, self.Mx, self.bv, self.Mv, self.lead, self.s3, self.feat)
        return out

    def linearise(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        out: tuple[FloatArray, FloatArray] = lon_linearise(
            z, self.bx, self.Mx, self.bv, self.Mv, self.lead, self.s3, self.feat
        )
        return out


@dataclass(frozen=True)
class LatResidual:
    psi0: float
    Ml: FloatArray
    s5a: FloatArray

    def residual(self, z: FloatArray) -> FloatArray:
        out: FloatArray = lat_residual(z, self.psi0, self.Ml, self.s5a)
        return out

    def linearise(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        out: tuple[FloatArray, FloatArray] = lat_linearise(z, self.psi0, self.Ml, self.s5a)
        return out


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
    nl: Residual | None,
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

    ``nl`` is None when there is no nonlinear residual (one QP is then the exact solution).
    Steps that increase the cost are backtracked on the residual alone (every QP solution is
    feasible and the feasible set convex, so the segment between two iterates is too); a step
    already below the tolerance is taken whole, and so is the first step out of an infeasible
    warm start (it also restores feasibility and may raise the cost: backtracking it only
    crawled, 1/32 of the way per iteration, 20 iterations measured).
    """
    z = np.clip(z0, lbx, ubx)
    lx, la = lam_x0, lam_a0
    if nl is None:
        sol = qp.solve(2.0 * Q, 2.0 * q + lin, A, lba, uba, lbx, ubx, lx, la)
        if not sol.ok:
            return GnResult(z, np.zeros_like(z), np.zeros(A.shape[0]), False, "QP: " + sol.status, 1)
        return GnResult(sol.z, sol.lam_x, sol.lam_a, True, "ok", 1)
    r = nl.residual(z)
    f = merit(Q, q, lin, z, r)
    have_qp = False  # lx, la are the multipliers of a QP solved at the current z
    for it in range(1, max_iter + 1):
        J, C = nl.linearise(z)
        if have_qp and lx is not None and la is not None:
            H, g, done = gn_qp(Q, q, lin, z, r, J, C, A, lx, la, True, tol)
            if done:
                return GnResult(z, lx, la, True, "ok", it - 1)
        else:
            H, g, _ = gn_qp(Q, q, lin, z, r, J, C, A, z, z, False, tol)
        sol = qp.solve(H, g, A, lba, uba, lbx, ubx, lx, la)
        if not sol.ok:
            return GnResult(z, np.zeros_like(z), np.zeros(A.shape[0]), False, "QP: " + sol.status, it)
        lx, la = sol.lam_x, sol.lam_a
        step = sol.z - z
        if float(np.abs(step).max()) <= tol * (1.0 + float(np.abs(sol.z).max())):
            return GnResult(sol.z, lx, la, True, "ok", it)
        alpha, z_new = 1.0, sol.z
        r_new = nl.residual(z_new)
        f_new = merit(Q, q, lin, z_new, r_new)
        feasible = it > 1 or rows_hold(A, z, lba, uba)
        while feasible and f_new > f + 1e-12 * abs(f) and alpha > 1.0 / 32.0:
            alpha *= 0.5
            z_new = z + alpha * step
            r_new = nl.residual(z_new)
            f_new = merit(Q, q, lin, z_new, r_new)
        z, r, f = z_new, r_new, f_new
        have_qp = alpha == 1.0
    lx = np.zeros_like(z) if lx is None else lx
    la = np.zeros(A.shape[0]) if la is None else la
    return GnResult(z, lx, la, False, "Maximum_Iterations_Exceeded", max_iter)

