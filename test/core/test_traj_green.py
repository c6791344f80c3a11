"""theta_green: demonstrations that stay green, learned like the paper's modes, used on green."""

from __future__ import annotations

import json

import numpy as np
import pytest

from yieldpred_ros.core.errors import ModelFileError
from yieldpred_ros.core.trajectory.green import green_demonstrations
from yieldpred_ros.core.trajectory.irl import IrlConfig
from yieldpred_ros.core.trajectory.synthetic import simulate_scene
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import Intention, PhaseState


def test_green_windows_stay_green_upstream_and_some_follow_a_leader() -> None:
    sc = simulate_scene(5, duration_s=80.0)
    demos = green_demonstrations(sc.tracks, sc.track_of, IrlConfig(), max_demos=500, share=1.0)
    assert demos, "a green phase of 30 s must give windows"
    greens = {int(PhaseState.PROTECTED_MOVEMENT_ALLOWED), int(PhaseState.PERMISSIVE_MOVEMENT_ALLOWED)}
    for d in demos[:50]:
        tr = sc.track_of(d.vehicle_id, d.stamp_s)
        assert tr is not None
        r = tr.index_at(d.stamp_s)
        assert r is not None
        assert set(tr.i("phase")[r : r + 31].tolist()) <= greens
        assert tr.f("distance_to_stop_bar_m")[r] >= 0.0
        assert d.mode == Intention.PASS and d.problem.cap is False
    assert any(d.problem.lead_rear is not None for d in demos)
    thin = green_demonstrations(sc.tracks, sc.track_of, IrlConfig(), max_demos=7, share=1.0)
    assert len(thin) == 7


def test_weights_use_green_only_for_pass_on_green_and_round_trip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    base = TrajectoryWeights.default()
    w = TrajectoryWeights(
        base.theta_pass,
        base.theta_stop,
        base.normalisers_pass,
        base.normalisers_stop,
        theta_green=(2.0,) * 6,
        normalisers_green=base.normalisers_pass,
    )
    assert np.allclose(w.effective(Intention.PASS, green=True), 2.0 * w.effective(Intention.PASS))
    assert np.allclose(w.effective(Intention.STOP, green=True), w.effective(Intention.STOP))
    assert np.allclose(base.effective(Intention.PASS, green=True), base.effective(Intention.PASS))
    w.save(tmp_path / "w.json")
    back = TrajectoryWeights.load(tmp_path / "w.json")
    assert back.theta_green == (2.0,) * 6
    data = json.loads((tmp_path / "w.json").read_text())
    del data["normalisers_green"]
    (tmp_path / "half.json").write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match="come together"):
        TrajectoryWeights.load(tmp_path / "half.json")
