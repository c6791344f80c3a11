"""`yieldpred simulate --tracker-noise`: the tracker's view of clean trajectories (sumo.output).

A clean table is made here (vehicles driving north at 10 m/s, some standing), so the error
statistics can be checked against the profile's figures without a SUMO run.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from yieldpred_ros.data.ngsim import read_trajectories
from yieldpred_ros.sumo.demand import PlannedVehicle
from yieldpred_ros.sumo.output import (
    NOISE_ID_BASE,
    TRACKER_NOISE,
    TrajectoryTable,
    add_tracker_noise,
    write_trajectories,
)

N_VEHICLES = 60
FRAMES = 500  # 50 s each, starts spread over 5 minutes


def clean_table() -> TrajectoryTable:
    rng = np.random.default_rng(3)
    cols: dict[str, list[np.ndarray]] = {f: [] for f in TrajectoryTable.__dataclass_fields__}
    for v in range(1, N_VEHICLES + 1):
        first = int(rng.integers(1, 2500))
        frame = np.arange(first, first + FRAMES, dtype=np.int64)
        standing = v % 5 == 0
        speed = np.zeros(FRAMES) if standing else np.full(FRAMES, 10.0)
        y = -200.0 + np.cumsum(speed) * 0.1 if not standing else np.full(FRAMES, -20.0 - v)
        n = FRAMES
        for name, value in (
            ("vehicle_id", np.full(n, v, dtype=np.int64)),
            ("frame", frame),
            ("x_m", np.full(n, 1.8 + 3.6 * (v % 3))),
            ("y_m", y),
            ("speed_mps", speed),
            ("accel_mps2", np.zeros(n)),
            ("direction", np.full(n, 2, dtype=np.int64)),
            ("movement", np.ones(n, dtype=np.int64)),
            ("lane_id", np.full(n, 1 + v % 3, dtype=np.int64)),
            ("int_id", np.zeros(n, dtype=np.int64)),
            ("section_id", np.ones(n, dtype=np.int64)),
            ("cross_street", np.zeros(n, dtype=np.int64)),
            ("along_sign", np.ones(n)),
            ("preceding", np.zeros(n, dtype=np.int64)),
            ("following", np.zeros(n, dtype=np.int64)),
            ("space_headway_m", np.zeros(n)),
        ):
            cols[name].append(value)
    return TrajectoryTable(**{k: np.concatenate(v) for k, v in cols.items()})


def planned() -> list[PlannedVehicle]:
    return [PlannedVehicle(v, 0.0, ("e",), 2, 4.5, 1.8, "normal", 1, 2) for v in range(1, N_VEHICLES + 1)]


def _errors(
    clean: TrajectoryTable, noisy_table: TrajectoryTable, source: np.ndarray
) -> dict[str, np.ndarray]:
    """Per noisy row of a real track (not a false object): its error against the clean row."""
    real = noisy_table.vehicle_id < NOISE_ID_BASE
    key = clean.vehicle_id * 10_000 + clean.frame
    at = np.searchsorted(key, source[real] * 10_000 + noisy_table.frame[real])
    assert np.array_equal(key[at], source[real] * 10_000 + noisy_table.frame[real])
    return {
        "x": noisy_table.x_m[real] - clean.x_m[at],
        "y": noisy_table.y_m[real] - clean.y_m[at],
        "a": noisy_table.accel_mps2[real] - clean.accel_mps2[at],
        "v": noisy_table.speed_mps[real] - clean.speed_mps[at],
        "moving": clean.speed_mps[at] > 0,
        "vid": noisy_table.vehicle_id[real],
        "frame": noisy_table.frame[real],
    }


def test_ngsim_profile_has_the_documented_error_figures() -> None:
    clean = clean_table()
    noise = TRACKER_NOISE["ngsim"]
    assert noise is not None
    out = add_tracker_noise(clean, noise, np.random.default_rng(1))
    e = _errors(clean, out.table, out.source_id)
    assert np.std(e["y"]) == pytest.approx(noise.along_sd_m, rel=0.12)  # northbound: along = y
    assert np.std(e["x"]) == pytest.approx(noise.across_sd_m, rel=0.12)
    # drifting, not white: correlation over one correlation time ~ 1/e
    lag = round(noise.position_tau_s * 10)
    pair = (e["vid"][lag:] == e["vid"][:-lag]) & (e["frame"][lag:] - e["frame"][:-lag] == lag)
    r = np.corrcoef(e["y"][lag:][pair], e["y"][:-lag][pair])[0, 1]
    assert r == pytest.approx(math.exp(-1.0), abs=0.1)
    # ~9 % of rows with an acceleration error beyond 3 m/s^2, as NGSIM's raw accelerations
    assert np.mean(np.abs(e["a"]) > 3.0) == pytest.approx(0.09, abs=0.02)
    assert np.std(e["v"][e["moving"]]) == pytest.approx(noise.speed_sd_mps, rel=0.15)
    assert np.all(out.table.speed_mps >= 0.0)
    assert out.false_objects == 0


def test_camera_profile_drops_switches_and_invents_objects() -> None:
    clean = clean_table()
    noise = TRACKER_NOISE["rsu-camera"]
    assert noise is not None
    out = add_tracker_noise(clean, noise, np.random.default_rng(2))
    t = out.table
    assert out.dropped_rows / len(clean) == pytest.approx(noise.drop_rate, abs=0.01)
    key = t.vehicle_id * 10_000 + t.frame
    assert np.all(np.diff(key) > 0)  # sorted by (vehicle, frame), no duplicate
    new = t.vehicle_id >= NOISE_ID_BASE
    assert out.switched_tracks + out.false_objects == np.unique(t.vehicle_id[new]).size
    expected_ghosts = noise.ghosts_per_min * (int(clean.frame.max()) - int(clean.frame.min()) + 1) / 600
    assert out.false_objects == pytest.approx(expected_ghosts, abs=4 * math.sqrt(expected_ghosts))
    assert out.switched_tracks >= 1
    for tid in np.unique(t.vehicle_id[new]):
        rows = np.flatnonzero(t.vehicle_id == tid)
        assert rows.size <= max(noise.switch_s[1], noise.ghost_s[1]) * 10 + 1
        assert np.unique(out.source_id[rows]).size == 1 and out.source_id[rows[0]] < NOISE_ID_BASE
        src = out.source_id[rows[0]]
        overlap = np.isin(t.frame[rows], t.frame[(out.source_id == src) & ~new])
        if overlap.any():  # a false object: beside its vehicle, at the same instants
            lo, hi = noise.ghost_offset_m
            c = np.flatnonzero((t.vehicle_id == src) & np.isin(t.frame, t.frame[rows][overlap]))
            side = np.abs(t.x_m[rows][overlap] - t.x_m[c])
            assert np.all((side > lo - 1.5) & (side < hi + 1.5))


def test_seeded_and_none_is_clean(tmp_path: Path) -> None:
    clean = clean_table()
    noise = TRACKER_NOISE["rsu-lidar"]
    assert noise is not None and TRACKER_NOISE["none"] is None
    a = add_tracker_noise(clean, noise, np.random.default_rng(7))
    b = add_tracker_noise(clean, noise, np.random.default_rng(7))
    c = add_tracker_noise(clean, noise, np.random.default_rng(8))
    assert np.array_equal(a.table.x_m, b.table.x_m) and np.array_equal(a.table.vehicle_id, b.table.vehicle_id)
    assert len(a.table) != len(c.table) or not np.array_equal(a.table.x_m, c.table.x_m)
    # what the tracker reports is still a valid NGSIM file for the converter
    path = tmp_path / "trajectories.csv"
    write_trajectories(a.table, planned(), path, a.source_id)
    table = read_trajectories(path, progress=False)
    assert len(table) == len(a.table) and table.vehicle_count == np.unique(a.table.vehicle_id).size
    assert table.odd.missing_frames > 0  # the dropped bursts are gaps the reader handles


def test_unknown_profile_is_refused(tmp_path: Path) -> None:
    from yieldpred_ros.core.errors import ConfigError
    from yieldpred_ros.sumo.corridor import simulate_corridor

    with pytest.raises(ConfigError, match="--tracker-noise 'radar': expected one of none, ngsim"):
        simulate_corridor(tmp_path / "sim", minutes=1, tracker_noise="radar")


@pytest.mark.sumo
def test_simulate_writes_the_tracker_view_and_the_clean_truth(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from yieldpred_ros.cli import main
    from yieldpred_ros.sumo.corridor import TRUTH_FILE

    out = tmp_path / "sim"
    argv = [
        "simulate",
        "--out",
        str(out),
        "--minutes",
        "1",
        "--warmup-s",
        "60",
        "--seed",
        "3",
        "--no-progress",
    ]
    assert main([*argv, "--tracker-noise", "ngsim"]) == 0
    assert "tracker noise ngsim: " in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["drivers.csv", "map.yaml", "signals.csv", TRUTH_FILE, "trajectories.csv"]
    )
    noisy = read_trajectories(out / "trajectories.csv", progress=False)
    truth = read_trajectories(out / TRUTH_FILE, progress=False)
    assert len(truth) > 10_000 and 0.99 * len(truth) < len(noisy) < len(truth)  # 0.2 % dropped
    assert not np.allclose(np.sort(noisy.x_m)[:100], np.sort(truth.x_m)[:100])
    # the clean run of the same seed writes exactly the truth file, and no truth beside it
    truth_bytes = (out / TRUTH_FILE).read_bytes()
    assert main([*argv, "--overwrite"]) == 0
    files = ["drivers.csv", "map.yaml", "signals.csv", "trajectories.csv"]
    assert sorted(p.name for p in out.iterdir()) == files
    assert (out / "trajectories.csv").read_bytes() == truth_bytes
