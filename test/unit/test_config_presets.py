"""The shipped params files are valid for the nodes and say what they set."""

from __future__ import annotations

from pathlib import Path

import pytest

from yieldpred_ros.commands.evaluate import predictor_config_from_params
from yieldpred_ros.ros import node_specs
from yieldpred_ros.ros.params import check_params_file

CONFIG = Path(__file__).resolve().parents[2] / "config"


@pytest.mark.parametrize("path", sorted(CONFIG.glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_params_file_passes_the_nodes_checks(path: Path) -> None:
    check_params_file(str(path), node_specs.NODE_NAMES)
    predictor_config_from_params(path)  # values typed and in range as the trajectory node wants


def test_noisy_tracker_overlay_changes_only_the_combination_and_the_launch() -> None:
    base = predictor_config_from_params(CONFIG / "yieldpred.yaml")
    noisy = predictor_config_from_params(CONFIG / "noisy_tracker.yaml")
    assert (noisy.ca_blend_accel, noisy.ca_blend_stop) == ("speed_trend", 0.0)
    assert (base.ca_blend_accel, base.ca_blend_stop) == ("speed_trend_pass", 0.7)
    assert noisy.ca_blend == base.ca_blend and noisy.optimizer == base.optimizer
    assert base.launch_reference and base.launch_blend
    assert not noisy.launch_reference and not noisy.launch_blend


def test_shipped_params_warn_at_the_documented_red_light_threshold() -> None:
    """config/yieldpred.yaml, the node's declared default and the scored default are one value
    (chosen on development runs, core/red_light.py): a file that drifts would publish warnings at
    a threshold no figure in the README was measured at."""
    import yaml

    from yieldpred_ros.core.red_light import DEFAULT_WARNING_THRESHOLD

    doc = yaml.safe_load((CONFIG / "yieldpred.yaml").read_text())
    section = next(v for k, v in doc.items() if k.endswith("trajectory"))
    assert section["ros__parameters"]["red_light_threshold"] == DEFAULT_WARNING_THRESHOLD
    spec = next(s for s in node_specs.TRAJECTORY_SPECS if s.name == "red_light_threshold")
    assert spec.default == DEFAULT_WARNING_THRESHOLD
