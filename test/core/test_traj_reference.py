"""A driver's own reference speed (core.trajectory.reference): the rule, its causality, and the
weights file that records which target the cost was learned with."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from yieldpred_ros.core.errors import ModelFileError
from yieldpred_ros.core.trajectory.irl import IrlConfig, demo_reference
from yieldpred_ros.core.trajectory.reference import LIMIT, ReferenceSpeedConfig, reference_speed, speed_trend
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights

CFG = ReferenceSpeedConfig()
T = np.round(np.arange(0.0, 6.01, 0.1), 6)


def test_traj_reference_is_the_highest_recent_speed_of_a_steady_driver() -> None:
    v = np.where(T < 1.5, 12.0, 11.0)  # slowed by 1 m/s at 1.5 s, steady since
    assert reference_speed(T, v, 5.0, 17.25, CFG) == pytest.approx(12.0)
    # the window is 4 s: at 6 s the 12 m/s stretch has left it
    assert reference_speed(T, v, 6.0, 17.25, CFG) == pytest.approx(11.0)


def test_traj_reference_is_the_limit_while_getting_up_to_speed_or_without_history() -> None:
    v = 2.0 + 1.5 * T  # a queue discharging at 1.5 m/s^2
    assert speed_trend(T, v, 6.0, 1.0) == pytest.approx(1.5)
    assert math.isnan(reference_speed(T, v, 6.0, 17.25, CFG))
    assert math.isnan(reference_speed(T[:2], v[:2], 0.1, 17.25, CFG))  # two points only
    assert math.isnan(reference_speed(T, np.full_like(T, 12.0), 6.0, 17.25, LIMIT))


def test_traj_reference_ignores_rows_after_now_and_is_capped() -> None:
    v = np.where(T <= 3.0, 10.0, 14.0)  # speeds up after 3 s
    assert reference_speed(T, v, 3.0, 17.25, CFG) == pytest.approx(10.0)
    assert reference_speed(T, np.full_like(T, 20.0), 6.0, 17.25, CFG) == pytest.approx(17.25)


def test_traj_demo_reference_sees_the_track_up_to_its_start_only() -> None:
    v = np.where(T <= 3.0, 10.0, 14.0)
    r = int(np.flatnonzero(np.isclose(T, 3.0))[0])
    assert demo_reference(T, v, r, 15.0, IrlConfig()) == pytest.approx(10.0)


def test_traj_reference_config_checks_its_values() -> None:
    with pytest.raises(ValueError, match="kind"):
        ReferenceSpeedConfig(kind="fastest")
    with pytest.raises(ValueError, match="window_s"):
        ReferenceSpeedConfig(window_s=0.0)
    with pytest.raises(ValueError, match="unknown keys"):
        ReferenceSpeedConfig.from_dict({"kind": "observed", "windw_s": 3.0})
    assert ReferenceSpeedConfig.from_dict(None) == LIMIT
    assert ReferenceSpeedConfig.from_dict(CFG.to_dict()) == CFG


def test_traj_weights_file_records_the_reference(tmp_path) -> None:
    w = TrajectoryWeights.default()
    assert w.reference == LIMIT  # a file without one learned against the limit
    learned = TrajectoryWeights(
        w.theta_pass, w.theta_stop, w.normalisers_pass, w.normalisers_stop,
        config={"irl": {"reference": CFG.to_dict()}},
    )  # fmt: skip
    path = tmp_path / "trajectory.json"
    learned.save(path)
    assert TrajectoryWeights.load(path).reference == CFG
    data = json.loads(path.read_text())
    data["config"]["irl"]["reference"]["kind"] = "fastest"
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match=r"config\.irl\.reference"):
        TrajectoryWeights.load(path)
