"""Offline jobs shared by `yieldpred train`, `evaluate` and `demo`: bags in, models and reports out.

Model directory layout (plain JSON, never pickle):
``intention.json`` (Bayesian network), ``intention_baselines.json`` (the intention baselines
fitted on the same training points), ``trajectory.json`` (IRL weights and training curve),
``trajectory_baselines.json`` (the IDM baseline's parameters, fitted on the same bag),
``training.json`` (what was trained on, with which settings, and how long it took) and
``manifest.json``, written last, with the SHA-256 of every other file. ``train`` builds the
directory as a temporary sibling and swaps it in by rename, so a killed run leaves the old
models whole; loading checks the manifest, so a mixed set (one file from another run) is
refused. A directory without a manifest (made before it existed) is read as it is.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from yieldpred_ros.core.errors import ConfigError, ModelFileError

INTENTION_FILE = "intention.json"
TRAJECTORY_FILE = "trajectory.json"
TRAINING_FILE = "training.json"
TRAJECTORY_BASELINES_FILE = "trajectory_baselines.json"
UNCERTAINTY_FILE = "trajectory_uncertainty.json"
MANIFEST_FILE = "manifest.json"
MANIFEST_FORMAT = "yieldpred-models"


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON next to ``path`` and rename, so a reader never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(data, fh, indent=2, sort_keys=False, allow_nan=True)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_episodes(bags: Sequence[Path], progress: bool = True) -> tuple[list[Any], list[Any]]:
    """(datasets, all episodes) of several replay bags."""
    from yieldpred_ros.data.dataset import load_dataset

    datasets = [load_dataset(b, progress=progress) for b in bags]
    episodes = [ep for ds in datasets for ep in ds.episodes]
    return datasets, episodes


def train_models(
    bags: Sequence[Path],
    out_dir: Path,
    *,
    select: bool = True,
    n_trajectory_demos: int = 60,
    all_pass_demos: bool = True,
    progress: bool = True,
    intention_config: str = "extended",
    force: bool = True,
) -> dict[str, Any]:
    """Learn the intention network (named configuration ``intention_config``), its baselines
    and the trajectory weights from training bags only.

    The files are written into a temporary sibling of ``out_dir`` and swapped in when all are
    complete (see :func:`install_model_dir`); ``force=False`` refuses an existing ``out_dir``.
    """
    out_final = Path(out_dir)
    check_model_out(out_final, force)
    out_final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_final.name}.tmp-", dir=out_final.parent))
    try:
        info = _train_models_into(
            bags,
            tmp,
            select=select,
            n_trajectory_demos=n_trajectory_demos,
            all_pass_demos=all_pass_demos,
            progress=progress,
            intention_config=intention_config,
        )
        install_model_dir(tmp, out_final, force)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return info


def _train_models_into(
    bags: Sequence[Path],
    out_dir: Path,
    *,
    select: bool = True,
    n_trajectory_demos: int = 60,
    all_pass_demos: bool = True,
    progress: bool = True,
    intention_config: str = "extended",
) -> dict[str, Any]:
    """Learn everything into ``out_dir`` (a fresh temporary directory: :func:`train_models`
    swaps it in)."""
    from yieldpred_ros.core.intention import (
        content_version,
        named_config,
        save_model,
        select_config,
        train_intention,
    )
    from yieldpred_ros.core.intention.baselines import train_and_save_baselines

    named = named_config(intention_config)
    t0 = time.perf_counter()
    datasets, episodes = load_episodes(bags, progress)
    if not episodes:
        raise ConfigError(f"no yellow-light episodes in {', '.join(map(str, bags))}: nothing to train on")
    config = named.base
    selection: list[dict[str, Any]] = []
    if select:
        config, results = select_config(episodes, config, named.grid, progress=progress)
        selection = [
            {
                "config": {k: v for k, v in vars(r.config).items() if k.startswith(("bins_", "equiv"))},
                "accuracy": r.accuracy,
                "log_loss": r.log_loss,
            }
            for r in results
        ]
    t1 = time.perf_counter()
    model = train_intention(episodes, config, named.name)
    save_model(model, out_dir / INTENTION_FILE)
    baselines_info = train_and_save_baselines(episodes, out_dir, config.max_leader_gap_m)
    t2 = time.perf_counter()

    trajectory_info = _train_trajectory(
        datasets, episodes, out_dir, n_trajectory_demos, all_pass_demos, progress
    )
    trajectory_info["baselines"] = _train_trajectory_baselines(datasets, out_dir)
    red_light_info = _train_red_light(datasets, out_dir, model, progress)  # issue 15

    info: dict[str, Any] = {
        "bags": [str(b) for b in bags],
        "n_episodes": len(episodes),
        "n_pass": sum(1 for e in episodes if e.label.name == "PASS"),
        "n_stop": sum(1 for e in episodes if e.label.name == "STOP"),
        "intention": {
            "version": content_version(model),
            "config": named.name,
            "baselines": baselines_info,
            "selection_s": round(t1 - t0, 2),
            "training_s": round(t2 - t1, 2),
            "selected": {
                k: v for k, v in vars(config).items() if k.startswith(("bins_", "equiv", "prior", "discret"))
            },
            "cv": selection,
        },
        "trajectory": trajectory_info,
        "red_light": red_light_info,
    }
    write_json_atomic(out_dir / TRAINING_FILE, info)
    return info


# --- the model directory as one unit ---------------------------------------------------------


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_manifest(model_dir: Path) -> dict[str, str]:
    """``manifest.json`` listing the SHA-256 of every other file in ``model_dir`` (write it last)."""
    files = {
        p.name: _sha256(p) for p in sorted(model_dir.iterdir()) if p.is_file() and p.name != MANIFEST_FILE
    }
    write_json_atomic(model_dir / MANIFEST_FILE, {"format": MANIFEST_FORMAT, "version": 1, "files": files})
    return files


def _manifest(model_dir: Path) -> dict[str, str] | None:
    """The manifest's file -> hash table, None if there is none (ModelFileError if unusable)."""
    from yieldpred_ros.core.safe_load import SafeLoadError, load_json_file

    path = model_dir / MANIFEST_FILE
    if not path.exists():
        return None
    try:
        doc = load_json_file(path)
    except SafeLoadError as exc:
        raise ModelFileError(f"model manifest {exc}") from None
    files = doc.get("files") if isinstance(doc, dict) else None
    if (
        not isinstance(doc, dict)
        or doc.get("format") != MANIFEST_FORMAT
        or not isinstance(files, dict)
        or not all(isinstance(k, str) and isinstance(v, str) for k, v in files.items())
    ):
        raise ModelFileError(f"{path}: not a yieldpred model manifest (format {MANIFEST_FORMAT!r}, files)")
    return files


def verify_model_dir(model_dir: Path) -> None:
    """Refuse a model directory whose files are not the set its manifest lists (a mixed or
    half-written directory); a directory without a manifest is accepted as it is."""
    model_dir = Path(model_dir)
    if not model_dir.is_dir():
        raise ModelFileError(f"{model_dir}: no model directory here (run `yieldpred train` first)")
    files = _manifest(model_dir)
    if files is None:
        return
    for name, digest in files.items():
        path = model_dir / name
        if Path(name).name != name:
            raise ModelFileError(f"{model_dir / MANIFEST_FILE}: lists {name!r}, which is not a file name")
        if not path.is_file():
            raise ModelFileError(f"{model_dir}: {name} is missing though its manifest lists it (train again)")
        if _sha256(path) != digest:
            raise ModelFileError(
                f"{model_dir}: {name} is not the file its manifest.json lists (a mixed or "
                "half-copied model directory; train again or copy the whole directory)"
            )


def is_model_dir(path: Path) -> bool:
    """Whether ``path`` is a directory ``yieldpred train`` made (so ``--force`` may replace it):
    every entry is listed in its manifest, or, without one, only model JSON files are there."""
    if not path.is_dir():
        return False
    names = {p.name for p in path.iterdir()}
    if not names:
        return True
    try:
        files = _manifest(path)
    except ModelFileError:
        return False
    if files is not None:
        return names <= {*files, MANIFEST_FILE}
    known = {INTENTION_FILE, TRAJECTORY_FILE, TRAINING_FILE}
    return INTENTION_FILE in names and all(
        (path / n).is_file() and (n in known or n.endswith(".json")) for n in names
    )


def check_model_out(out: Path, force: bool) -> None:
    """Refuse an ``--out`` that is a file, or that exists without ``--force``, or that is not a
    model directory (``--force`` replaces only what ``train`` made)."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} is a file, not a directory")
    if not out.exists() or not any(out.iterdir()):
        return
    if not force:
        raise ConfigError(f"--out {out} exists already; pass --force to replace the models in it")
    if not is_model_dir(out):
        raise ConfigError(
            f"--out {out} holds files yieldpred train did not make; --force replaces only a model "
            "directory (choose another --out)"
        )


def install_model_dir(tmp: Path, out: Path, force: bool) -> None:
    """Write the manifest into the finished ``tmp`` and swap it in for ``out`` by renames; the
    old directory stays until the new one is in place."""
    write_manifest(tmp)
    check_model_out(out, force)  # again: something may have appeared while training ran
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; models are meant to be shared
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        out.rename(old)
        tmp.rename(out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(out)


def paper_subset(episodes: Sequence[Any], n: int, salt: str) -> list[Any]:
    """``n`` episodes, half pass and half stop, picked by a hash of the vehicle id (the paper
    trains on 60 trajectories, half each, and tests on 60); deterministic, no look at outcomes
    beyond the label."""
    import hashlib

    def key(ep: Any) -> str:
        return hashlib.sha256(f"{salt}:{ep.vehicle_id}:{ep.yellow_start_s:.1f}".encode()).hexdigest()

    out: list[Any] = []
    for label in ("PASS", "STOP"):
        chosen = sorted((e for e in episodes if e.label.name == label), key=key)
        out += chosen[: n // 2]
    return out


def _train_trajectory(
    datasets: Sequence[Any],
    episodes: Sequence[Any],
    out_dir: Path,
    n_demos: int,
    all_pass_demos: bool,
    progress: bool,
) -> dict[str, Any]:
    """IRL weights for pass and stop from ``n_demos`` training trajectories (Algorithm 1), as
    the paper; with ``all_pass_demos`` the pass mode learns from every training pass trajectory
    instead of its half of them. A pass trajectory gives few demonstrations (its approach track
    ends ~1.6 s past the bar, and a demonstration needs 3 s of future upstream of it: 25 from the
    paper's 30), a stop trajectory many (240 from 30); on the development replay the pass mode
    learned from every pass trajectory predicted vehicles that went through 4 % better, and
    stop demonstrations from more trajectories made the stop mode worse."""
    from yieldpred_ros.core.trajectory import IrlConfig, train_trajectory_weights_from
    from yieldpred_ros.core.trajectory.green import green_demonstrations

    t0 = time.perf_counter()
    sources = []
    chosen = 0
    for ds in datasets:
        subset = paper_subset(ds.episodes, max(2, round(n_demos * len(ds.episodes) / len(episodes))), "train")
        if all_pass_demos:
            passing = [e for e in ds.episodes if e.label.name == "PASS"]
            subset = passing + [e for e in subset if e.label.name != "PASS"]
        chosen += len(subset)
        sources.append((subset, ds.track_of))
    cfg = IrlConfig()
    n_green = cfg.max_demos_per_mode
    green = [d for ds in datasets for d in green_demonstrations(ds.tracks, ds.track_of, cfg, n_green)]
    weights = train_trajectory_weights_from(sources, cfg, progress=progress, green_demos=green)
    weights.save(out_dir / TRAJECTORY_FILE)
    return {
        "n_trajectories": chosen,
        "training_s": round(time.perf_counter() - t0, 2),
        "n_demos_pass": weights.config.get("n_demos_pass"),
        "n_demos_stop": weights.config.get("n_demos_stop"),
        "converged": [weights.config.get("converged_pass"), weights.config.get("converged_stop")],
        "theta_pass": list(weights.theta_pass),
        "theta_stop": list(weights.theta_stop),
        "theta_green": list(weights.theta_green) if weights.theta_green else None,
        "n_demos_green": weights.config.get("n_demos_green"),
    }


def load_intention(model_dir: Path) -> Any:
    from yieldpred_ros.core.intention import load_model

    verify_model_dir(model_dir)
    path = model_dir / INTENTION_FILE
    if not path.is_file():
        raise ModelFileError(f"{path}: no intention model here (run `yieldpred train` first)")
    return load_model(path)


def load_trajectory(model_dir: Path) -> Any:
    from yieldpred_ros.core.trajectory import TrajectoryWeights

    verify_model_dir(model_dir)
    path = model_dir / TRAJECTORY_FILE
    if not path.is_file():
        raise ModelFileError(f"{path}: no trajectory weights here (run `yieldpred train` first)")
    return TrajectoryWeights.load(path)


def _train_trajectory_baselines(datasets: Sequence[Any], out_dir: Path) -> dict[str, Any]:
    """IDM parameters fitted on the training bags (the baseline ``evaluate`` holds the model
    against), saved beside the models."""
    from yieldpred_ros.core.trajectory.baseline import TrajectoryBaselines, fit_idm, idm_samples

    t0 = time.perf_counter()
    inputs, truth = [], []
    for ds in datasets:
        i, tr = idm_samples(ds.tracks, ds.track_of, ds.map)
        inputs += i
        truth += tr
    if not inputs:
        raise ConfigError("no 3 s track windows in the training bags to fit the IDM baseline on")
    import numpy as np

    fit = fit_idm(inputs, np.asarray(truth), 30, 0.1)
    info = {"n_samples": fit.n_samples, "train_mean_abs_error_m": round(fit.train_ade_m, 4),
            "training_s": round(time.perf_counter() - t0, 2)}
    TrajectoryBaselines(fit.params, info).save(out_dir / TRAJECTORY_BASELINES_FILE)
    return {"idm": vars(fit.params), **info}


def load_trajectory_baselines(model_dir: Path) -> Any:
    from yieldpred_ros.core.trajectory.baseline import TrajectoryBaselines

    path = model_dir / TRAJECTORY_BASELINES_FILE
    if not path.is_file():
        raise ModelFileError(
            f"{path}: no trajectory baselines here (models older than the baselines: "
            "re-run `yieldpred train`)"
        )
    return TrajectoryBaselines.load(path)


def evaluate_models(
    bag: Path,
    model_dir: Path,
    report: Path,
    plots_dir: Path | None,
    *,
    trajectory_episodes: int | None = 60,
    ablations: bool = False,
    trajectory: bool = True,
    truth_bag: Path | None = None,
    progress: bool = True,
    red_light: bool = True,
    red_light_only: bool = False,
    predictor_config: Any = None,
) -> dict[str, Any]:
    """Both stages (or the intention only) on a test bag, every baseline on the same points;
    writes the JSON report atomically. A bag without yellow-light episodes still gets the
    every-vehicle figures. ``truth_bag``: the same scene's clean replay (a simulation with
    tracker noise): trajectories are scored against its positions and its episodes.
    ``red_light``: also score red-light-running warnings (``evaluation.red_light``);
    ``red_light_only``: only those (the stages run just for vehicles facing yellow or red).
    ``predictor_config``: the trajectory stage's ``PredictorConfig`` (default: the shipped
    defaults; ``evaluate --params`` builds it from a params file), without its wall-clock
    budgets (``offline_predictor_config``)."""
    from yieldpred_ros.core.intention import NaivePredictor
    from yieldpred_ros.core.intention.baselines import load_baselines
    from yieldpred_ros.data.bagio import open_replay
    from yieldpred_ros.evaluation.intention import evaluate_intention

    model = load_intention(model_dir)
    load_trajectory(model_dir)
    load_trajectory_baselines(model_dir)  # refuse a broken model directory before any work
    rl_params = load_red_light(model_dir) if red_light or red_light_only else None
    datasets, episodes = load_episodes([bag], progress)
    (ds,) = datasets
    result: dict[str, Any] = {"bag": str(bag), "models": str(model_dir)}
    if rl_params is not None:  # issue 15: red-light-running warnings
        rl_plots = plots_dir or report.parent
        result["red_light_running"] = evaluate_red_light_stage(
            ds, model_dir, rl_params, rl_plots, progress, predictor_config
        )
    if red_light_only:
        write_json_atomic(report, result)
        return result
    result.update(
        evaluate_intention(
            model, NaivePredictor(), episodes, plots_dir if episodes else None, load_baselines(model_dir)
        )
    )
    if not episodes:
        result["intention"]["note"] = "no yellow-light episodes in the bag"
    if trajectory:
        replay = open_replay(bag)
        truth_ds = load_episodes([truth_bag], progress)[0][0] if truth_bag is not None else None
        stage = evaluate_trajectory_stage(
            replay, truth_ds or ds, model_dir, trajectory_episodes, plots_dir, progress, ablations, truth_bag,
            predictor_config,
        )  # fmt: skip
        if predictor_config is not None:
            stage["trajectory"]["predictor_config"] = _config_summary(predictor_config)
        if truth_bag is not None:
            stage["trajectory"]["truth_bag"] = str(truth_bag)
        result.update(stage)
    write_json_atomic(report, result)
    return result


# --- red-light running (issue 15) -------------------------------------------------------------


def _train_red_light(datasets: Sequence[Any], out_dir: Path, model: Any, progress: bool) -> dict[str, Any]:
    """Fit the red-light risk model and the two rules on the training bags (``red_light.json``)."""
    from yieldpred_ros.core.red_light import RED_LIGHT_FILE, RedLightParams
    from yieldpred_ros.core.trajectory import TrajectoryWeights
    from yieldpred_ros.evaluation.red_light import fit_red_light, prepare

    t0 = time.perf_counter()
    weights = TrajectoryWeights.load(out_dir / TRAJECTORY_FILE)
    preps = [prepare(ds, model, weights, RedLightParams(), progress) for ds in datasets]
    params = fit_red_light(preps)
    took = round(time.perf_counter() - t0, 2)
    params = dataclasses.replace(params, info={**params.info, "training_s": took})
    params.save(out_dir / RED_LIGHT_FILE)
    return dict(params.to_dict()["params"]) | dict(params.info)


def load_red_light(model_dir: Path) -> Any:
    from yieldpred_ros.core.red_light import RED_LIGHT_FILE, RedLightParams

    path = model_dir / RED_LIGHT_FILE
    if not path.is_file():
        raise ModelFileError(
            f"{path}: no red-light model here (models older than issue 15: re-run `yieldpred train`)"
        )
    return RedLightParams.load(path)


def load_stopping(model_dir: Path) -> Any:
    """The red-light model whose stopping term corrects the trajectory stage's mode
    probabilities (``core.modes``): the models' ``red_light.json``, else the
    documented prior, as the trajectory node loads it."""
    from yieldpred_ros.core.red_light import RedLightParams

    return RedLightParams.load_beside(model_dir)[0]


def _config_summary(config: Any) -> dict[str, Any]:
    """The settings a params file changed from the defaults (for the report)."""
    from yieldpred_ros.core.trajectory.predictor import PredictorConfig
    from yieldpred_ros.evaluation.trajectory import offline_predictor_config

    used, base = offline_predictor_config(config), offline_predictor_config(PredictorConfig())
    return {
        f.name: getattr(used, f.name)
        for f in dataclasses.fields(used)
        if isinstance(getattr(used, f.name), (bool, int, float, str))
        and getattr(used, f.name) != getattr(base, f.name)
    }


def evaluate_red_light_stage(
    ds: Any, model_dir: Path, params: Any, plots_dir: Path, progress: bool, predictor_config: Any = None
) -> dict[str, Any]:
    """The ``red_light_running`` report block: the stages for vehicles facing yellow or red only,
    scored with ``params`` (the model directory's ``load_red_light``)."""
    from yieldpred_ros.evaluation.red_light import evaluate_red_light, prepare

    t0 = time.perf_counter()
    prep = prepare(
        ds, load_intention(model_dir), load_trajectory(model_dir), params, progress,
        predictor_config=predictor_config,
    )  # fmt: skip
    out = evaluate_red_light(prep, params, plots_dir=Path(plots_dir))
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    return out


def evaluate_trajectory_stage(
    replay: Any,
    ds: Any,
    model_dir: Path,
    n_episodes: int | None,
    plots_dir: Path | None,
    progress: bool,
    ablations: bool = False,
    truth_bag: Path | None = None,
    predictor_config: Any = None,
) -> dict[str, Any]:
    """The node chain over the whole replay (``evaluation.trajectory.run_chain``), scored on
    every vehicle's own future; the episode block on ``n_episodes`` test trajectories (half
    pass, half stop, as the paper's 60) or on every episode when ``n_episodes`` is None.
    ``ablations`` replays the chain twice more (in two worker processes): with the true mode
    for episode vehicles, and with lambda fixed; their episode ADE is reported. With
    ``truth_bag`` (``ds`` is then its dataset) the predictions are scored against its positions."""
    from yieldpred_ros.data.bagio import open_replay
    from yieldpred_ros.evaluation.trajectory import (
        episode_windows,
        ground_truth_of,
        plot_cases,
        run_chain,
        score_predictions,
        trajectory_report,
    )

    model, weights = load_intention(model_dir), load_trajectory(model_dir)
    baselines = load_trajectory_baselines(model_dir)
    uncertainty = load_uncertainty(model_dir)  # None: no covariances (calibration not reported)
    stopping = load_stopping(model_dir)

    t0 = time.perf_counter()
    chosen = list(ds.episodes) if n_episodes is None else paper_subset(ds.episodes, n_episodes, "test")
    selected = {(e.vehicle_id, e.track.intersection_id) for e in chosen}
    windows = episode_windows(ds.episodes)

    def chain(intention: Any, config: Any, desc: str) -> tuple[Any, Any]:
        run = run_chain(
            replay.map, replay.frames(), intention, weights, config,
            progress=progress, total_frames=replay.frame_count, desc=desc, uncertainty=uncertainty,
            stopping=stopping,
        )  # fmt: skip
        if truth_bag is not None:
            run.truth = ground_truth_of(open_replay(truth_bag).frames())
        scores = score_predictions(
            run.predictions, run.states, run.by_stamp, run.truth, replay.map, baselines.idm, windows
        )
        return run, scores

    ablation_jobs = []
    if ablations:  # two more replays of the chain, on the other core(s) while this one runs
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn"))
        ablation_jobs = [
            pool.submit(
                _ablation_ade, replay.path, model_dir, kind, windows, selected, truth_bag, predictor_config
            )
            for kind in ("oracle_mode", "fixed_lambda")
        ]
    run, scores = chain(model, predictor_config, "trajectory stage")
    out = trajectory_report(scores, selected)
    out["all_episodes"] = {
        k: v for k, v in trajectory_report(scores, None).items() if k not in ("all_vehicles", "n_unscored")
    }
    out["oracle_mode_ade_m"] = None
    out["fixed_lambda_ade_m"] = None
    if ablation_jobs:
        out["oracle_mode_ade_m"], out["fixed_lambda_ade_m"] = (j.result() for j in ablation_jobs)
        pool.shutdown()
    out["n_episodes_evaluated"] = len(chosen)
    # --- per-point position uncertainty (issue 15 item 3): evaluation/calibration.py
    from yieldpred_ros.evaluation.calibration import calibration_report

    out["calibration"] = calibration_report(run.predictions, scores.keys, run.truth, plots_dir)
    # ---
    out["idm_params"] = vars(baselines.idm)
    if plots_dir is not None:
        out["plots"] = plot_cases(chosen, scores, run.predictions, run.truth, replay.map, Path(plots_dir))
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    return {"trajectory": out}


def _ablation_ade(
    bag: Path,
    model_dir: Path,
    kind: str,
    windows: Sequence[Any],
    selected: set[tuple[int, int]],
    truth_bag: Path | None = None,
    base_config: Any = None,
) -> float:
    """Episode ADE of one ablation of the chain (a worker process of ``evaluate --ablations``):
    ``oracle_mode`` gives episode vehicles their true outcome as the intention inside their
    windows, ``fixed_lambda`` switches the lambda update off."""
    from yieldpred_ros.core.trajectory.predictor import PredictorConfig
    from yieldpred_ros.data.bagio import open_replay
    from yieldpred_ros.evaluation.trajectory import (
        OracleIntention,
        ground_truth_of,
        run_chain,
        score_predictions,
        trajectory_report,
    )

    replay = open_replay(bag)
    model, weights = load_intention(model_dir), load_trajectory(model_dir)
    idm = load_trajectory_baselines(model_dir).idm
    config = base_config
    intention: Any = model
    if kind == "oracle_mode":
        by_vehicle: dict[int, list[Any]] = {}
        for w in windows:
            by_vehicle.setdefault(w.vehicle_id, []).append((w.start_s, w.end_s, w.label))
        intention = OracleIntention(model, by_vehicle)
    else:
        config = dataclasses.replace(base_config or PredictorConfig(), update_lambda=False)
    stopping = load_stopping(model_dir)
    run = run_chain(replay.map, replay.frames(), intention, weights, config, stopping=stopping)
    if truth_bag is not None:
        run.truth = ground_truth_of(open_replay(truth_bag).frames())
    sc = score_predictions(run.predictions, run.states, run.by_stamp, run.truth, replay.map, idm, windows)
    return float(trajectory_report(sc, selected)["ade_m"])


# --- per-point position uncertainty (issue 15 item 3) ----------------------------------------


def load_uncertainty(model_dir: Path) -> Any:
    """The ``UncertaintyModel`` of a model directory, or None if it has none (models from
    before `yieldpred calibrate`: predictions are then published without covariances)."""
    from yieldpred_ros.core.trajectory.uncertainty import UncertaintyModel

    path = Path(model_dir) / UNCERTAINTY_FILE
    return UncertaintyModel.load(path) if path.is_file() else None


def calibrate_models(bag: Path, model_dir: Path, *, progress: bool = True) -> dict[str, Any]:
    """Fit ``trajectory_uncertainty.json`` on the residuals of the models' own predictions over
    ``bag`` (the training bag: never a test bag) and add it to ``model_dir``: a copy of the
    directory gets the file and a new manifest, and is swapped in by rename."""
    from yieldpred_ros.core.trajectory.uncertainty import fit_uncertainty
    from yieldpred_ros.data.bagio import open_replay
    from yieldpred_ros.evaluation.calibration import residuals_of
    from yieldpred_ros.evaluation.trajectory import run_chain

    model_dir = Path(model_dir)
    model, weights = load_intention(model_dir), load_trajectory(model_dir)
    t0 = time.perf_counter()
    replay = open_replay(bag)
    run = run_chain(
        replay.map, replay.frames(), model, weights, None,
        progress=progress, total_frames=replay.frame_count, desc="calibration chain",
        stopping=load_stopping(model_dir),
    )  # fmt: skip
    t1 = time.perf_counter()
    residuals = residuals_of(run.predictions, run.states, run.truth, replay.map)
    if len(residuals.instant) == 0:
        raise ConfigError(f"{bag}: no prediction with a full 3 s recorded future to calibrate on")
    if progress:  # the fit is a minute on a 30-minute bag, after the chain's bar has ended
        n_inst = int(residuals.instant.max()) + 1
        print(f"fitting the position uncertainty on {n_inst} predictions (about a minute per 30 min of data)",
              file=sys.stderr, flush=True)  # fmt: skip
    fitted = fit_uncertainty(residuals)
    info = {**fitted.info, "bag": str(bag), "chain_s": round(t1 - t0, 1),
            "fit_s": round(time.perf_counter() - t1, 1)}  # fmt: skip
    fitted = type(fitted)(fitted.bins, fitted.sigma_min_m, info)
    tmp = Path(tempfile.mkdtemp(prefix=f".{model_dir.name}.tmp-", dir=model_dir.parent))
    try:
        for p in model_dir.iterdir():
            if p.is_file() and p.name != MANIFEST_FILE:
                shutil.copy2(p, tmp / p.name)
        fitted.save(tmp / UNCERTAINTY_FILE)
        install_model_dir(tmp, model_dir, force=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return info
