#!/usr/bin/env python3
"""Fingerprint of the trajectory predictor's outputs, for refactors that must not change them.

Runs one predictor (shipped weights, no budgets) over moving traffic of a simulated scene
(``bench_trajectory.simulate_scene``: a yellow-light corridor stretch, observed every 0.1 s,
predicted every 0.5 s) and prints the number of trajectories, a SHA-256 of every output array
(bit for bit) and the predict time. Equal hashes before and after a change: the change is
bit-identical. With ``--save FILE.npy`` the points, speeds, accelerations and lambdas are kept
too, and ``--compare OTHER.npy`` prints the largest difference against an earlier run: for
changes meant to move the solutions only within the solver's tolerance.

    .venv/bin/python tools/predictor_fingerprint.py [--seconds 90] [--save a.npy] [--compare b.npy]
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
sys.path.insert(0, str(ROOT))

from bench_trajectory import simulate_scene  # noqa: E402

from yieldpred_ros.core.trajectory.predictor import PredictorConfig, TrajectoryPredictor  # noqa: E402
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=90.0, help="data time replayed from 10 s into the scene")
    ap.add_argument("--weights", type=Path, default=ROOT / "config" / "models" / "trajectory.json")
    ap.add_argument("--save", type=Path, default=None, help="keep the outputs (.npy) for --compare")
    ap.add_argument("--compare", type=Path, default=None, help="an earlier --save to diff against")
    args = ap.parse_args(argv)

    weights = TrajectoryWeights.load(args.weights)
    scene = simulate_scene(9, duration_s=120.0)
    no_budgets = PredictorConfig(cycle_budget_s=100.0, lambda_budget_s=100.0)
    pred = TrajectoryPredictor(weights, scene.map, no_budgets)
    digest = hashlib.sha256()
    rows: list[np.ndarray] = []
    spent = 0.0
    for k in range(round(args.seconds * 10)):
        t = round(10.0 + 0.1 * k, 6)
        states = [tr.state(r) for tr in scene.tracks if (r := tr.index_at(t)) is not None]
        pred.observe(states)
        if k % 5 != 4:
            continue
        t0 = time.perf_counter()
        out = pred.predict(states, {}, t)
        spent += time.perf_counter() - t0
        for p in out:
            digest.update(np.array([p.vehicle_id, int(p.mode)], dtype=np.int64).tobytes())
            digest.update(np.array([p.probability, p.driver_lambda], dtype=np.float64).tobytes())
            arrays = (p.x_m, p.y_m, p.distance_to_stop_bar_m, p.speed_mps, p.accel_mps2, p.heading_rad, p.t_s)
            for arr in arrays:
                digest.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
            digest.update(p.status.encode() + bytes([p.fallback]))
            rows.append(np.concatenate([p.x_m, p.y_m, p.speed_mps, p.accel_mps2, [p.driver_lambda]]))
    table = np.array(rows)
    print(f"{len(rows)} trajectories, sha256 {digest.hexdigest()[:16]}, predict {spent * 1e3:.0f} ms in all")
    if args.save is not None:
        np.save(args.save, table)
    if args.compare is not None:
        other = np.load(args.compare)
        if other.shape != table.shape:
            print(f"not comparable: {other.shape[0]} trajectories there, {table.shape[0]} here")
            return 1
        diff = np.abs(other - table)
        lam = int(np.sum(diff[:, -1] > 0))
        print(f"largest difference {diff[:, :-1].max():.3g} (m, m/s, m/s2); lambda differs in {lam}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
