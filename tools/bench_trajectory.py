#!/usr/bin/env python3
"""Benchmark of the trajectory stage (not a test): solver speed, training time, predictor cycle, ADE.

Figures printed (and written as JSON with --out):
  * solve: median/p95 ms of the fast path (condensed Gauss-Newton SQP: numba kernels around
    DAQP), cold and warm started, vs IPOPT on the uncondensed multiple-shooting problems, and
    the largest relative objective difference;
  * train: IRL on ``--train-trajectories`` synthetic yellow trajectories (half pass, half stop);
  * cycle: one predictor cycle for ``--vehicles`` vehicles x 2 modes (a yellow on many
    approaches), lambda updated for every vehicle;
  * pool: the same cycle, median of 10, one predictor vs a ``PredictorPool`` of 2 processes;
  * eval: rolling V-B ADE vs constant velocity on a test scene of a different seed;
  * uncertainty: what the per-point covariances add to that cycle at ``--vehicles`` (computing
    them for every point, building the PredictedTrajectoryArray with them, and the ellipse
    markers, both as the CDR bytes the node publishes), against the cycle and the
    message/marker building without them.

The README's Results section has the figures of the last ``make bench``. History on this kind of
machine (warm median / vs IPOPT / 200-vehicle cycle): multiple-shooting sqpmethod + qrqp 0.83 ms
/ 7.0x / 1.49 s; condensed in numpy with an active-set guess 0.86 ms / 6.5x / 0.92 s; DAQP for
every QP 0.63 ms / 8.6x / 0.52 s; numba kernels 0.41 ms / 12.7x / 0.38 s (git log has each).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from yieldpred_ros.core.geometry import Approach, IntersectionMap
from yieldpred_ros.core.tracks import YellowEpisode
from yieldpred_ros.core.trajectory.irl import IrlConfig
from yieldpred_ros.core.trajectory.optimizer import (
    OptimizerConfig,
    ProblemInput,
    SolverSettings,
    TrajectoryOptimizer,
)
from yieldpred_ros.core.trajectory.predictor import PredictorConfig, TrajectoryPredictor
from yieldpred_ros.core.trajectory.synthetic import simulate_scene
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import Intention, IntentionEstimate, IntentionSource


def naive_intention(states):  # type: ignore[no-untyped-def]
    out = []
    for s in states:
        if s.phase.is_yellow:
            p = 1.0 if s.speed_mps * s.yellow_remaining_s >= s.distance_to_stop_bar_m else 0.0
            out.append(IntentionEstimate(s.vehicle_id, s.stamp_s, p, 1.0 - p, IntentionSource.RULE))
    return out


def random_cases(weights: TrajectoryWeights, k: int, seed: int) -> list[ProblemInput]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(k):
        stop = i % 2 == 0
        lead: np.ndarray | None = None
        if i % 3:
            lead = rng.uniform(5, 30) - 10 + np.arange(1, 31) * 0.1 * rng.uniform(0, 15)
        out.append(
            ProblemInput(
                x0=-rng.uniform(5, 80),
                y0=rng.uniform(-1, 1),
                v0=rng.uniform(0, 16),
                a0=rng.uniform(-3, 2),
                psi0=rng.uniform(-0.05, 0.05),
                v_lim=15.6,
                weights=weights.effective(Intention.STOP if stop else Intention.PASS, rng.uniform(0.2, 0.8)),
                lead_rear=lead,
                x_queue=-2.0 - rng.uniform(0, 20) * stop,
                i_launch=30 if stop else 0,
                cap=stop,
            )
        )
    return out


def ms(v: list[float]) -> float:
    return float(np.median(v) * 1e3)


def bench_solve(weights: TrajectoryWeights, k: int) -> dict[str, Any]:
    fast = TrajectoryOptimizer()
    ref = TrajectoryOptimizer(OptimizerConfig(solver=SolverSettings(method="ipopt")))
    cold, warm, ipo, rel, fails = [], [], [], [], 0
    for inp in random_cases(weights, k, 1):
        a = fast.solve(inp)
        # the next 0.5 s cycle: the vehicle moved on as predicted, warm start shifted by 5 steps
        nxt = dataclasses.replace(
            inp, x0=float(a.x[4]), v0=float(a.v[4]), a0=float(a.a[4]), psi0=float(a.psi[4]), y0=float(a.y[4])
        )
        w = fast.solve(nxt, a.warm.shifted(5, fast.n))
        b = ref.solve(inp)
        cold.append(a.solve_time_s)
        warm.append(w.solve_time_s)
        ipo.append(b.solve_time_s)
        fails += (not a.success) + (not w.success)
        if a.success and b.success:
            rel.append(abs(a.objective - b.objective) / max(abs(b.objective), 1e-9))
    return {
        "n_problems": k,
        "fast_cold_median_ms": ms(cold),
        "fast_warm_median_ms": ms(warm),
        "fast_warm_p95_ms": float(np.percentile(warm, 95) * 1e3),
        "ipopt_median_ms": ms(ipo),
        "speedup_warm_vs_ipopt": ms(ipo) / ms(warm),
        "max_rel_objective_diff": float(np.max(rel)),
        "n_failed_fast": fails,
    }


def bench_train(n_traj: int, seeds: list[int]) -> tuple[TrajectoryWeights, dict[str, Any]]:
    scs = [simulate_scene(s, duration_s=900.0) for s in seeds]
    per: dict[Intention, list[tuple[int, YellowEpisode]]] = {Intention.PASS: [], Intention.STOP: []}
    for k, sc in enumerate(scs):
        for e in sc.episodes:
            per[e.label].append((k, e))
    n_pass = min(n_traj // 2, len(per[Intention.PASS]))
    chosen = per[Intention.PASS][:n_pass] + per[Intention.STOP][: n_traj - n_pass]
    # one scene per episode: train each scene's episodes with its own lookup, merged demos
    from yieldpred_ros.core.trajectory.irl import Demonstration, build_demonstrations, learn_mode

    cfg = IrlConfig()
    t0 = time.perf_counter()
    demos: dict[Intention, list[Demonstration]] = {Intention.PASS: [], Intention.STOP: []}
    for k, sc in enumerate(scs):
        d = build_demonstrations([e for kk, e in chosen if kk == k], sc.track_of, cfg)
        for m, lst in demos.items():
            lst.extend(d[m])
    opt = TrajectoryOptimizer(cfg.optimizer)
    rp = learn_mode(demos[Intention.PASS][: cfg.max_demos_per_mode], Intention.PASS, cfg, opt)
    rs = learn_mode(demos[Intention.STOP][: cfg.max_demos_per_mode], Intention.STOP, cfg, opt)
    dt = time.perf_counter() - t0
    w = TrajectoryWeights(
        tuple(map(float, rp.theta)),
        tuple(map(float, rs.theta)),
        tuple(map(float, rp.normalisers)),
        tuple(map(float, rs.normalisers)),
        config={"trained": True, "synthetic_seeds": seeds},
        curve={"pass": rp.curve, "stop": rs.curve},
    )
    return w, {
        "n_trajectories": len(chosen),
        "n_pass_trajectories": n_pass,
        "n_demos_pass": len(demos[Intention.PASS]),
        "n_demos_stop": len(demos[Intention.STOP]),
        "train_s": dt,
        "iterations_pass": len(rp.curve),
        "iterations_stop": len(rs.curve),
        "final_gap_pass": rp.curve[-1]["gap"],
        "final_gap_stop": rs.curve[-1]["gap"],
    }


def bench_cycle(weights: TrajectoryWeights, n_vehicles: int, keep: list[Any] | None = None) -> dict[str, Any]:
    """n_vehicles on yellow, spread over 8 approaches x 3 lanes, leaders in every lane."""
    sc = simulate_scene(9, duration_s=120.0)
    base = simulate_scene(9, duration_s=120.0).map.approaches[0]
    aps, states = [], []
    ep = sc.episodes[0]
    t = ep.yellow_start_s + 0.5
    rows = [(tr, tr.index_at(t)) for tr in sc.tracks]
    template = [tr.state(r) for tr, r in rows if r is not None]
    k = 0
    for iid in range(1, 100):
        ap = Approach(iid, 1, 1, base.stop_bar, base.speed_limit_mps, lane_count=2)
        aps.append(ap)
        for st in template:
            if k >= n_vehicles:
                break
            states.append(
                dataclasses.replace(
                    st,
                    intersection_id=iid,
                    vehicle_id=iid * 1000 + st.vehicle_id,
                    leader_id=(iid * 1000 + st.leader_id) if st.leader_id >= 0 else -1,
                )
            )
            k += 1
        if k >= n_vehicles:
            break
    mp = IntersectionMap(tuple(aps))
    pred = TrajectoryPredictor(weights, mp, PredictorConfig(cycle_budget_s=10.0, lambda_budget_s=10.0))
    prev = [dataclasses.replace(s, stamp_s=s.stamp_s - 1.0 + 0.1 * j) for j in range(10) for s in states]
    pred.observe(prev)
    out = {}
    for name, tt in (("cold", t), ("warm", t + 0.5)):
        ss = [dataclasses.replace(s, stamp_s=tt) for s in states]
        pred.observe(ss)
        trajs = pred.predict(ss, {}, tt)
        stats = pred.last_stats
        out.update(
            {
                f"{name}_cycle_ms": stats.cycle_ms,
                f"{name}_n_solves": stats.n_solves,
                f"{name}_n_lambda_updates": stats.n_lambda_updates,
                f"{name}_solve_ms_median": stats.solve_ms_median,
                f"{name}_n_fallbacks": stats.n_fallbacks,
                f"{name}_n_closed_form": stats.n_closed_form,
                f"{name}_n_trajectories": len(trajs),
            }
        )
    out["n_vehicles"] = len(states)
    if keep is not None:
        keep[:] = [pred, ss, trajs]
    return out


def bench_uncertainty(weights: TrajectoryWeights, n_vehicles: int, reps: int = 20) -> dict[str, Any]:
    """Extra cost of the position covariances per trajectory cycle (issue 15: <= 10 %)."""
    from yieldpred_ros import conversions
    from yieldpred_ros.core.trajectory.uncertainty import FitConfig, ResidualSet, fit_uncertainty

    kept: list[Any] = []
    cycle = bench_cycle(weights, n_vehicles, kept)
    _pred, states, trajs = kept
    rng = np.random.default_rng(0)
    h = 0.1 * np.arange(1, 31)
    m = 400  # the cost does not depend on the fitted values: a pooled fit on synthetic residuals
    model = fit_uncertainty(
        ResidualSet(
            np.arange(m), np.zeros(m, dtype=np.int64), np.zeros(m, dtype=np.int64),
            np.full(m, 3), np.ones(m), rng.normal(size=(m, 30)) * (0.2 + 0.5 * h),
            rng.normal(size=(m, 30)) * 0.2, h,
        ),
        FitConfig(min_predictions=10_000),
    )  # fmt: skip
    by_id = {s.vehicle_id: s for s in states}

    def median_ms(fn: Any) -> float:
        times = []
        for _ in range(reps):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return float(np.median(times) * 1e3)

    # what the trajectory node does each cycle: the array and the markers built as CDR bytes
    # (the covariance fields are NaN without a model); the markers in the steady state, the
    # same vehicles drawn the cycle before
    with_cov = model.apply(trajs, by_id)
    compute = median_ms(lambda: model.apply(trajs, by_id))
    msg_plain = median_ms(lambda: conversions.trajectories_to_cdr(1.0, trajs))
    msg_cov = median_ms(lambda: conversions.trajectories_to_cdr(1.0, with_cov))
    _, shown_plain = conversions.trajectory_markers_update_cdr(0.5, trajs, set())
    _, shown_cov = conversions.trajectory_markers_update_cdr(0.5, with_cov, set())
    mk_plain = median_ms(lambda: conversions.trajectory_markers_update_cdr(1.0, trajs, shown_plain))
    mk_cov = median_ms(lambda: conversions.trajectory_markers_update_cdr(1.0, with_cov, shown_cov))
    base = cycle["warm_cycle_ms"] + msg_plain + mk_plain
    extra = compute + (msg_cov - msg_plain) + (mk_cov - mk_plain)
    return {
        "n_vehicles": cycle["n_vehicles"],
        "n_trajectories": len(trajs),
        "cycle_ms": cycle["warm_cycle_ms"],
        "covariances_ms": compute,
        "trajectory_msg_ms_without": msg_plain,
        "trajectory_msg_ms_with": msg_cov,
        "markers_ms_without": mk_plain,
        "markers_ms_with": mk_cov,
        "extra_ms": extra,
        "extra_share_of_cycle_and_publishing": extra / base,
    }


def _alternate_cycles(
    preds: dict[str, Any], states: list[Any], cycles: int, before: Any = None
) -> dict[str, list[float]]:
    """Wall time of ``cycles`` 0.5 s cycles of each predictor (5 observations, then one predict
    without intentions), after 2 warm-up cycles, taking turns cycle by cycle so machine load
    hits all alike; ``before(name)`` runs before each turn."""
    times: dict[str, list[float]] = {k: [] for k in preds}
    t = states[0].stamp_s
    for c in range(cycles + 2):
        for name, pred in preds.items():
            if before is not None:
                before(name)
            for j in range(5):
                pred.observe([dataclasses.replace(s, stamp_s=t + 0.5 * c + 0.1 * j) for s in states])
            now = t + 0.5 * c + 0.4
            ss = [dataclasses.replace(s, stamp_s=now) for s in states]
            t0 = time.perf_counter()
            pred.predict(ss, {}, now)
            if c >= 2:
                times[name].append(time.perf_counter() - t0)
            pred.expire(now)
    return times


def _bench_scene(weights: TrajectoryWeights, n_vehicles: int) -> tuple[list[Any], Any, PredictorConfig]:
    """The states and map of ``bench_cycle``'s scene, and a predictor config without budgets."""
    kept: list[Any] = []
    bench_cycle(weights, n_vehicles, kept)
    return kept[1], kept[0].map, PredictorConfig(cycle_budget_s=10.0, lambda_budget_s=10.0)


def bench_pool(
    weights: TrajectoryWeights, n_vehicles: int, workers: int = 2, cycles: int = 10
) -> dict[str, Any]:
    """Median 0.5 s cycle of one predictor vs a ``PredictorPool`` of ``workers`` processes on the
    scene of ``bench_cycle`` (every vehicle, every due lambda: no budgets), after 2 warm-up
    cycles, the two measured alternately so machine load hits both alike."""
    from yieldpred_ros.core.trajectory.pool import PredictorPool

    states, mp, cfg = _bench_scene(weights, n_vehicles)
    pool = PredictorPool(weights, mp, cfg, workers=workers)
    try:
        preds = {"single": TrajectoryPredictor(weights, mp, cfg), "pool": pool}
        times = _alternate_cycles(preds, states, cycles)
    finally:
        pool.close()
    single_ms, pool_ms = (float(np.median(times[k])) * 1e3 for k in ("single", "pool"))
    return {
        "n_vehicles": len(states),
        "workers": workers,
        "single_cycle_ms_median": single_ms,
        "pool_cycle_ms_median": pool_ms,
        "speedup": single_ms / pool_ms,
    }


def bench_compiled(weights: TrajectoryWeights, n_vehicles: int, cycles: int = 10) -> dict[str, Any]:
    """Median 0.5 s cycle of one predictor with the compiled solve (``solve_condensed_k``) vs the
    Python Gauss-Newton loop (``condensed.COMPILED_GN`` off), same scene as ``bench_cycle``, no
    budgets, alternately cycle by cycle (the ratio is the median of the pairs')."""
    from yieldpred_ros.core.trajectory import condensed

    states, mp, cfg = _bench_scene(weights, n_vehicles)
    preds = {k: TrajectoryPredictor(weights, mp, cfg) for k in ("compiled", "python")}

    def switch(name: str) -> None:
        condensed.COMPILED_GN[0] = name == "compiled"

    try:
        times = _alternate_cycles(preds, states, cycles, switch)
    finally:
        condensed.COMPILED_GN[0] = True
    ms_c, ms_p = (float(np.median(times[k])) * 1e3 for k in ("compiled", "python"))
    ratios = [p / c for p, c in zip(times["python"], times["compiled"], strict=True)]
    return {
        "n_vehicles": len(states),
        "compiled_cycle_ms_median": ms_c,
        "python_loop_cycle_ms_median": ms_p,
        "speedup_median_of_pairs": float(np.median(ratios)),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--problems", type=int, default=200, help="random problems for the solver benchmark")
    ap.add_argument("--train-trajectories", type=int, default=60, help="yellow trajectories for IRL")
    ap.add_argument("--vehicles", type=int, default=200, help="vehicles in the predictor cycle benchmark")
    ap.add_argument(
        "--skip",
        nargs="*",
        default=[],
        choices=["solve", "train", "cycle", "compiled", "pool", "uncertainty"],
    )
    ap.add_argument("--out", type=Path, default=None, help="directory for bench_trajectory.json + weights")
    args = ap.parse_args()
    res: dict[str, object] = {}
    weights = TrajectoryWeights.default()
    if "train" not in args.skip:
        weights, res["train"] = bench_train(args.train_trajectories, [101, 102, 103])
        print("train", json.dumps(res["train"]), flush=True)
    # every cycle before the IPOPT reference of the solve case: IPOPT's linear solver leaves
    # threads that spin after it returns, and the next ~0.2 s of any work ran up to 2 x slower
    # (cold cycle 183-193 ms after it, 96 ms before it, the same code and weights)
    if "cycle" not in args.skip:
        res["cycle"] = bench_cycle(weights, args.vehicles)
        print("cycle", json.dumps(res["cycle"]), flush=True)
    if "compiled" not in args.skip:
        res["compiled"] = bench_compiled(weights, args.vehicles)
        print("compiled", json.dumps(res["compiled"]), flush=True)
    if "pool" not in args.skip:
        res["pool"] = bench_pool(weights, args.vehicles)
        print("pool", json.dumps(res["pool"]), flush=True)
    if "uncertainty" not in args.skip:
        res["uncertainty"] = bench_uncertainty(weights, args.vehicles)
        print("uncertainty", json.dumps(res["uncertainty"]), flush=True)
    # last: after IPOPT (see above) one run's uncertainty case timed its one cycle at 173 ms (89 ms
    # in the cycle case, 88 ms with the solve case skipped), so its share of 4.3 % flattered
    if "solve" not in args.skip:
        res["solve"] = bench_solve(weights, args.problems)
        print("solve", json.dumps(res["solve"]), flush=True)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench_trajectory.json").write_text(json.dumps(res, indent=1))
        weights.save(args.out / "trajectory.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
