"""Intention evaluation: JSON section, hand-checkable metrics, estimates path, PNG plots."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
from intention_fixtures import held_out_episodes, trained_model

from yieldpred_ros.core.intention import NaivePredictor
from yieldpred_ros.evaluation.intention import (
    PointTable,
    evaluate_intention,
    evaluate_intention_from_estimates,
    metrics_from_table,
)


def test_section_has_the_contract_keys_and_is_json(tmp_path: Path) -> None:
    eps = held_out_episodes()[:80]
    out = evaluate_intention(trained_model(), NaivePredictor(), eps, tmp_path)
    sec = out["intention"]
    for key in ("accuracy", "naive_accuracy", "n_points", "n_trajectories", "brier", "naive_brier"):
        assert key in sec
    assert sec["n_trajectories"] == 80
    assert sec["n_points"] == sum(len(e.yellow_rows()) for e in eps)
    assert sec["accuracy"] > sec["naive_accuracy"]
    assert sum(b["n"] for b in sec["accuracy_by_elapsed_yellow"]) == sec["n_points"]
    assert [b["t_s"] for b in sec["accuracy_by_elapsed_yellow"]][:3] == [0.0, 0.5, 1.0]
    json.dumps(out, allow_nan=False)
    pngs = [Path(p) for p in sec["plots"]]
    assert len(pngs) >= 3 and (tmp_path / "intention_accuracy_vs_elapsed_yellow.png") in pngs
    for p in pngs:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_metrics_on_a_hand_made_table() -> None:
    tab = PointTable(
        episode=np.array([0, 0, 1, 1]),
        elapsed_s=np.array([0.0, 0.6, 0.0, 0.6]),
        label_stop=np.array([True, True, False, False]),
        p_stop=np.array([0.2, 0.9, 0.1, np.nan]),
        learned=np.array([True, True, True, False]),
        p_stop_naive=np.array([1.0, 1.0, 1.0, 0.0]),
    )
    m = metrics_from_table(tab, 2)
    assert m["accuracy"] == 2 / 3 and m["n_unanswered"] == 1
    assert m["naive_accuracy"] == 3 / 4
    assert np.isclose(m["brier"], (0.8**2 + 0.1**2 + 0.1**2) / 3)
    assert m["confusion"]["stop_predicted_pass"] == 1
    assert m["trajectory"]["final_accuracy"] == 1.0
    assert m["trajectory"]["mean_flips"] == 0.5
    assert m["accuracy_by_elapsed_yellow"][1] == {"t_s": 0.5, "accuracy": 1.0, "naive_accuracy": 1.0, "n": 2}


def test_recorded_estimates_give_the_same_numbers() -> None:
    eps = held_out_episodes()[:40]
    model, naive = trained_model(), NaivePredictor()
    ests, nests = [], []
    for ep in eps:
        states = [ep.track.state(int(r)) for r in ep.yellow_rows()]
        ests += model.predict(states)
        nests += naive.predict(states)
    a = evaluate_intention(model, naive, eps, None)["intention"]
    b = evaluate_intention_from_estimates(ests, eps, nests)["intention"]
    assert a["accuracy"] == b["accuracy"] and a["naive_accuracy"] == b["naive_accuracy"]
    assert a["brier"] == b["brier"] and a["n_points"] == b["n_points"]


def test_missing_estimates_count_as_unanswered() -> None:
    eps = held_out_episodes()[:5]
    b = evaluate_intention_from_estimates([], eps)["intention"]
    assert b["n_unanswered"] == b["n_points"] > 0
