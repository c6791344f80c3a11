"""The trajectory node's horizon_s, cycle_budget_s and max_vehicles parameters act (they were
declared but ignored) or are refused with one sentence naming the parameter."""

from __future__ import annotations

import dataclasses

import pytest

from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.ros.node_specs import TRAJECTORY_SPECS
from yieldpred_ros.ros.trajectory_node import nearest_vehicles, predictor_config, worker_count

DEFAULTS = {s.name: s.default for s in TRAJECTORY_SPECS}


def test_horizon_and_budget_reach_the_predictor() -> None:
    cfg = predictor_config({**DEFAULTS, "horizon_s": 4.0, "cycle_budget_s": 0.3})
    assert cfg.optimizer.horizon_steps == 40 and cfg.cycle_budget_s == 0.3
    assert predictor_config(DEFAULTS).optimizer.horizon_steps == 30


def test_ca_blend_reaches_the_predictor_and_defaults_as_offline() -> None:
    """The node's default is the offline evaluation's (make demo compares the two)."""
    from yieldpred_ros.core.trajectory.predictor import PredictorConfig

    assert predictor_config(DEFAULTS).ca_blend == PredictorConfig().ca_blend
    assert predictor_config({**DEFAULTS, "ca_blend": 0.0}).ca_blend == 0.0
    assert predictor_config(DEFAULTS).ca_blend_stop == PredictorConfig().ca_blend_stop
    assert predictor_config({**DEFAULTS, "ca_blend_stop": 0.1}).ca_blend_stop == 0.1
    assert predictor_config(DEFAULTS).ca_blend_accel == PredictorConfig().ca_blend_accel
    assert predictor_config({**DEFAULTS, "ca_blend_accel": "reported"}).ca_blend_accel == "reported"
    with pytest.raises(ConfigError, match=r"parameter ca_blend_accel \('smooth'\) must be one of"):
        predictor_config({**DEFAULTS, "ca_blend_accel": "smooth"})
    for name, value in (
        ("reference_smoothing_s", 1.0),
        ("align_past_bar", True),
        ("align_below_mps", 50.0),
        ("past_bar_turns", True),
    ):
        assert getattr(predictor_config(DEFAULTS), name) == getattr(PredictorConfig(), name)
        assert getattr(predictor_config({**DEFAULTS, name: value}), name) == value


@pytest.mark.parametrize(
    ("change", "named"),
    [
        ({"horizon_s": 2.55}, "horizon_s"),
        ({"cycle_budget_s": 0.5}, "cycle_budget_s"),
        ({"period_s": 0.2}, "period_s"),
        ({"align_past_bar": True, "past_bar_heading": True}, "align_past_bar and past_bar_heading"),
    ],
)
def test_bad_values_are_refused(change: dict[str, object], named: str) -> None:
    with pytest.raises(ConfigError, match=named):
        predictor_config({**DEFAULTS, **change})


@dataclasses.dataclass
class _S:
    vehicle_id: int
    distance_to_stop_bar_m: float


def test_max_vehicles_keeps_the_nearest_in_order() -> None:
    states = [_S(1, 80.0), _S(2, -3.0), _S(3, float("nan")), _S(4, 10.0), _S(5, 50.0)]
    kept, left = nearest_vehicles(states, 3)
    assert [s.vehicle_id for s in kept] == [2, 4, 5] and left == 2
    assert nearest_vehicles(states, 10) == (states, 0)


def test_worker_count() -> None:
    assert worker_count(3) == 3
    assert 1 <= worker_count(0) <= 8
