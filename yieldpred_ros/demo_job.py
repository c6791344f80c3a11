"""The demo job (see ``commands/demo.py``): live nodes vs offline pipeline vs ground truth."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from yieldpred_ros.core.errors import ConfigError, YieldpredError
from yieldpred_ros.workflow import (
    load_intention,
    load_stopping,
    load_trajectory,
    load_trajectory_baselines,
    write_json_atomic,
)

REPO_ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class DemoOptions:
    bag: Path | None
    models: Path | None
    train_bag: Path | None
    out: Path
    rate: float = 1.0
    namespace: str = "/demo"
    plots: bool = True


def _say(step: int, text: str) -> None:
    print(f"[{step}/6] {text}", flush=True)


def default_sample_bag() -> Path:
    for base in (Path.cwd(), REPO_ROOT, Path(sys.prefix) / "share" / "yieldpred_ros"):
        candidate = base / "bags" / "sample"
        if (candidate / "metadata.yaml").is_file():
            return candidate
    raise ConfigError("no bundled sample bag (bags/sample) found; pass --bag")


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "yieldpred_ros.cli", *args]


def _environment() -> dict[str, str]:
    """A domain of our own (unless the caller chose one) and discovery on this host only."""
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO_ROOT), env.get("PYTHONPATH", "")) if p)
    return env


def _run_live(opts: DemoOptions, bag: Path, models: Path, recorded: Path, log_dir: Path) -> float:
    """Nodes in one process, replay in another; returns the replay's wall time."""
    env = _environment()
    if recorded.exists():
        shutil.rmtree(recorded)
    nodes_log = (log_dir / "nodes.log").open("w")
    nodes = subprocess.Popen(
        _cli(
            "run",
            "--namespace",
            opts.namespace,
            "--models",
            str(models),
            "--record",
            str(recorded),
            "--isolate",
            "trajectory",
        ),
        env=env,
        stdout=nodes_log,
        stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + 90
        # two processes: perception + intention + recorder, and the trajectory node
        while (log_dir / "nodes.log").read_text().count("started") < 2:
            if nodes.poll() is not None or time.monotonic() > deadline:
                raise YieldpredError(
                    f"the nodes did not start; see {log_dir / 'nodes.log'}:\n"
                    + (log_dir / "nodes.log").read_text()[-2000:]
                )
            time.sleep(0.2)
        time.sleep(2.0)  # the recorder discovers the output publishers
        t0 = time.monotonic()
        with (log_dir / "replay.log").open("w") as replay_log:
            replay = subprocess.run(
                _cli(
                    "replay",
                    str(bag),
                    "--namespace",
                    opts.namespace,
                    "--rate",
                    str(opts.rate),
                    "--wait-subscribers",
                    "30",
                ),
                env=env,
                stdout=replay_log,
                stderr=subprocess.STDOUT,
                check=False,
            )
        wall = time.monotonic() - t0
        if replay.returncode != 0:
            raise YieldpredError(f"replay failed (exit {replay.returncode}); see {log_dir / 'replay.log'}")
        time.sleep(3.0)  # the last trajectory cycle and the recorder's queue drain
    finally:
        if nodes.poll() is None:
            nodes.send_signal(signal.SIGINT)
            try:
                nodes.wait(timeout=60)
            except subprocess.TimeoutExpired:
                nodes.kill()
        nodes_log.close()
    if not (recorded / "metadata.yaml").is_file():
        raise YieldpredError(
            f"the nodes left no complete recording at {recorded}; see {log_dir / 'nodes.log'}"
        )
    return wall


def _offline(bag: Path, models: Path) -> Any:
    """The node chain run in-process over the same bag, the loop ``evaluate`` uses, with the
    naive rule answering on the same states beside the intention model."""
    from yieldpred_ros.core.intention import NaivePredictor
    from yieldpred_ros.data.bagio import open_replay
    from yieldpred_ros.evaluation.trajectory import run_chain

    replay = open_replay(bag)
    model, weights = load_intention(models), load_trajectory(models)
    return replay, run_chain(
        replay.map, replay.frames(), model, weights, keep_intentions=True, side_intention=NaivePredictor(),
        stopping=load_stopping(models),
    )  # fmt: skip


def run_demo(opts: DemoOptions) -> int:
    from yieldpred_ros.data.dataset import load_dataset
    from yieldpred_ros.evaluation.intention import evaluate_intention, evaluate_intention_from_estimates
    from yieldpred_ros.evaluation.recorded import (
        compare_intentions,
        compare_trajectories,
        read_recorded,
    )
    from yieldpred_ros.evaluation.trajectory import (
        episode_windows,
        plot_cases,
        score_predictions,
        trajectory_report,
    )
    from yieldpred_ros.report import format_table
    from yieldpred_ros.ros.runner import default_model_dir

    t_start = time.monotonic()
    out = opts.out
    out.mkdir(parents=True, exist_ok=True)
    bag = opts.bag or default_sample_bag()
    models = opts.models or default_model_dir()
    if opts.train_bag is not None:
        if opts.train_bag.resolve() == bag.resolve():
            raise ConfigError("--train-bag must differ from the demo bag (no training on the test data)")
        from yieldpred_ros.workflow import train_models

        _say(0, f"training models on {opts.train_bag}")
        train_models([opts.train_bag], out / "models", progress=True)
        models = out / "models"
    load_intention(models)
    load_trajectory(models)  # fail now, with a sentence, rather than inside the nodes
    load_trajectory_baselines(models)

    _say(1, f"loading ground truth from {bag}")
    ds = load_dataset(bag, progress=False)
    n_pass = sum(1 for e in ds.episodes if e.label.name == "PASS")
    print(
        f"      {ds.frames} frames, {len(ds.tracks)} vehicle tracks, {len(ds.episodes)} yellow-light "
        f"episodes ({n_pass} pass / {len(ds.episodes) - n_pass} stop); models {models}"
    )

    _say(2, f"replaying it through the live nodes (namespace {opts.namespace}, rate {opts.rate}x) ...")
    recorded = out / "predictions"
    wall = _run_live(opts, bag, models, recorded, out)
    live_int, live_traj = read_recorded(recorded)
    print(
        f"      {wall:.0f} s; recorded {len(live_int)} intentions and {len(live_traj)} trajectories "
        f"-> {recorded}"
    )

    _say(3, "running the same stages offline over the same bag")
    replay, off = _offline(bag, models)
    off_int, off_naive, off_traj = off.intentions, off.side_intentions, off.predictions

    _say(4, "scoring against what the vehicles did")
    plots = out / "plots" if opts.plots else None
    from yieldpred_ros.core.intention.baselines import load_baselines

    offline_intention = evaluate_intention(
        load_intention(models), _naive(), list(ds.episodes), plots, load_baselines(models)
    )
    live_intention = evaluate_intention_from_estimates(live_int, list(ds.episodes), off_naive)
    idm = load_trajectory_baselines(models).idm
    windows = episode_windows(ds.episodes)

    def trajectory_scores(predictions: list[Any]) -> Any:
        # the live nodes' predictions are scored at the offline chain's states (same bag, same
        # 0.5 s instants), so both get the same baselines on the same points
        return score_predictions(predictions, off.states, off.by_stamp, off.truth, replay.map, idm, windows)

    live_scores = trajectory_scores(live_traj)

    report: dict[str, Any] = {
        "bag": str(bag),
        "models": str(models),
        "live": {
            "intention": live_intention["intention"],
            "trajectory": trajectory_report(live_scores),
        },
        "offline": {
            "intention": offline_intention["intention"],
            "trajectory": trajectory_report(trajectory_scores(off_traj)),
        },
        "live_vs_offline": {
            "intentions": compare_intentions(live_int, off_int),
            "trajectories": compare_trajectories(live_traj, off_traj),
        },
        "replay_wall_s": round(wall, 1),
    }

    _say(5, "figures")
    if plots is not None:
        report["plots"] = [str(p) for p in sorted(plots.glob("*.png"))]
        report["plots"] += plot_cases(
            list(ds.episodes), live_scores, live_traj, off.truth, replay.map, plots, prefix="live_trajectory"
        )
    write_json_atomic(out / "report.json", report)

    _say(6, "results (live nodes; the offline run of the same stages agrees as shown)")
    print(format_table(report["live"]))
    agree = report["live_vs_offline"]
    ci, ct = agree["intentions"], agree["trajectories"]
    print(
        f"Live vs offline: the nodes answered {ci['n_common']} of the {ci['n_b']} vehicle-frames the offline "
        f"pipeline did, {ci['n_identical']} identically; {ct['n_within_tolerance']} of {ct['n_common']} "
        f"common trajectories within {ct['tolerance_m']} m (differences: SPaT arriving after its frame, "
        "and lambda updates seeing a different history)"
    )
    print(f"report: {out / 'report.json'}   figures: {plots}   ({time.monotonic() - t_start:.0f} s)")
    return 0


def _naive() -> Any:
    from yieldpred_ros.core.intention import NaivePredictor

    return NaivePredictor()
