"""`yieldpred convert` end to end: a bag on success; exit 1, a clear message, no bag on bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from ngsim_rows import T0_MS, scenario, vehicle_rows, write_signals, write_trajectories

from yieldpred_ros.cli import main
from yieldpred_ros.data.bagio import open_replay
from yieldpred_ros.data.mapfile import load_map
from yieldpred_ros.data.ngsim_schema import FT_PER_M


def _convert(t: Path, s: Path, m: Path, out: Path, *extra: str) -> int:
    argv = ["convert", "--trajectories", str(t), "--signals", str(s), "--map", str(m), "--out", str(out)]
    return main([*argv, "--no-progress", *extra])


def _no_bag(out: Path) -> bool:
    return not out.exists() and not out.with_name(out.name + ".partial").exists()


def test_converts_and_prints_a_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t, s, m = scenario(tmp_path)
    out = tmp_path / "bag"
    assert _convert(t, s, m, out) == 0
    text = capsys.readouterr().out
    assert "190 rows" in text and "3 vehicles" in text and "80 frames" in text and "odd rows   none" in text
    assert open_replay(out).frame_count == 80


def test_estimates_a_missing_stop_bar_and_writes_the_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t, s, m = scenario(tmp_path)
    m.write_text(m.read_text().replace("        stop_bar: [[0, 0], [36, 0]]\n", ""))
    out = tmp_path / "bag"
    assert _convert(t, s, m, out) == 1
    assert "stop_bar: missing" in capsys.readouterr().err and _no_bag(out)
    assert _convert(t, s, m, out, "--estimate-stop-bars") == 0
    completed = load_map(tmp_path / "bag.map.yaml")
    nb = completed.find(1, 2, 1)
    assert nb is not None
    # vehicle 2 stands with its front ~1 m short of the true bar (y = 0) during red
    assert nb.stop_bar[0][1] == pytest.approx(-1.0, abs=0.6)
    assert nb.heading_rad == pytest.approx(1.5708, abs=1e-3)
    assert open_replay(out).map.find(1, 2, 1) is not None
    assert "estimated at" in capsys.readouterr().out


def test_estimating_without_any_red_queue_fails_cleanly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t, s, m = scenario(tmp_path)
    m.write_text(m.read_text().replace("        stop_bar: [[-36, 60], [0, 60]]\n", ""))
    out = tmp_path / "bag"
    assert _convert(t, s, m, out, "--estimate-stop-bars") == 1
    err = capsys.readouterr().err
    assert "intersections[0].approaches[1].stop_bar: missing, and no vehicle" in err and _no_bag(out)
    assert not (tmp_path / "bag.map.yaml").exists()


def test_bad_trajectory_row_exits_1_without_a_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t, s, m = scenario(tmp_path)
    lines = t.read_text().splitlines()
    lines[7] = lines[7].replace(",2,12.000,", ",2,fast,", 1) if ",2,12.000," in lines[7] else "x" + lines[7]
    t.write_text("\n".join(lines) + "\n")
    out = tmp_path / "bag"
    assert _convert(t, s, m, out) == 1
    err = capsys.readouterr().err
    assert err.startswith("yieldpred convert: error: ") and "line 8" in err and "not a number" in err
    assert _no_bag(out)


def test_signal_for_unknown_intersection(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t, _, m = scenario(tmp_path)
    s = write_signals(tmp_path / "s.csv", [(0.0, 1, 2, 1, "G"), (1.0, 3, 2, 1, "G")])
    out = tmp_path / "bag"
    assert _convert(t, s, m, out) == 1
    assert "s.csv, line 3, column 'Int_ID': intersection 3 is not in the map" in capsys.readouterr().err
    assert _no_bag(out)


def test_signals_that_do_not_overlap_the_trajectories(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t, _, m = scenario(tmp_path)
    s = write_signals(tmp_path / "s.csv", [(-7 * 3600.0 - 10.0, 1, 2, 1, "G"), (-7 * 3600.0, 1, 2, 1, "R")])
    assert _convert(t, s, m, tmp_path / "bag") == 1
    assert "do not overlap" in capsys.readouterr().err


def test_unmapped_through_approach_is_refused_unless_allowed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t, s, m = scenario(tmp_path)
    rows = vehicle_rows(40, speeds_mps=[10.0] * 30, start_xy_m=(-30.0, 10 / FT_PER_M), direction=1)
    with t.open("a") as f:
        f.write(write_trajectories(tmp_path / "eb.csv", rows, header=False).read_text())
    out = tmp_path / "bag"
    assert _convert(t, s, m, out) == 1
    assert "no approach for intersection 1 direction 1 (EB)" in capsys.readouterr().err and _no_bag(out)
    assert _convert(t, s, m, out, "--allow-unmapped") == 0


def test_map_yaml_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t, s, m = scenario(tmp_path)
    m.write_text(m.read_text().replace("lanes: 3", "lanes: [3"))
    assert _convert(t, s, m, tmp_path / "bag") == 1
    err = capsys.readouterr().err
    assert "map.yaml, line 11: column 27: YAML syntax error" in err and "started at line 10, column 16" in err


def test_existing_output_needs_force(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t, s, m = scenario(tmp_path)
    out = tmp_path / "bag"
    out.mkdir()
    assert _convert(t, s, m, out) == 1
    assert "exists already; pass --force" in capsys.readouterr().err
    assert _convert(t, s, m, out, "--force") == 0
    assert open_replay(out).frame_count == 80


def test_empty_trajectory_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t, s, m = scenario(tmp_path)
    t.write_text("")
    assert _convert(t, s, m, tmp_path / "bag") == 1
    assert "trajectories.csv: empty file" in capsys.readouterr().err


def test_real_process_exit_code_and_help(tmp_path: Path, repo_root: Path) -> None:
    t, s, m = scenario(tmp_path)
    t.write_text(t.read_text().replace(f"{T0_MS + 500}", f"{T0_MS + 500}.5", 1))
    out = tmp_path / "bag"
    argv = [sys.executable, "-m", "yieldpred_ros.cli", "convert", "--trajectories", str(t)]
    argv += ["--signals", str(s), "--map", str(m), "--out", str(out), "--no-progress"]
    proc = subprocess.run(argv, cwd=repo_root, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 1
    assert "column 'Global_Time': expected an integer" in proc.stderr and _no_bag(out)
    helped = subprocess.run(
        [sys.executable, "-m", "yieldpred_ros.cli", "convert", "--help"],
        cwd=repo_root,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert helped.returncode == 0 and "--estimate-stop-bars" in helped.stdout and "MCAP" in helped.stdout
