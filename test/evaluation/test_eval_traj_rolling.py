"""Rolling V-B evaluation on one synthetic yellow: metric block shape, plots."""

from __future__ import annotations

import math
from collections.abc import Sequence

from yieldpred_ros.core.trajectory.synthetic import simulate_scene
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import ApproachState, IntentionEstimate, IntentionSource
from yieldpred_ros.evaluation.trajectory import EvalConfig, evaluate_trajectories


def naive(states: Sequence[ApproachState]) -> list[IntentionEstimate]:
    out = []
    for s in states:
        if s.phase.is_yellow:
            p = 1.0 if s.speed_mps * s.yellow_remaining_s >= s.distance_to_stop_bar_m else 0.0
            out.append(IntentionEstimate(s.vehicle_id, s.stamp_s, p, 1.0 - p, IntentionSource.RULE))
    return out


def test_eval_traj_metrics_and_plots(tmp_path) -> None:
    sc = simulate_scene(4, duration_s=75.0)
    y0 = sc.episodes[0].yellow_start_s
    eps = [e for e in sc.episodes if e.yellow_start_s == y0]
    res = evaluate_trajectories(
        eps,
        sc.tracks,
        TrajectoryWeights.default(),
        sc.map,
        naive,
        EvalConfig(follow_s=6.0),
        plot_dir=tmp_path,
    )["trajectory"]
    for key in ("ade_m", "cv_ade_m", "fde_m", "cv_fde_m", "oracle_mode_ade_m", "fixed_lambda_ade_m"):
        assert math.isfinite(res[key]) and res[key] >= 0.0, key
    assert res["n_predictions"] > 0 and 0 < res["n_vehicles"] <= len(eps)
    assert set(res["by_mode"]) == {"pass", "stop"} == set(res["by_label"])
    n_by_label = sum(b["n_predictions"] for b in res["by_label"].values())
    assert n_by_label == res["n_predictions"] == sum(b["n_predictions"] for b in res["by_mode"].values())
    assert res["all_vehicles"]["n_predictions"] >= res["n_predictions"]
    assert res["fde_m"] >= res["ade_m"] * 0.5
    assert all((tmp_path / p).exists() for p in res["plots"]) and res["plots"]


def test_eval_traj_case_plot_uses_only_the_episodes_own_intersection() -> None:
    """A corridor vehicle meets yellows at two intersections: figure 5 of one must not draw
    the rolling predictions made for the other (they did, in an earlier make paper)."""
    import dataclasses

    import numpy as np

    from yieldpred_ros.core.types import Intention
    from yieldpred_ros.evaluation.trajectory import _Rec, case_records

    sc = simulate_scene(4, duration_s=75.0)
    e = sc.episodes[0]
    iid = e.track.intersection_id
    z = np.zeros(3)

    def rec(intersection: int, dt: float) -> _Rec:
        return _Rec(e.vehicle_id, intersection, e.yellow_start_s + dt, Intention.PASS, e.label,
                    0.0, 0.0, 0.0, 0.0, True, z, z, z)  # fmt: skip

    own, other = rec(iid, 0.5), rec(iid + 1, 2.0)
    assert case_records(e, [own, other]) == [own]
    assert case_records(e, [dataclasses.replace(own, episode=False)]) == []
