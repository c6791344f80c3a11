"""Trajectory ADE by kind of vehicle on a development replay, for modelling decisions.

    .venv/bin/python tools/dev_breakdown.py --bag DEV_BAG --models MODELDIR [--minutes 20]
        [--config '{"reference_speed": "limit"}']

Runs the offline node chain (``evaluation.trajectory.run_chain``, as ``evaluate`` does) over the
first ``--minutes`` of the bag and prints, for every vehicle, moving / standing, each signal
state and the yellow-light episodes by outcome and by the most likely published mode, the
model's ADE beside constant velocity, constant acceleration and IDM on the same predictions.
``--config`` overrides ``PredictorConfig`` fields (an ablation). Use it on a development
replay, never on the test seed. The issue-11 reference-speed figures in the README came from it
(seed 4, first 20 minutes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bag", type=Path, required=True, help="development replay (not the test seed)")
    ap.add_argument("--models", type=Path, required=True, help="directory written by `yieldpred train`")
    ap.add_argument("--minutes", type=float, default=20.0, help="replay only this much data time")
    ap.add_argument("--config", default="{}", help="JSON object of PredictorConfig fields to override")
    args = ap.parse_args(argv)

    from yieldpred_ros.core.errors import YieldpredError
    from yieldpred_ros.core.trajectory.predictor import PredictorConfig
    from yieldpred_ros.core.types import Intention
    from yieldpred_ros.data.bagio import open_replay
    from yieldpred_ros.evaluation.trajectory import episode_windows, run_chain, score_predictions
    from yieldpred_ros.workflow import (
        load_episodes,
        load_intention,
        load_stopping,
        load_trajectory,
        load_trajectory_baselines,
    )

    try:
        over = json.loads(args.config)
        if not isinstance(over, dict):
            raise ValueError("not a JSON object")
        cfg = dataclasses.replace(PredictorConfig(), **over)
    except (ValueError, TypeError) as exc:
        print(f"dev_breakdown: --config: {exc}", file=sys.stderr)
        return 1
    try:
        replay = open_replay(args.bag)
        (ds,), _ = load_episodes([args.bag], False)
        model, weights = load_intention(args.models), load_trajectory(args.models)
        idm = load_trajectory_baselines(args.models).idm
    except YieldpredError as exc:
        print(f"dev_breakdown: {exc}", file=sys.stderr)
        return 1

    def frames() -> Iterator[Any]:
        first = None
        for frame, spat in replay.frames():
            first = frame.stamp_s if first is None else first
            if frame.stamp_s - first > args.minutes * 60.0:
                return
            yield frame, spat

    stopping = load_stopping(args.models)
    run = run_chain(
        replay.map, frames(), model, weights, cfg, progress=True, desc="node chain", stopping=stopping
    )
    sc = score_predictions(
        run.predictions, run.states, run.by_stamp, run.truth, replay.map, idm, episode_windows(ds.episodes)
    )
    signal = np.asarray(sc.signal)
    moving = sc.speed >= 0.3
    p, s = int(Intention.PASS), int(Intention.STOP)
    # a window runs 3 s past the bar: by then the state may be on the next intersection's approach
    here = np.array(
        [run.states[k].intersection_id == i for k, i in zip(sc.keys, sc.episode_intersection, strict=True)],
        dtype=bool,
    ).reshape(len(sc.keys))
    rows = [
        ("every vehicle", np.ones(len(sc.keys), bool)),
        ("moving", moving),
        ("standing", ~moving),
        *((f"on {name}", signal == name) for name in ("green", "yellow", "red")),
        ("went through", sc.episode_label == p),
        ("went through, PASS most likely", (sc.episode_label == p) & (sc.mode == p)),
        ("went through, STOP most likely", (sc.episode_label == p) & (sc.mode == s)),
        ("went through, at its intersection", (sc.episode_label == p) & here),
        ("went through, at the next one", (sc.episode_label == p) & ~here),
        ("stopped", sc.episode_label == s),
        ("stopped, STOP most likely", (sc.episode_label == s) & (sc.mode == s)),
        ("stopped, PASS most likely", (sc.episode_label == s) & (sc.mode == p)),
    ]
    print(f"{'ADE [m]':34s} {'n':>7s} {'model':>6s} {'minADE':>6s} {'CV':>6s} {'CA':>6s} {'IDM':>6s}")
    for name, m in rows:
        if not m.any():
            print(f"{name:34s} {0:7d}")
            continue
        b = {k: float(v[m].mean()) for k, v in sc.base_ade.items()}
        print(
            f"{name:34s} {int(m.sum()):7d} {sc.ade[m].mean():6.3f} {sc.min_ade[m].mean():6.3f} "
            f"{b['constant_velocity']:6.3f} {b['constant_acceleration']:6.3f} {b['idm']:6.3f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
