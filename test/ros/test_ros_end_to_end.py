"""End to end: the sample replay -> live nodes (own process) -> recorded predictions.

Runs the product's main job, `yieldpred demo`, on the first minute of the bundled sample: the
nodes run in one process, the replay in another, over Fast DDS in this session's domain. The
recorded intentions must equal what the offline pipeline computes on the same bag, and the
recorded trajectories must match it within a tolerance (the only difference allowed is
timing: the per-driver lambda update may see one more or one fewer frame of history when the
intention and state messages interleave differently, and a cycle may hit its time budget).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "bags" / "sample"
SECONDS = 60.0


def first_seconds(src: Path, dst: Path, seconds: float) -> None:
    """Copy the first ``seconds`` of a bag, connections and QoS as recorded."""
    with Reader(src) as reader:
        start = reader.start_time
        writer = Writer(dst, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.open()
        conns = {}
        for c in reader.connections:
            conns[c.id] = writer.add_connection(
                c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest,
                offered_qos_profiles=c.ext.offered_qos_profiles,  # type: ignore[attr-defined]
            )
        for c, t, raw in reader.messages():
            if t - start <= seconds * 1e9:
                writer.write(conns[c.id], t, raw)
        writer.close()


@pytest.fixture(scope="module")
def demo_report(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    work = tmp_path_factory.mktemp("e2e")
    bag = work / "sample_60s"
    first_seconds(SAMPLE, bag, SECONDS)
    out = work / "demo"
    result = subprocess.run(
        [sys.executable, "-m", "yieldpred_ros.cli", "demo", "--bag", str(bag), "--out", str(out),
         "--rate", "1.0", "--namespace", "/e2e", "--no-plots"],
        cwd=REPO, capture_output=True, text=True, timeout=600, check=False,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    report: dict[str, object] = json.loads((out / "report.json").read_text())
    report["_stdout"] = result.stdout
    return report


@pytest.mark.ros
@pytest.mark.slow
def test_recorded_intentions_equal_the_offline_pipeline(demo_report: dict) -> None:  # type: ignore[type-arg]
    agree = demo_report["live_vs_offline"]["intentions"]
    # the nodes saw (nearly) every frame: a few at the start may precede the latched map
    assert agree["n_common"] >= 0.95 * agree["n_b"] > 0
    # identical (same source, same posterior to 1e-9) but where a SPaT reached the node more
    # than spat_wait_s after its frame: measured 100 % on an idle machine, 97.7 % under load
    assert agree["n_identical"] >= 0.97 * agree["n_common"]


@pytest.mark.ros
@pytest.mark.slow
def test_recorded_trajectories_match_the_offline_pipeline(demo_report: dict) -> None:  # type: ignore[type-arg]
    agree = demo_report["live_vs_offline"]["trajectories"]
    assert agree["n_common"] >= 0.9 * agree["n_b"] > 0
    assert agree["n_within_tolerance"] >= 0.8 * agree["n_common"]


@pytest.mark.ros
@pytest.mark.slow
def test_live_scores_equal_offline_scores(demo_report: dict) -> None:  # type: ignore[type-arg]
    live, offline = demo_report["live"], demo_report["offline"]
    assert live["intention"]["n_points"] == offline["intention"]["n_points"] > 0
    assert math.isclose(live["intention"]["accuracy"], offline["intention"]["accuracy"], abs_tol=0.01)
    lt, ot = live["trajectory"]["all_vehicles"], offline["trajectory"]["all_vehicles"]
    assert lt["n_predictions"] > 0
    assert math.isclose(lt["ade_m"], ot["ade_m"], rel_tol=0.1)
    assert "Live vs offline" in demo_report["_stdout"]
