"""Real CasADi solves of problem (2): fast path vs IPOPT, drivability, bad inputs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from yieldpred_ros.core.trajectory.optimizer import (
    OptimizerConfig,
    ProblemInput,
    SolverSettings,
    TrajectoryOptimizer,
    feasible_initial_accel,
    speed_ceiling,
)

W_PASS = np.array([0.05, 1.0, 1.0, 1000.0, 1e4, 0.0])
W_STOP = np.array([0.0, 1.0, 1.0, 1000.0, 1e4, 0.01])


@pytest.fixture(scope="module")
def fast() -> TrajectoryOptimizer:
    return TrajectoryOptimizer()


@pytest.fixture(scope="module")
def ipopt() -> TrajectoryOptimizer:
    return TrajectoryOptimizer(OptimizerConfig(solver=SolverSettings(method="ipopt")))


def _random_case(rng: np.random.Generator, k: int) -> ProblemInput:
    lead = None
    if k % 2:
        lead = rng.uniform(5, 30) - 10 + np.arange(1, 31) * 0.1 * rng.uniform(0, 15)
    stop = k % 3 == 0
    return ProblemInput(
        x0=-rng.uniform(5, 80),
        y0=rng.uniform(-1, 1),
        v0=rng.uniform(0, 16),
        a0=rng.uniform(-3, 2),
        psi0=rng.uniform(-0.05, 0.05),
        v_lim=15.6,
        weights=W_STOP if stop else W_PASS,
        lead_rear=lead,
        x_queue=-2.0,
        i_launch=30 if stop else 0,
        cap=stop,
    )


def _assert_drivable(sol, cfg: OptimizerConfig) -> None:
    assert np.all(sol.v >= -1e-6)
    assert np.all(sol.a >= cfg.a_min_mps2 - 1e-6) and np.all(sol.a <= cfg.a_max_mps2 + 1e-6)
    assert np.all(np.abs(sol.psi) <= cfg.psi_max_rad + 1e-6)
    assert np.all(np.abs(np.diff(sol.a)) <= cfg.jerk_max_mps3 * cfg.dt_s + 1e-6)


def test_traj_fast_path_matches_ipopt(fast: TrajectoryOptimizer, ipopt: TrajectoryOptimizer) -> None:
    rng = np.random.default_rng(7)
    for k in range(12):
        inp = _random_case(rng, k)
        a, b = fast.solve(inp), ipopt.solve(inp)
        assert a.success and b.success, (k, a.status, b.status)
        gap = abs(a.objective - b.objective)
        assert gap <= 1e-4 * max(abs(b.objective), 1e-6), (k, a.objective, b.objective)
        _assert_drivable(a, fast.config)


def test_traj_warm_start_reaches_same_optimum(fast: TrajectoryOptimizer) -> None:
    rng = np.random.default_rng(3)
    inp = _random_case(rng, 1)
    cold = fast.solve(inp)
    inp2 = dataclasses.replace(inp, x0=inp.x0 + 0.05)
    warm = fast.solve(inp2, cold.warm)
    ref = fast.solve(inp2)
    assert warm.success
    assert abs(warm.objective - ref.objective) <= 1e-6 * max(abs(ref.objective), 1.0)


def test_traj_stop_mode_respects_queue(fast: TrajectoryOptimizer) -> None:
    inp = ProblemInput(
        x0=-20.0,
        y0=0.0,
        v0=10.0,
        a0=0.0,
        psi0=0.0,
        v_lim=15.6,
        weights=W_STOP,
        x_queue=-2.0,
        i_launch=30,
        cap=True,
    )
    sol = fast.solve(inp)
    assert sol.success
    assert sol.x.max() <= -2.0 + 1e-3
    assert sol.v[-1] < 0.5 * 10.0


def test_traj_stop_infeasible_overshoots_minimally(fast: TrajectoryOptimizer) -> None:
    # 15 m/s, 5 m before the queue: cannot stop (needs > 16 m at -7 m/s^2) -> soft cap, drivable
    inp = ProblemInput(
        x0=-7.0,
        y0=0.0,
        v0=15.0,
        a0=0.0,
        psi0=0.0,
        v_lim=15.6,
        weights=W_STOP,
        x_queue=-2.0,
        i_launch=30,
        cap=True,
    )
    sol = fast.solve(inp)
    assert sol.success
    _assert_drivable(sol, fast.config)
    assert sol.a.min() < -5.0  # brakes hard
    assert sol.x.max() > -2.0  # and overshoots (the cap is soft)


def test_traj_noisy_deceleration_at_standstill_is_projected(fast: TrajectoryOptimizer) -> None:
    cfg = fast.config
    assert feasible_initial_accel(0.2, -5.0, cfg) > -5.0
    inp = ProblemInput(
        x0=-3.0,
        y0=0.0,
        v0=0.2,
        a0=-5.0,
        psi0=0.0,
        v_lim=15.6,
        weights=W_STOP,
        x_queue=-2.0,
        i_launch=30,
        cap=True,
    )
    sol = fast.solve(inp)
    assert sol.success
    _assert_drivable(sol, cfg)


def test_traj_overlapping_leader_is_finite_and_brakes(fast: TrajectoryOptimizer) -> None:
    base = ProblemInput(x0=-30.0, y0=0.0, v0=10.0, a0=0.0, psi0=0.0, v_lim=15.6, weights=W_PASS)
    free = fast.solve(base)
    lead = np.full(30, -31.0)  # leader's rear 1 m behind our front bumper: overlap
    sol = fast.solve(dataclasses.replace(base, lead_rear=lead))
    # the bounded f3 keeps the cost finite; Gauss-Newton may stop at max_iter here (the predictor
    # then publishes a flagged fallback), but every SQP iterate is drivable
    assert np.isfinite(sol.objective)
    _assert_drivable(sol, fast.config)
    assert sol.x[-1] < free.x[-1]


def test_traj_nan_input_fails_without_exception(fast: TrajectoryOptimizer) -> None:
    inp = ProblemInput(x0=float("nan"), y0=0.0, v0=10.0, a0=0.0, psi0=0.0, v_lim=15.6, weights=W_PASS)
    sol = fast.solve(inp)
    assert not sol.success


def test_traj_bad_solver_name_raises() -> None:
    from yieldpred_ros.core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"SolverSettings\.method"):
        TrajectoryOptimizer(OptimizerConfig(solver=SolverSettings(method="snopt")))


def test_traj_condensed_matches_multiple_shooting_sqp(fast: TrajectoryOptimizer) -> None:
    # the condensed fast path and sqpmethod on the uncondensed NLPs: same optimum, and the
    # warm starts are interchangeable (same multiplier layout)
    ms = TrajectoryOptimizer(OptimizerConfig(solver=SolverSettings(method="sqpmethod")))
    assert fast.config.solver.method == "condensed"
    rng = np.random.default_rng(11)
    for k in range(6):
        inp = _random_case(rng, k)
        a, b = fast.solve(inp), ms.solve(inp)
        assert a.success and b.success, (k, a.status, b.status)
        assert abs(a.objective - b.objective) <= 1e-4 * max(abs(b.objective), 1e-6), k
        c = fast.solve(dataclasses.replace(inp, x0=inp.x0 + 0.1), b.warm)
        assert c.success, c.status


def test_traj_numpy_features_match_casadi() -> None:
    from yieldpred_ros.core.trajectory.features import FeatureConfig, FeatureEvaluator

    ev = FeatureEvaluator(30, FeatureConfig())
    rng = np.random.default_rng(5)
    for k in range(5):
        x = -30.0 + np.cumsum(rng.uniform(0, 1.5, 30))
        v, a, psi = rng.uniform(0, 15, 30), rng.uniform(-4, 2, 30), rng.uniform(-0.1, 0.1, 30)
        lead = None if k == 0 else x + rng.uniform(-1.0, 20.0, 30)
        mask = (np.arange(30) < 5 * k).astype(float)
        got = ev(x, v, a, psi, lead, 15.6, -2.0, mask)
        lead_v = np.full(30, 1e4) if lead is None else lead
        ref = np.asarray(ev.function(x, v, a, psi, lead_v, float(lead is not None), 15.6, -2.0, mask)).ravel()
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("method", ["condensed", "ipopt"])
def test_traj_stop_mode_far_from_queue_stays_below_speed_ceiling(method: str) -> None:
    # 106 m out at 11.9 m/s with a 13.4 m/s limit: the stop cost (no speed-limit feature) pulls
    # the vehicle towards its queue slot; without the ceiling it peaked near 1.3x the limit
    w = np.array([0.0, 0.05, 1.0, 1000.0, 1e4, 1.0])
    cfg = OptimizerConfig(solver=SolverSettings(method=method))
    free = TrajectoryOptimizer(dataclasses.replace(cfg, speed_ceiling_factor=float("inf")))
    bounded = TrajectoryOptimizer(cfg)
    inp = ProblemInput(
        x0=-106.0, y0=0.0, v0=11.9, a0=0.5, psi0=0.0, v_lim=13.4, weights=w,
        x_queue=-2.0, i_launch=30, cap=True,
    )  # fmt: skip
    a, b = free.solve(inp), bounded.solve(inp)
    assert a.success and b.success, (a.status, b.status)
    assert a.v.max() > 1.15 * 13.4  # the case the bound is for
    assert b.v.max() <= 1.15 * 13.4 + 1e-6
    _assert_drivable(b, cfg)


def test_traj_speed_ceiling_never_below_what_the_vehicle_reaches() -> None:
    # already faster than 1.15x the limit and accelerating hard: the bound is what it reaches
    # anyway (the problem stays feasible), and the solution is drivable
    cfg = OptimizerConfig()
    inp = ProblemInput(
        x0=-60.0, y0=0.0, v0=17.0, a0=3.0, psi0=0.0, v_lim=13.4, weights=W_PASS,
    )  # fmt: skip
    assert speed_ceiling(17.0, 3.0, 13.4, cfg) > 17.0 + 3.0 * cfg.dt_s
    sol = TrajectoryOptimizer(cfg).solve(inp)
    assert sol.success, sol.status
    _assert_drivable(sol, cfg)
    assert sol.v.max() <= speed_ceiling(17.0, 3.0, 13.4, cfg) + 1e-6


def test_traj_compiled_daqp_call_matches_daqp_python() -> None:
    """DAQP's C API called from numba (structs filled by hand) answers as daqp.solve, cold and warm.

    Bit for bit: a wrong struct layout, or memory freed too early, shows as a difference.
    """
    import daqp

    from yieldpred_ros.core.trajectory.condensed import daqp_compiled_available, daqp_k, daqp_settings_k

    assert daqp_compiled_available()
    settings = daqp_settings_k()
    rng = np.random.default_rng(11)
    for k in range(40):
        n, m_rows = 12 + k % 20, 10 + k % 25
        B = rng.normal(size=(n, n))
        H = B @ B.T + n * np.eye(n)
        f = rng.normal(size=n) * 10.0
        A = rng.normal(size=(m_rows, n))
        bu = np.concatenate([np.full(n, 0.5), rng.uniform(0.0, 1.0, m_rows)])
        bl = np.concatenate([np.full(n, -0.5), np.full(m_rows, -1e30)])
        x_ref, _, flag_ref, info = daqp.solve(H, f, A, bu, bl)
        x, lam, flag, _ = daqp_k(H, f, A, bu, bl, np.zeros(n + m_rows), False, settings)
        assert flag == flag_ref == 1
        np.testing.assert_array_equal(x, x_ref)
        np.testing.assert_array_equal(lam, info["lam"])
        # warm: a perturbed problem from the first one's multipliers
        x_ref2, _, flag_ref2, info2 = daqp.solve(H, f + 0.3, A, bu, bl, dual_start=info["lam"])
        x2, lam2, flag2, _ = daqp_k(H, f + 0.3, A, bu, bl, info["lam"].copy(), True, settings)
        assert flag2 == flag_ref2
        np.testing.assert_array_equal(x2, x_ref2)
        np.testing.assert_array_equal(lam2, info2["lam"])
        # the same call again gives the same bits (it did not while numba freed the sense
        # array before DAQP read it: 2 % of repeats differed)
        for _ in range(3):
            again = daqp_k(H, f + 0.3, A, bu, bl, info["lam"].copy(), True, settings)[0]
            np.testing.assert_array_equal(again, x2)


def test_traj_compiled_gauss_newton_matches_python_loop() -> None:
    """The compiled solve (solve_condensed_k, gauss_newton_k) takes the Python loop's steps exactly."""
    from yieldpred_ros.core.trajectory import condensed

    opt = TrajectoryOptimizer()
    rng = np.random.default_rng(5)
    cases = [_random_case(rng, k) for k in range(24)]
    out: dict[bool, list] = {}
    try:
        for compiled in (False, True):
            condensed.COMPILED_GN[0] = compiled
            sols = []
            for inp in cases:
                cold = opt.solve(inp)
                nxt = dataclasses.replace(inp, x0=inp.x0 + 0.4, v0=inp.v0 * 0.97)
                warm = opt.solve(nxt, cold.warm.shifted(1, 30))
                sols.append((cold, warm))
            out[compiled] = sols
    finally:
        condensed.COMPILED_GN[0] = True
    for (c0, w0), (c1, w1) in zip(out[False], out[True], strict=True):
        for a, b in ((c0, c1), (w0, w1)):
            assert a.success == b.success and a.status == b.status and a.iterations == b.iterations
            for f in ("x", "y", "v", "a", "psi"):
                np.testing.assert_allclose(getattr(b, f), getattr(a, f), rtol=0, atol=1e-12)


def test_traj_stop_cap_rows_only_where_the_cap_is_reachable(fast: TrajectoryOptimizer) -> None:
    """A STOP solve gets a cap row and a slack only for points that the fastest feasible motion
    can bring to the cap: none far from the slot, some near it; the optimum is the one the
    uncondensed NLP (every cap row present) finds, and the cap holds."""
    from yieldpred_ros.core.trajectory.condensed import lon_setup
    from yieldpred_ros.core.trajectory.optimizer import NO_CAP_M

    ms = TrajectoryOptimizer(OptimizerConfig(solver=SolverSettings(method="sqpmethod")))
    cfg = fast.config
    n = cfg.horizon_steps
    kept = {}
    for x0, v0, a0 in [
        (-120.0, 12.0, 0.0),
        (-60.0, 14.0, 1.0),
        (-30.0, 12.0, -1.0),
        (-12.0, 8.0, -2.0),
        (-4.0, 3.0, -1.5),
    ]:
        inp = ProblemInput(x0, 0.0, v0, a0, 0.0, 15.6, W_STOP, None, -2.0, n, True)
        cap = np.full(n, NO_CAP_M)
        cap[:] = inp.x_queue
        lim = np.array(
            [
                cfg.jerk_regulariser,
                cfg.cap_penalty,
                cfg.a_min_mps2,
                cfg.a_max_mps2,
                cfg.jerk_max_mps3,
                NO_CAP_M,
            ]
        )
        a_f = feasible_initial_accel(v0, a0, cfg)
        out = lon_setup(
            x0, v0, a_f, 15.6, W_STOP, 0.0, np.zeros(n), np.ones(n), cap, -2.0, cfg.dt_s,
            speed_ceiling(v0, a_f, 15.6, cfg), fast._Ma, fast._Mv, fast._ShMv, fast._MvtMv, lim,
        )  # fmt: skip
        kept[x0] = len(out[-1])
        a, b = fast.solve(inp), ms.solve(inp)
        assert a.success and b.success, (x0, a.status, b.status)
        assert abs(a.objective - b.objective) <= 1e-4 * max(abs(b.objective), 1e-6), x0
        assert np.all(a.x <= inp.x_queue + 0.05), x0
    assert kept[-120.0] == 0  # 3 s at the ceiling end ~70 m short of the slot
    assert 0 < kept[-30.0] < n and kept[-4.0] > 0
