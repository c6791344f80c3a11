"""Trajectory evaluation over the offline node chain: whole-future scoring, baselines on the
same predictions, no wall-clock budget, bags without yellow, determinism."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "data"))  # the scene of the dataset tests
from test_dataset_scene import MAP, ONSET, A, B, objects_at

from yieldpred_ros.cli import main
from yieldpred_ros.core.trajectory.predictor import PredictorConfig
from yieldpred_ros.core.types import Intention, TrackedObject, TrackedObjectFrame
from yieldpred_ros.data.bagio import open_replay, write_replay
from yieldpred_ros.data.dataset import load_dataset
from yieldpred_ros.data.signal_timing import read_signals
from yieldpred_ros.evaluation.trajectory import (
    GroundTruth,
    episode_windows,
    run_chain,
    score_predictions,
    trajectory_report,
)
from yieldpred_ros.workflow import load_intention, load_trajectory, load_trajectory_baselines

REPO = Path(__file__).resolve().parents[2]
MODELS = REPO / "config" / "models"
T0 = 1000.0


def _bag(tmp_path: Path, with_yellow: bool) -> Path:
    signals = tmp_path / "signals.csv"
    rows = [(T0 - 20.0, "G"), (T0 + ONSET, "Y"), (T0 + ONSET + 3.5, "R"), (T0 + 40.05, "G")]
    if not with_yellow:  # green all through the scene; the later rows give the file its coverage
        rows = [(T0 - 20.0, "G"), (T0 + 60.0, "R"), (T0 + 90.0, "G")]
    signals.write_text(
        "Global_Time,Int_ID,Direction,Movement,State\n"
        + "".join(f"{round(t * 1000)},1,1,1,{s}\n" for t, s in rows)
    )
    timeline = read_signals(signals, MAP)
    frames = [TrackedObjectFrame(T0 + k / 10.0, tuple(objects_at(k / 10.0))) for k in range(411)]
    out = tmp_path / ("bag" if with_yellow else "bag_green")
    write_replay(out, MAP, frames, timeline, progress=False)
    return out


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _bag(tmp_path_factory.mktemp("chain"), with_yellow=True)


def _run(bag: Path, config: PredictorConfig | None = None):  # type: ignore[no-untyped-def]
    replay = open_replay(bag)
    return replay, run_chain(
        replay.map, replay.frames(), load_intention(MODELS), load_trajectory(MODELS), config
    )


def test_pass_vehicle_is_scored_through_the_intersection(bag: Path) -> None:
    replay, run = _run(bag)
    ds = load_dataset(bag, progress=False)
    windows = episode_windows(ds.episodes)
    idm = load_trajectory_baselines(MODELS).idm
    sc = score_predictions(run.predictions, run.states, run.by_stamp, run.truth, replay.map, idm, windows)
    labelled = list(zip(sc.keys, sc.episode_label, strict=True))
    a_keys = [k for k, lab in labelled if k[0] == A and lab == Intention.PASS]
    assert a_keys, "the passing vehicle has scored episode predictions"
    # some of them were made after it crossed the bar: scored on its own future beyond it
    assert any(run.states[k].distance_to_stop_bar_m < 0.0 for k in a_keys)
    b_keys = [k for k, lab in zip(sc.keys, sc.episode_label, strict=True) if k[0] == B]
    assert b_keys and all(lab == Intention.STOP for k, lab in zip(sc.keys, sc.episode_label, strict=True)
                          if k[0] == B and lab != Intention.UNKNOWN)  # fmt: skip
    rep = trajectory_report(sc)
    assert rep["by_label"]["pass"]["n_predictions"] > 0 and rep["by_label"]["stop"]["n_predictions"] > 0
    by_label = rep["by_label"]
    assert rep["n_predictions"] == by_label["pass"]["n_predictions"] + by_label["stop"]["n_predictions"]
    for name in ("constant_velocity", "constant_acceleration", "idm", "idm_true_mode"):
        assert math.isfinite(rep["baselines"][name]["ade_m"]), name
    av = rep["all_vehicles"]
    assert av["n_predictions"] >= rep["n_predictions"]
    assert av["by_motion"]["moving"]["n_predictions"] + av["by_motion"]["standing"]["n_predictions"] == av[
        "n_predictions"
    ]
    assert av["by_motion"]["standing"]["n_predictions"] > 0  # F and G stand all along
    assert rep["min_ade_m"] <= rep["ade_m"] + 1e-12
    assert 0.0 <= rep["miss_rate"] <= 1.0


def test_a_prediction_equal_to_the_truth_scores_zero(bag: Path) -> None:
    import dataclasses

    replay, run = _run(bag)
    exact = []
    for p in run.predictions:
        fut = run.truth.future(p.vehicle_id, p.stamp_s)
        if fut is not None:
            exact.append(dataclasses.replace(p, x_m=fut[:, 1].copy(), y_m=fut[:, 2].copy(), probability=1.0))
    idm = load_trajectory_baselines(MODELS).idm
    sc = score_predictions(exact, run.states, run.by_stamp, run.truth, replay.map, idm)
    assert len(sc.keys) > 100
    assert np.allclose(sc.ade, 0.0) and np.allclose(sc.fde, 0.0)
    assert sc.base_ade["constant_velocity"].mean() > 0.0


def test_offline_chain_has_no_wall_clock_budget(bag: Path) -> None:
    # a budget of zero would make every live prediction a fallback; offline it is ignored
    _, run = _run(bag, PredictorConfig(cycle_budget_s=0.0))
    assert run.predictions
    assert not any("budget" in p.status for p in run.predictions)
    _, again = _run(bag)
    assert len(again.predictions) == len(run.predictions)
    for p, q in zip(run.predictions, again.predictions, strict=True):
        assert (p.vehicle_id, p.stamp_s, p.mode) == (q.vehicle_id, q.stamp_s, q.mode)
        assert np.array_equal(p.x_m, q.x_m) and np.array_equal(p.y_m, q.y_m)


def test_ground_truth_needs_the_whole_future() -> None:
    gt = GroundTruth()
    for k in range(40):
        if k == 20:
            continue  # one frame missing
        gt.add(TrackedObjectFrame(k / 10.0, (TrackedObject(7, float(k), 0.0, 0.0, 10.0, 0.0, 4.0, 1.8),)))
    assert gt.future(7, 0.0, n=10) is not None
    assert gt.future(7, 1.5, n=10) is None  # the gap at 2.0 s
    assert gt.future(7, 3.5, n=10) is None  # not 1 s of future left
    assert gt.future(8, 0.0) is None


def test_evaluate_without_yellow_reports_every_vehicle(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = _bag(tmp_path, with_yellow=False)
    report = tmp_path / "r.json"
    args = ["evaluate", "--bag", str(bag), "--models", str(MODELS), "--report", str(report), "--quiet"]
    assert main(args) == 0
    doc = json.loads(report.read_text())
    assert doc["intention"]["n_points"] == 0
    assert doc["trajectory"]["n_predictions"] == 0
    av = doc["trajectory"]["all_vehicles"]
    assert av["n_predictions"] > 100 and math.isfinite(av["ade_m"])
    assert av["by_signal"]["green"]["n_predictions"] == av["n_predictions"]
    assert "every vehicle" in capsys.readouterr().out


@pytest.mark.slow
def test_evaluate_is_identical_beside_a_cpu_bound_process(bag: Path, tmp_path: Path) -> None:
    """Offline figures do not depend on the machine's load (no wall-clock budget)."""
    def evaluate(report: Path) -> dict[str, object]:
        args = ["evaluate", "--bag", str(bag), "--models", str(MODELS), "--report", str(report), "--quiet",
                "--all-episodes"]  # fmt: skip
        assert main(args) == 0
        doc = json.loads(report.read_text())
        doc["trajectory"].pop("wall_s")  # type: ignore[attr-defined]
        return doc

    quiet = evaluate(tmp_path / "a.json")
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        loaded = evaluate(tmp_path / "b.json")
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert quiet["trajectory"] == loaded["trajectory"]
    assert quiet["intention"] == loaded["intention"]


def test_evaluate_against_a_clean_truth_bag(bag: Path, tmp_path: Path) -> None:
    """`evaluate --truth`: predictions made on a noisy tracker's replay are scored against the
    clean trajectories of the same scene."""
    import dataclasses

    rng = np.random.default_rng(7)
    signals = tmp_path / "signals.csv"
    rows = [(T0 - 20.0, "G"), (T0 + ONSET, "Y"), (T0 + ONSET + 3.5, "R"), (T0 + 40.05, "G")]
    signals.write_text(
        "Global_Time,Int_ID,Direction,Movement,State\n"
        + "".join(f"{round(t * 1000)},1,1,1,{s}\n" for t, s in rows)
    )
    frames = []
    for k in range(411):
        objs = tuple(
            dataclasses.replace(o, x_m=o.x_m + float(rng.normal(0, 0.3)),
                                y_m=o.y_m + float(rng.normal(0, 0.3)))
            for o in objects_at(k / 10.0)
        )
        frames.append(TrackedObjectFrame(T0 + k / 10.0, objs))
    noisy = tmp_path / "noisy"
    write_replay(noisy, MAP, frames, read_signals(signals, MAP), progress=False)

    def evaluate(target: Path, truth: Path | None, name: str) -> dict:  # type: ignore[type-arg]
        report = tmp_path / f"{name}.json"
        args = ["evaluate", "--bag", str(target), "--models", str(MODELS), "--report", str(report), "--quiet"]
        assert main(args + (["--truth", str(truth)] if truth else [])) == 0
        return json.loads(report.read_text())["trajectory"]  # type: ignore[no-any-return]

    self_truth, plain = evaluate(bag, bag, "self"), evaluate(bag, None, "plain")
    for doc in (self_truth, plain):
        doc.pop("wall_s")
    assert self_truth.pop("truth_bag") == str(bag)
    assert self_truth == plain  # the bag as its own truth changes nothing
    against_noise = evaluate(noisy, None, "noisy")["all_vehicles"]["by_motion"]["standing"]
    against_truth = evaluate(noisy, bag, "truth")["all_vehicles"]["by_motion"]["standing"]
    # standing vehicles: constant velocity from a noisy position is nearer the clean positions
    # than other noisy ones (scored against the noisy bag itself both would be equal)
    cv = "constant_velocity"
    assert against_truth["baselines"][cv]["ade_m"] < 0.95 * against_noise["baselines"][cv]["ade_m"]
    assert against_truth["n_predictions"] == against_noise["n_predictions"]


def test_evaluate_takes_the_trajectory_nodes_parameters_from_a_params_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`evaluate --params`: the node's ca_blend and ca_blend_stop set the offline predictor,
    checked as the node checks them; a neighbour's /** key is not an error."""
    bag = _bag(tmp_path, with_yellow=False)

    def evaluate(params: str | None, name: str) -> tuple[int, dict[str, object] | None]:
        report = tmp_path / f"{name}.json"
        args = ["evaluate", "--bag", str(bag), "--models", str(MODELS), "--report", str(report), "--quiet"]
        if params is not None:
            path = tmp_path / f"{name}.yaml"
            path.write_text(params)
            args += ["--params", str(path)]
        rc = main(args)
        return rc, json.loads(report.read_text()) if rc == 0 else None

    rc, default = evaluate(None, "default")
    assert rc == 0 and default is not None
    rc, paper = evaluate(
        "/**:\n  ros__parameters:\n    frame_id: map\n    max_objects: 500\n"
        "/**/trajectory:\n  ros__parameters:\n    ca_blend: 0\n    ca_blend_stop: 0.0\n",
        "paper",
    )
    assert rc == 0 and paper is not None
    assert paper["trajectory"]["predictor_config"] == {"ca_blend": 0.0, "ca_blend_stop": 0.0}  # type: ignore[index]
    ade = [d["trajectory"]["all_vehicles"]["ade_m"] for d in (default, paper)]  # type: ignore[index]
    assert ade[0] != ade[1]
    capsys.readouterr()
    for text, named in (
        ("/**/trajectory:\n  ros__parameters:\n    ca_blend: 2.0\n", "ca_blend = 2.0 is above the maximum 1"),
        ("/**/trajectory:\n  ros__parameters:\n    ca_blnd: 0.1\n", "trajectory has no parameter 'ca_blnd'"),
        ("/**:\n  ros__parameters:\n    nobody_has_this: 1\n", "no parameter 'nobody_has_this'"),
        ("/**/trajectory:\n  ros__parameters:\n    horizon_s: 4.0\n", "horizon_s = 4.0"),
        ("/**/trajectry:\n  ros__parameters:\n    ca_blend: 0.1\n", "names no yieldpred node"),
    ):
        rc, _ = evaluate(text, "bad")
        err = capsys.readouterr().err
        assert rc == 1 and named in err and "bad.yaml" in err and "Traceback" not in err, err
