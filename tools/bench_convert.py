#!/usr/bin/env python3
"""Benchmark `yieldpred convert` on a full-Lankershim-sized input (1.6 M rows by default).

Synthesises an NGSIM-schema CSV (vehicles travelling north and south through one fixed-time
signalised intersection, queueing at red, ~90 vehicles per frame over 30 min like the real
file), its signal timing and map, then runs the conversion in a child process and reports its
wall time and peak RSS (``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss``).

    .venv/bin/python tools/bench_convert.py [--rows 1600000] [--workdir DIR] [--keep]
"""

from __future__ import annotations

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from yieldpred_ros.data.ngsim_schema import FT_PER_M, TRAJECTORY_COLUMNS  # noqa: E402

T0_MS = 1_118_846_980_000
CYCLE_S, GREEN_S, YELLOW_S = 80.0, 40.0, 3.5
STOP_BAR_NB_M, STOP_BAR_SB_M = 0.0, 30.0


def _signal_red(t_s: np.ndarray) -> np.ndarray:
    return np.asarray(np.mod(t_s, CYCLE_S) >= GREEN_S + YELLOW_S)


def synthesise(path: Path, rows: int, seed: int = 1) -> tuple[int, float]:
    """Write ``rows`` NGSIM rows; return (vehicles, duration_s)."""
    rng = np.random.default_rng(seed)
    frames_per_vehicle = 900  # 90 s on camera, as on Lankershim's ~500 m
    vehicles = max(1, rows // frames_per_vehicle)
    duration_s = 1800.0
    depart = np.sort(rng.uniform(0.0, duration_s - frames_per_vehicle / 10.0, vehicles))
    chunks = []
    for k in range(vehicles):
        n = frames_per_vehicle if k < vehicles - 1 else rows - frames_per_vehicle * (vehicles - 1)
        nb = k % 2 == 0
        lane = int(rng.integers(1, 4))
        v_free = rng.uniform(10.0, 15.0)
        t = depart[k] + 0.1 * np.arange(n)
        s = np.empty(n)
        v = np.empty(n)
        pos, bar = -250.0, 0.0  # along-road, bar at 0
        red = _signal_red(t).tolist()
        for i in range(n):
            gap = bar - pos
            stop = red[i] and 0.0 < gap < 60.0
            speed = 0.0 if stop and gap < 2.0 else (min(v_free, max(gap, 0.0) / 3.0) if stop else v_free)
            v[i], s[i] = speed, pos
            pos += speed * 0.1
        a = np.gradient(v, 0.1)
        lat = (lane - 0.5) * 3.6
        if nb:
            x, y, direction = np.full(n, lat), STOP_BAR_NB_M + s, 2
        else:
            x, y, direction = np.full(n, -lat), STOP_BAR_SB_M - s, 4
        frame = np.round(t * 10).astype(np.int64) + 1
        cols = {
            "Vehicle_ID": np.full(n, k + 1),
            "Frame_ID": frame,
            "Total_Frames": np.full(n, n),
            "Global_Time": T0_MS + (frame - 1) * 100,
            "Local_X": x * FT_PER_M,
            "Local_Y": y * FT_PER_M,
            "Global_X": 6_451_000 + x * FT_PER_M,
            "Global_Y": 1_873_000 + y * FT_PER_M,
            "v_length": np.full(n, 15.0),
            "v_Width": np.full(n, 6.0),
            "v_Class": np.full(n, 2),
            "v_Vel": v * FT_PER_M,
            "v_Acc": a * FT_PER_M,
            "Lane_ID": np.full(n, lane),
            "O_Zone": np.full(n, 101),
            "D_Zone": np.full(n, 201),
            "Int_ID": np.where(np.abs(s) < 15.0, 1, 0),
            "Section_ID": np.where(np.abs(s) < 15.0, 0, 1),
            "Direction": np.full(n, direction),
            "Movement": np.full(n, 1),
            "Preceding": np.zeros(n),
            "Following": np.zeros(n),
            "Space_Headway": np.zeros(n),
            "Time_Headway": np.zeros(n),
        }
        chunks.append(np.column_stack([cols[c] for c in TRAJECTORY_COLUMNS]))
    table = np.concatenate(chunks)
    fmt = ["%d"] * 4 + ["%.3f"] * 6 + ["%d"] + ["%.3f"] * 2 + ["%d"] * 9 + ["%.2f"] * 2
    np.savetxt(path, table, fmt=fmt, delimiter=",", header=",".join(TRAJECTORY_COLUMNS), comments="")
    return vehicles, duration_s


def write_signals_and_map(workdir: Path) -> tuple[Path, Path]:
    lines = ["Global_Time,Int_ID,Direction,Movement,State"]
    for c in range(int(1800 / CYCLE_S) + 2):
        base = c * CYCLE_S
        for offset, state in ((0.0, "G"), (GREEN_S, "Y"), (GREEN_S + YELLOW_S, "R")):
            for d in (2, 4):
                lines.append(f"{T0_MS + round((base + offset) * 1000)},1,{d},1,{state}")
    sig = workdir / "signals.csv"
    sig.write_text("\n".join(lines) + "\n")
    bar_sb = STOP_BAR_SB_M * FT_PER_M
    m = workdir / "map.yaml"
    m.write_text(
        "units: feet\nspeed_limit_mph: 35\nframe: local\nintersections:\n  - id: 1\n    approaches:\n"
        "      - {direction: 2, movement: 1, stop_bar: [[0, 0], [36, 0]]}\n"
        f"      - {{direction: 4, movement: 1, stop_bar: [[-36, {bar_sb:.3f}], [0, {bar_sb:.3f}]]}}\n"
    )
    return sig, m


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--rows", type=int, default=1_600_000, help="trajectory rows to synthesise")
    parser.add_argument("--workdir", type=Path, default=None, help="where to write (default: a temp dir)")
    parser.add_argument("--keep", action="store_true", help="keep the inputs and the bag")
    args = parser.parse_args()
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="yieldpred_bench_"))
    workdir.mkdir(parents=True, exist_ok=True)
    try:
        traj = workdir / "trajectories.csv"
        t = time.monotonic()
        vehicles, _ = synthesise(traj, args.rows)
        sig, m = write_signals_and_map(workdir)
        print(
            f"synthesised {args.rows} rows, {vehicles} vehicles, {traj.stat().st_size / 1e6:.0f} MB "
            f"in {time.monotonic() - t:.1f} s"
        )
        out = workdir / "bag"
        shutil.rmtree(out, ignore_errors=True)
        argv = [sys.executable, "-m", "yieldpred_ros.cli", "convert", "--trajectories", str(traj)]
        argv += ["--signals", str(sig), "--map", str(m), "--out", str(out), "--no-progress"]
        t = time.monotonic()
        proc = subprocess.run(argv, cwd=REPO, check=False, capture_output=True, text=True)
        wall = time.monotonic() - t
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
        print(proc.stdout.rstrip())
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return proc.returncode
        print(f"BENCH rows={args.rows} wall_s={wall:.1f} peak_rss_mb={peak_mb:.0f}")
    finally:
        if not args.keep:
            shutil.rmtree(workdir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
