"""Trajectory ADE by kind of vehicle on a development replay, for modelling decisions.

    .venv/bin/python tools/dev_breakdown.py --bag DEV_BAG [DEV_BAG ...] --models MODELDIR [--minutes 20]
        [--config '{"reference_speed": "limit"}']

Runs the offline node chain (``evaluation.trajectory.run_chain``, as ``evaluate`` does) over the
first ``--minutes`` of the bag and prints, for every vehicle, moving / standing, each signal
state and the yellow-light episodes by outcome and by the most likely published mode, the
model's ADE beside constant velocity, constant acceleration and IDM on the same predictions ("turning":
the recorded future's heading changes by more than 0.3 rad within the 3 s).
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
    ap.add_argument(
        "--bag", type=Path, nargs="+", required=True,
        help="development replay(s), not the test seed; several are pooled (e.g. real_check's bags)",
    )  # fmt: skip
    ap.add_argument("--models", type=Path, required=True, help="directory written by `yieldpred train`")
    ap.add_argument("--minutes", type=float, default=20.0, help="replay only this much data time")
    ap.add_argument("--config", default="{}", help="JSON object of PredictorConfig fields to override")
    ap.add_argument(
        "--truth", type=Path, nargs="+", default=None,
        help="each bag's clean replay (a simulation with tracker noise), in --bag's order: scored against it",
    )  # fmt: skip
    args = ap.parse_args(argv)

    from yieldpred_ros.core.errors import YieldpredError
    from yieldpred_ros.core.trajectory.predictor import PredictorConfig

    try:
        over = json.loads(args.config)
        if not isinstance(over, dict):
            raise ValueError("not a JSON object")
        cfg = dataclasses.replace(PredictorConfig(), **over)
    except (ValueError, TypeError) as exc:
        print(f"dev_breakdown: --config: {exc}", file=sys.stderr)
        return 1
    truths = args.truth or [None] * len(args.bag)
    if len(truths) != len(args.bag):
        print("dev_breakdown: --truth needs one clean bag per --bag", file=sys.stderr)
        return 1
    parts = []
    for bag, truth in zip(args.bag, truths, strict=True):
        try:
            parts.append(_score_bag(bag, args.models, args.minutes, cfg, truth))
        except YieldpredError as exc:
            print(f"dev_breakdown: {exc}", file=sys.stderr)
            return 1
    ade = np.concatenate([p.ade for p in parts])
    min_ade = np.concatenate([p.min_ade for p in parts])
    base = {k: np.concatenate([p.base[k] for p in parts]) for k in parts[0].base}
    print(f"{'ADE [m]':34s} {'n':>7s} {'model':>6s} {'minADE':>6s} {'CV':>6s} {'CA':>6s} {'IDM':>6s}")
    for i, (name, _) in enumerate(parts[0].rows):
        m = np.concatenate([p.rows[i][1] for p in parts])
        if not m.any():
            print(f"{name:34s} {0:7d}")
            continue
        b = {k: float(v[m].mean()) for k, v in base.items()}
        print(
            f"{name:34s} {int(m.sum()):7d} {ade[m].mean():6.3f} {min_ade[m].mean():6.3f} "
            f"{b['constant_velocity']:6.3f} {b['constant_acceleration']:6.3f} {b['idm']:6.3f}"
        )
    return 0


@dataclasses.dataclass
class _Scored:
    """One bag's scored predictions: ADE of the most likely and of the best mode, the baselines'
    ADE, and the table's rows as masks over them."""

    ade: np.ndarray
    min_ade: np.ndarray
    base: dict[str, np.ndarray]
    rows: list[tuple[str, np.ndarray]]


def _score_bag(bag: Path, models: Path, minutes: float, cfg: Any, truth: Path | None = None) -> _Scored:
    """The node chain over the first ``minutes`` of one bag, scored (against ``truth``'s
    positions and episodes when given, as ``evaluate --truth``)."""
    from yieldpred_ros.data.bagio import open_replay
    from yieldpred_ros.evaluation.trajectory import (
        episode_windows,
        ground_truth_of,
        run_chain,
        score_predictions,
    )
    from yieldpred_ros.workflow import (
        load_episodes,
        load_intention,
        load_stopping,
        load_trajectory,
        load_trajectory_baselines,
    )

    replay = open_replay(bag)
    (ds,), _ = load_episodes([truth or bag], False)
    model, weights = load_intention(models), load_trajectory(models)
    idm = load_trajectory_baselines(models).idm

    def frames() -> Iterator[Any]:
        first = None
        for frame, spat in replay.frames():
            first = frame.stamp_s if first is None else first
            if frame.stamp_s - first > minutes * 60.0:
                return
            yield frame, spat

    run = run_chain(
        replay.map, frames(), model, weights, cfg, progress=True, desc=f"node chain {bag.name}",
        stopping=load_stopping(models),
    )  # fmt: skip
    if truth is not None:
        run.truth = ground_truth_of(open_replay(truth).frames())
    sc = score_predictions(
        run.predictions, run.states, run.by_stamp, run.truth, replay.map, idm, episode_windows(ds.episodes)
    )
    # a window runs 3 s past the bar: by then the state may be on the next intersection's approach
    here = np.array(
        [run.states[k].intersection_id == i for k, i in zip(sc.keys, sc.episode_intersection, strict=True)],
        dtype=bool,
    ).reshape(len(sc.keys))
    base = {k: np.asarray(v, dtype=np.float64) for k, v in sc.base_ade.items()}
    states = [run.states[k] for k in sc.keys]
    turn = np.array([_true_turn(run.truth.future(k[0], k[1] / 1e6, 30, 0.1)) for k in sc.keys])
    return _Scored(np.asarray(sc.ade), np.asarray(sc.min_ade), base, _row_masks(sc, here, states, turn))


def _true_turn(fut: Any) -> float:
    """|heading change| of the recorded future: its last 0.3 s against its first [rad]."""
    if fut is None:
        return 0.0
    x, y = fut[:, 1], fut[:, 2]
    h0 = np.arctan2(y[3] - y[0], x[3] - x[0])
    h1 = np.arctan2(y[-1] - y[-4], x[-1] - x[-4])
    return float(abs((h1 - h0 + np.pi) % (2 * np.pi) - np.pi))


def _row_masks(
    sc: Any, here: np.ndarray, states: list[Any], turn: np.ndarray
) -> list[tuple[str, np.ndarray]]:
    """The table's rows as (name, mask over ``sc``'s predictions)."""
    from yieldpred_ros.core.types import Intention

    n, signal, moving = len(sc.keys), np.asarray(sc.signal), np.asarray(sc.speed) >= 0.3
    label, mode = np.asarray(sc.episode_label), np.asarray(sc.mode)
    p, s = int(Intention.PASS), int(Intention.STOP)
    has_leader = np.array([st.has_leader for st in states], dtype=bool).reshape(n)
    leader_moving = has_leader & (np.array([st.leader_speed_mps for st in states]).reshape(n) >= 0.3)
    starting = np.array([st.accel_mps2 for st in states]).reshape(n) > 0.2
    past_bar = np.array([st.distance_to_stop_bar_m for st in states]).reshape(n) < 0.0
    standing, green = ~moving, signal == "green"
    return [
        ("every vehicle", np.ones(n, bool)),
        ("moving", moving),
        ("standing", ~moving),
        ("standing, green, no leader", standing & green & ~has_leader & ~past_bar),
        ("standing, green, leader moving", standing & green & leader_moving & ~past_bar),
        ("standing, green, leader standing", standing & green & has_leader & ~leader_moving & ~past_bar),
        ("standing, red or yellow", standing & np.isin(signal, ["red", "yellow"]) & ~past_bar),
        ("standing, past the bar", standing & past_bar),
        ("standing, accelerating (> 0.2 m/s2)", standing & starting),
        ("moving, past the bar", moving & past_bar),
        ("moving, past the bar, turning (> 0.3 rad)", moving & past_bar & (turn > 0.3)),
        *((f"on {name}", signal == name) for name in ("green", "yellow", "red")),
        ("signal unknown, moving", ~np.isin(signal, ["green", "yellow", "red"]) & moving),
        ("signal unknown, standing", ~np.isin(signal, ["green", "yellow", "red"]) & ~moving),
        ("went through", label == p),
        ("went through, PASS most likely", (label == p) & (mode == p)),
        ("went through, STOP most likely", (label == p) & (mode == s)),
        ("went through, at its intersection", (label == p) & here),
        ("went through, at the next one", (label == p) & ~here),
        ("stopped", label == s),
        ("stopped, STOP most likely", (label == s) & (mode == s)),
        ("stopped, PASS most likely", (label == s) & (mode == p)),
    ]


if __name__ == "__main__":
    sys.exit(main())
