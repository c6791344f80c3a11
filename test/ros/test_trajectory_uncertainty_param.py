"""The trajectory node's uncertainty_file and red_light_file: default beside the weights and
optional, explicit and required; a broken file is refused with one sentence naming it."""

from __future__ import annotations

from pathlib import Path

import pytest

from yieldpred_ros.core.errors import ModelFileError
from yieldpred_ros.ros.trajectory_node import load_uncertainty


def test_missing_default_means_no_covariances_and_says_so(tmp_path: Path) -> None:
    model, why = load_uncertainty("", tmp_path / "trajectory.json")
    assert model is None and "trajectory_uncertainty.json" in why and "NaN" in why


def test_explicit_file_must_exist_and_be_valid(tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match="does not exist \\(parameter uncertainty_file\\)"):
        load_uncertainty(str(tmp_path / "nope.json"), tmp_path / "trajectory.json")
    bad = tmp_path / "trajectory_uncertainty.json"
    bad.write_text('{"format": "yieldpred-trajectory-uncertainty", "version": 1, "bins": []}')
    with pytest.raises(ModelFileError) as exc:
        load_uncertainty("", tmp_path / "trajectory.json")
    assert str(bad) in str(exc.value) and "\n" not in str(exc.value)


class _Gauges:
    def __init__(self) -> None:
        self.values: dict[str, str] = {}

    def gauge(self, name: str, value: object) -> None:
        self.values[name] = str(value)


def test_red_light_file_defaults_to_the_weights_own_directory(tmp_path: Path) -> None:
    """`run --models DIR` names only the weights: the red-light model (whose stopping term also
    sets the published modes' probabilities) must come from DIR too, not the shipped set."""
    from yieldpred_ros.core.red_light import RedLightParams
    from yieldpred_ros.ros.trajectory_node import load_red_light

    diag = _Gauges()
    assert load_red_light("", tmp_path / "trajectory.json", diag) == RedLightParams()  # the prior
    assert "prior" in diag.values["red-light model"]
    mine = RedLightParams(brake_intercept=-3.0)
    mine.save(tmp_path / "red_light.json")
    assert load_red_light("", tmp_path / "trajectory.json", diag) == mine
    assert diag.values["red-light model"] == str(tmp_path / "red_light.json")
    with pytest.raises(ModelFileError, match="parameter red_light_file"):
        load_red_light(str(tmp_path / "nope.json"), tmp_path / "trajectory.json", diag)
