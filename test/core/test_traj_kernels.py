"""The compiled kernels around the solves (``trajectory.kernels``) against plain numpy
statements of the same formulas, on random inputs with the edge cases that branch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from yieldpred_ros.core.trajectory import kernels
from yieldpred_ros.core.trajectory.baseline import constant_acceleration
from yieldpred_ros.core.trajectory.reference import speed_trend


def _trend_numpy(t: np.ndarray, v: np.ndarray, now: float, window: float) -> float | None:
    keep = (t >= now - window - 1e-6) & (t <= now + 1e-6) & np.isfinite(v)
    tt, vv = t[keep], v[keep]
    if len(tt) < 3 or tt[-1] - tt[0] < 0.5 * window - 1e-6:
        return None
    tc = tt - tt.mean()
    return float(np.dot(tc, vv - vv.mean()) / np.dot(tc, tc))


@pytest.mark.parametrize("seed", range(6))
def test_speed_trend_and_window_max(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = int(rng.integers(0, 25))
    t = np.round(np.sort(rng.uniform(0.0, 2.5, m)), 1)
    v = rng.uniform(0.0, 15.0, m)
    if m > 3:
        v[rng.integers(0, m)] = math.nan  # a missing speed is left out
    for now, window in [(2.5, 1.0), (1.2, 0.5), (0.3, 1.0), (2.5, 4.0)]:
        ref = _trend_numpy(t, v, now, window)
        got = speed_trend(t, v, now, window)
        assert (got is None) == (ref is None)
        if ref is not None:
            assert got == pytest.approx(ref, rel=1e-9, abs=1e-12)
        keep = (t >= now - window - 1e-6) & (t <= now + 1e-6) & np.isfinite(v)
        top = kernels.window_max_k(t, v, now, window)
        assert math.isnan(top) if not keep.any() else top == float(np.max(v[keep]))


def test_shift_stages_repeats_the_last_stage() -> None:
    vec = np.arange(15, dtype=np.float64)  # 5 stages of 3
    for steps in (0, 1, 2, 4, 7, -1):
        out = vec.reshape(5, 3).copy()
        k = min(max(steps, 0), 4)
        if k:
            out[: 5 - k] = out[k:]
            out[5 - k :] = out[4]
        np.testing.assert_array_equal(kernels.shift_stages_k(vec, 5, steps), out.reshape(-1))


@pytest.mark.parametrize("stop", [False, True])
@pytest.mark.parametrize("a0", [-4.0, -0.5, 0.0, 1.2, math.nan])
def test_combination_with_constant_acceleration(stop: bool, a0: float) -> None:
    rng = np.random.default_rng(3)
    n, dt, w = 30, 0.1, 0.4
    s = -40.0 + np.cumsum(rng.uniform(0.0, 1.2, n))
    lat, v, a = rng.uniform(-0.2, 0.2, n), rng.uniform(0.0, 12.0, n), rng.uniform(-3, 1, n)
    s0, l0, v0, psi = -41.0, 0.1, 10.0, 0.02
    cs, cl, cv = constant_acceleration(s0, l0, v0, a0, psi, n, dt)
    aa = 0.0 if math.isnan(a0) else a0
    ca = np.where((cv > 0.0) | (aa >= 0.0), aa, 0.0)
    ref = [(1 - w) * s + w * cs, (1 - w) * lat + w * cl, (1 - w) * v + w * cv, (1 - w) * a + w * ca]
    if stop:
        past = ref[0] > np.max(s)
        ref[0] = np.where(past, np.max(s), ref[0])
        ref[2] = np.where(past, np.minimum(ref[2], v), ref[2])
        ref[3] = np.where(past, a, ref[3])
    got = kernels.combine_k(s, lat, v, a, s0, l0, v0, a0, psi, w, dt, stop)
    for g, r in zip(got, ref, strict=True):
        np.testing.assert_allclose(g, r, rtol=0, atol=1e-12)
