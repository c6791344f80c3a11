"""PredictorPool: the same predictions as one TrajectoryPredictor, from real worker processes."""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from yieldpred_ros.core.trajectory.pool import PredictorPool
from yieldpred_ros.core.trajectory.predictor import PredictorConfig, TrajectoryPredictor
from yieldpred_ros.core.trajectory.synthetic import simulate_scene
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import ApproachState

MODELS = Path(__file__).resolve().parents[2] / "config" / "models"


def _frames(swap_at_s: float) -> tuple[object, list[list[ApproachState]]]:
    """A synthetic scene's states by frame; from ``swap_at_s`` lanes 1 and 2 swap names, so every
    vehicle changes lane (its lane goes to another worker, and its memory must follow)."""
    sc = simulate_scene(3, duration_s=40.0)
    by = defaultdict(list)
    for tr in sc.tracks:
        for st in tr.states():
            swapped = st.stamp_s >= swap_at_s and st.lane in (1, 2)
            by[round(st.stamp_s * 10)].append(dataclasses.replace(st, lane=3 - st.lane) if swapped else st)
    return sc, [by[k] for k in sorted(by)]


def _key(p):  # type: ignore[no-untyped-def]
    return (p.vehicle_id, int(p.mode))


def _same(a, b) -> None:  # type: ignore[no-untyped-def]
    assert sorted(map(_key, a)) == sorted(map(_key, b))
    for p, q in zip(sorted(a, key=_key), sorted(b, key=_key), strict=True):
        assert p.status == q.status and p.fallback == q.fallback
        assert p.driver_lambda == q.driver_lambda and p.probability == q.probability
        for f in ("x_m", "y_m", "speed_mps", "accel_mps2", "heading_rad"):
            np.testing.assert_allclose(getattr(p, f), getattr(q, f), rtol=0, atol=1e-9)


@pytest.mark.parametrize(("workers", "deferred"), [(2, False), (3, False), (2, True)])
def test_pool_predicts_as_one_predictor(workers: int, deferred: bool) -> None:
    """Also with the lambda updates after publishing (the live node's way): the pool's workers
    run theirs after replying, this process's in finish_cycle; the predictions stay those of
    one predictor that updates inside predict, and the counts arrive one cycle later."""
    weights = TrajectoryWeights.load(MODELS / "trajectory.json")
    sc, frames = _frames(swap_at_s=20.0)
    cfg = PredictorConfig(cycle_budget_s=1e3, lambda_budget_s=1e3)  # no wall-time budget: both do every solve
    one = TrajectoryPredictor(weights, sc.map, cfg)
    live = dataclasses.replace(cfg, lambda_after_publish=deferred)
    pool = PredictorPool(weights, sc.map, live, workers=workers)
    try:
        n_cycles = n_traj = 0
        prev_updates = 0
        for k, states in enumerate(frames):
            one.observe(states)
            pool.observe(states)
            if k % 5:
                continue
            now = states[0].stamp_s
            a = one.predict(states, {}, now)
            b = pool.predict(states, {}, now)
            one.expire(now)
            pool.expire(now)
            pool.finish_cycle()
            _same(a, b)
            assert pool.last_stats.n_solves == one.last_stats.n_solves
            want = prev_updates if deferred else one.last_stats.n_lambda_updates
            assert pool.last_stats.n_lambda_updates == want
            prev_updates = one.last_stats.n_lambda_updates
            n_cycles += 1
            n_traj += len(a)
        assert n_cycles > 50 and n_traj > 500
        assert pool.restarts == 0 and pool.last_problem is None
        # both lanes were in use, on different workers, and the lane swap moved every vehicle
        assert len(set(pool._lane_worker.values())) == 2
    finally:
        pool.close()


def test_dead_worker_gives_flagged_fallbacks_then_recovers() -> None:
    weights = TrajectoryWeights.load(MODELS / "trajectory.json")
    sc, frames = _frames(swap_at_s=1e9)
    pool = PredictorPool(weights, sc.map, PredictorConfig(cycle_budget_s=1e3, lambda_budget_s=1e3), workers=2)
    try:
        for states in frames[:30]:
            pool.observe(states)
        states = frames[30]
        assert not any(p.fallback for p in pool.predict(states, {}, states[0].stamp_s))
        pool._remotes[0].proc.kill()
        pool._remotes[0].proc.wait()
        out = pool.predict(frames[35], {}, frames[35][0].stamp_s)
        # the dead worker's vehicles are flagged (or, found dead before the cycle, moved here)
        assert pool.restarts == 1 and pool.last_problem is not None
        assert all("pool worker 1" in p.status for p in out if p.fallback)
        assert len({p.vehicle_id for p in out}) == len(frames[35])
        assert pool.wait_ready(60.0), "the restarted worker never came up"
        for k in range(36, 200):
            pool.observe(frames[k])
            if k % 5 == 0:
                out = pool.predict(frames[k], {}, frames[k][0].stamp_s)
        assert not any(p.fallback for p in out)
        assert len(set(pool._lane_worker.values())) == 2
        # a cycle's own budget reaches every worker: none left, every vehicle flagged
        k = 200
        out = pool.predict(frames[k], {}, frames[k][0].stamp_s, budget_s=0.0)
        assert out and all(p.fallback and "budget" in p.status for p in out)
    finally:
        pool.close()
