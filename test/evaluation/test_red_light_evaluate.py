"""`evaluate --red-light-only` end to end on the bundled sample bag with the shipped models:
the issue-15 report keys, counts, the precision-recall figure beside the report, and a broken
red-light file refused with one sentence before any work."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from yieldpred_ros.cli import main
from yieldpred_ros.core.errors import ModelFileError
from yieldpred_ros.workflow import evaluate_models

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "bags" / "sample"
MODELS = REPO / "config" / "models"


@pytest.mark.slow
def test_red_light_only_report_has_the_issue_keys_and_the_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = tmp_path / "report.json"
    args = ["evaluate", "--bag", str(SAMPLE), "--models", str(MODELS), "--report", str(report),
            "--red-light-only", "--quiet"]  # fmt: skip
    assert main(args) == 0
    assert "Red-light running" in capsys.readouterr().out
    rl = json.loads(report.read_text())["red_light_running"]
    for key in ("n_events", "recall", "precision", "min_lead_s", "false_alarms_per_approach_hour"):
        assert key in rl
    assert rl["min_lead_s"] == 1.0
    for rule, key in (("naive", "comfort_decel_mps2"), ("time_to_bar", "margin_s")):
        base = rl["baselines"][rule]
        assert {"recall", "precision", "pr_curve", "at_model_recall"} <= set(base)
        # the rule's own curve passes through its fitted constant
        k = base["pr_curve"][key].index(base[key])
        assert base["pr_curve"]["recall"][k] == pytest.approx(base["recall"], nan_ok=True)
        assert set(rl["at_rule_recall"]) == {"naive", "time_to_bar"}
    assert rl["n_encounters"] >= rl["n_assessed_encounters"] > 0
    assert rl["counts"]["n_alarms"] == rl["counts"]["n_true_positive"] + rl["counts"]["n_false_alarms"]
    assert rl["approach_hours"] == pytest.approx(rl["approaches"] * rl["observed_hours"])
    assert len(rl["pr_curve"]["threshold"]) == len(rl["pr_curve"]["recall"])
    assert Path(rl["plot"]).parent == tmp_path and Path(rl["plot"]).stat().st_size > 1000


def test_a_broken_red_light_file_is_refused_before_any_work(tmp_path: Path) -> None:
    models = tmp_path / "models"
    shutil.copytree(MODELS, models)
    (models / "manifest.json").unlink()
    (models / "red_light.json").write_text('{"format": "yieldpred-red-light", "version": 1, "params": {}}')
    with pytest.raises(ModelFileError) as exc:
        evaluate_models(SAMPLE, models, tmp_path / "r.json", None, red_light_only=True, progress=False)
    assert "red_light.json" in str(exc.value) and "\n" not in str(exc.value)
    assert not (tmp_path / "r.json").exists()


@pytest.mark.slow
def test_the_threshold_tool_counts_what_evaluate_scores(tmp_path: Path) -> None:
    """tools/red_light_threshold.py (how the default threshold was chosen) gives, threshold by
    threshold, the recall and precision of `evaluate --red-light-only`'s curve on the same bag,
    and the naive rule's figures; its choice is the highest F1 of its own table, and its events by
    who warned them add up."""
    import subprocess
    import sys

    report, table = tmp_path / "report.json", tmp_path / "table.json"
    args = ["evaluate", "--bag", str(SAMPLE), "--models", str(MODELS), "--report", str(report),
            "--red-light-only", "--quiet"]  # fmt: skip
    assert main(args) == 0
    # a drivers.csv as the simulator writes it (here made up: even ids aggressive red runners)
    drivers = tmp_path / "drivers.csv"
    lines = [f"{v},{'aggressive' if v % 2 == 0 else 'normal'},{1 - v % 2}\n" for v in range(1, 20000)]
    drivers.write_text("Vehicle_ID,driver_class,red_runner\n" + "".join(lines))
    tool = [sys.executable, str(REPO / "tools" / "red_light_threshold.py"), "--models", str(MODELS),
            "--bag", str(SAMPLE), "--out", str(table), "--drivers", str(drivers)]  # fmt: skip
    done = subprocess.run(tool, capture_output=True, text=True, check=False, cwd=REPO)
    assert done.returncode == 0, done.stderr[-2000:]
    rl = json.loads(report.read_text())["red_light_running"]
    doc = json.loads(table.read_text())
    curve = rl["pr_curve"]
    assert [float(q) for q in doc["model"]] == curve["threshold"]
    for q, recall, precision in zip(curve["threshold"], curve["recall"], curve["precision"], strict=True):
        c = doc["model"][str(q)]
        assert c["n_events"] == rl["n_events"] > 0
        assert c["n_true_positive"] / c["n_events"] == pytest.approx(recall)
        if c["n_alarms"]:
            assert c["n_true_positive"] / c["n_alarms"] == pytest.approx(precision)
    naive = doc["rules"]["naive"]
    assert naive["n_true_positive"] / naive["n_events"] == pytest.approx(rl["baselines"]["naive"]["recall"])

    def f1(c: dict[str, int]) -> float:
        tp, al, ev = c["n_true_positive"], c["n_alarms"], c["n_events"]
        return 2 * tp / (al + ev) if al + ev else 0.0

    best = max(f1(c) for c in doc["model"].values())
    assert f1(doc["model"][str(doc["highest_f1_threshold"])]) == pytest.approx(best)
    # every event is counted once by who warned it in time; the model's and the rule's in-time
    # counts at the tool's threshold are its own table's
    out = doc["event_outcomes"]
    q = out.pop("threshold")
    assert sum(out.values()) == rl["n_events"]
    assert out["both"] + out["model only"] == doc["model"][str(q)]["n_true_positive"]
    assert out["both"] + out["rule only"] == naive["n_true_positive"]
    # the hidden groups partition the encounters, and each warner's in-time count is its own
    groups = doc["hidden_groups"]
    assert set(groups) <= {"aggressive, red runner", "normal", "unknown"}
    assert sum(g["events"] for g in groups.values()) == rl["n_events"]
    assert sum(g["encounters"] for g in groups.values()) == rl["n_encounters"]
    assert sum(g["model in time"] for g in groups.values()) == doc["model"][str(q)]["n_true_positive"]
    assert sum(g["rule in time"] for g in groups.values()) == naive["n_true_positive"]
    model_alarms = doc["model"][str(q)]["n_alarms"] - doc["model"][str(q)]["n_true_positive"]
    assert sum(g["model false alarms"] for g in groups.values()) <= model_alarms
