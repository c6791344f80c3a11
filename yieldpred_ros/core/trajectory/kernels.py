"""Compiled kernels of the predictor's per-vehicle arithmetic around the solves.

At 200 vehicles a cycle makes ~570 solves, and the numpy around each one (a speed trend on a
dozen points, the warm start shifted, the path combined with constant acceleration) cost
more per vehicle than the arithmetic: ~15 small array calls of a few microseconds each. The
kernels below do the same arithmetic in one compiled call each (numba, cached on disk;
``warm_up`` compiles or loads them once per process, with the solver's kernels). The numpy
versions they replace are in git history; ``test_traj_kernels`` checks each against a plain
numpy statement of the same formula.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from yieldpred_ros.core.types import FloatArray


def kernel_array(x: FloatArray) -> FloatArray:
    """Contiguous, writeable float64: the one array type the kernels are compiled for (a
    read-only or strided one, e.g. read from a buffer, would compile another variant, ~20 s,
    inside a cycle)."""
    a = np.ascontiguousarray(x, dtype=np.float64)
    return a if a.flags.writeable else a.copy()


@njit(cache=True)
def trend_k(t: FloatArray, v: FloatArray, now_s: float, window_s: float) -> float:
    """Least-squares slope of ``v`` over ``t`` in ``[now_s - window_s, now_s]`` (finite speeds
    only); NaN with fewer than 3 points or a span under half the window."""
    lo, hi = now_s - window_s - 1e-6, now_s + 1e-6
    m, st, sv, first, last = 0, 0.0, 0.0, math.inf, -math.inf
    for i in range(t.shape[0]):
        if t[i] >= lo and t[i] <= hi and math.isfinite(v[i]):
            m += 1
            st += t[i]
            sv += v[i]
            first = min(first, t[i])
            last = max(last, t[i])
    if m < 3 or last - first < 0.5 * window_s - 1e-6:
        return math.nan
    tm, vm = st / m, sv / m
    num, den = 0.0, 0.0
    for i in range(t.shape[0]):
        if t[i] >= lo and t[i] <= hi and math.isfinite(v[i]):
            tc = t[i] - tm
            num += tc * (v[i] - vm)
            den += tc * tc
    return num / den


@njit(cache=True)
def window_max_k(t: FloatArray, v: FloatArray, now_s: float, window_s: float) -> float:
    """Largest finite ``v`` with ``t`` in ``[now_s - window_s, now_s]``; NaN when none."""
    lo, hi = now_s - window_s - 1e-6, now_s + 1e-6
    best = -math.inf
    for i in range(t.shape[0]):
        if t[i] >= lo and t[i] <= hi and math.isfinite(v[i]):
            best = max(best, v[i])
    return best if best > -math.inf else math.nan


@njit(cache=True)
def shift_stages_k(vec: FloatArray, n: int, steps: int) -> FloatArray:
    """Drop the first ``steps`` of ``n`` equal stage blocks of ``vec`` and repeat the last."""
    w = vec.shape[0] // n
    k = min(max(steps, 0), n - 1)
    out = np.empty_like(vec)
    for i in range(n):
        src = min(i + k, n - 1) * w
        for j in range(w):
            out[i * w + j] = vec[src + j]
    return out


@njit(cache=True)
def shift_warm_k(
    l0: FloatArray, l1: FloatArray, l2: FloatArray, t0: FloatArray, t1: FloatArray, t2: FloatArray,
    n: int, steps: int,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """``shift_stages_k`` of a warm start's six vectors in one call."""
    return (
        shift_stages_k(l0, n, steps), shift_stages_k(l1, n, steps), shift_stages_k(l2, n, steps),
        shift_stages_k(t0, n, steps), shift_stages_k(t1, n, steps), shift_stages_k(t2, n, steps),
    )  # fmt: skip


@njit(cache=True)
def combine_k(
    s: FloatArray,
    lat: FloatArray,
    v: FloatArray,
    a: FloatArray,
    s0: float,
    l0: float,
    v0: float,
    a0: float,
    psi: float,
    w: float,
    dt: float,
    stop: bool,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(1 - w)`` x the optimiser's path (s, l, v, a) + ``w`` x constant acceleration ``a0`` from
    (s0, l0, v0) along heading ``psi`` (a braking vehicle stops, then stands); a STOP path no
    further than the optimiser's own stop, and no faster there than the optimiser."""
    n = s.shape[0]
    vv = max(v0, 0.0) if math.isfinite(v0) else 0.0
    aa = a0 if math.isfinite(a0) else 0.0
    pp = psi if math.isfinite(psi) else 0.0
    cp, sp = math.cos(pp), math.sin(pp)
    t_stop = vv / -aa if (aa < 0.0 and vv > 0.0) else math.inf
    out_s, out_l, out_v, out_a = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    s_max = -math.inf
    for i in range(n):
        s_max = max(s_max, s[i])
    for i in range(n):
        t = dt * (i + 1)
        tt = min(t, t_stop)
        dist = max(vv * tt + 0.5 * aa * tt * tt, 0.0)
        cv = max(vv + aa * t, 0.0)
        ca = aa if (cv > 0.0 or aa >= 0.0) else 0.0
        out_s[i] = (1.0 - w) * s[i] + w * (s0 + cp * dist)
        out_l[i] = (1.0 - w) * lat[i] + w * (l0 + sp * dist)
        out_v[i] = (1.0 - w) * v[i] + w * cv
        out_a[i] = (1.0 - w) * a[i] + w * ca
        if stop and out_s[i] > s_max:
            out_s[i] = s_max
            out_v[i] = min(out_v[i], v[i])
            out_a[i] = a[i]
    return out_s, out_l, out_v, out_a


_WARM = [False]


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel here, once per process."""
    if _WARM[0]:
        return
    _WARM[0] = True
    t = np.arange(5, dtype=np.float64) * 0.1
    trend_k(t, t.copy(), 0.4, 1.0)
    window_max_k(t, t.copy(), 0.4, 1.0)
    shift_stages_k(np.arange(10, dtype=np.float64), 5, 1)
    e = np.arange(10, dtype=np.float64)
    shift_warm_k(e, e, e, e, e, e, 5, 1)
    z = np.zeros(5)
    combine_k(z, z, z, z, 0.0, 0.0, 1.0, 0.5, 0.0, 0.4, 0.1, True)
