"""Hand-made NGSIM inputs for the converter tests: SI kinematics in, published US-unit rows out.

Not a test module (no ``test_`` prefix); the test files import it by name (pytest puts their
directory on sys.path, there are no packages under test/).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from yieldpred_ros.data.ngsim_schema import FT_PER_M, TRAJECTORY_COLUMNS

T0_MS = 1_118_846_980_000  # 2005-06-15 14:49:40 UTC: a Lankershim-like epoch
NOMINAL = {1: (1.0, 0.0), 2: (0.0, 1.0), 3: (-1.0, 0.0), 4: (0.0, -1.0)}


def vehicle_rows(
    vehicle_id: int,
    *,
    speeds_mps: Sequence[float],
    start_xy_m: tuple[float, float],
    direction: int = 2,
    movement: int = 1,
    first_frame: int = 1,
    length_m: float = 4.5,
    width_m: float = 1.8,
    v_class: int = 2,
    lane: int = 2,
    int_id: int = 1,
) -> list[dict[str, float | str]]:
    """One vehicle driving straight along ``direction``'s axis; front-centre positions in feet."""
    ux, uy = NOMINAL[direction]
    x, y = start_xy_m
    rows: list[dict[str, float | str]] = []
    n = len(speeds_mps)
    for k, v in enumerate(speeds_mps):
        a = (speeds_mps[min(k + 1, n - 1)] - speeds_mps[max(k - 1, 0)]) / (0.2 if 0 < k < n - 1 else 0.1)
        frame = first_frame + k
        rows.append(
            {
                "Vehicle_ID": vehicle_id,
                "Frame_ID": frame,
                "Total_Frames": n,
                "Global_Time": T0_MS + 100 * (frame - 1),
                "Local_X": x * FT_PER_M,
                "Local_Y": y * FT_PER_M,
                "Global_X": 6_451_000.0 + x * FT_PER_M,
                "Global_Y": 1_873_000.0 + y * FT_PER_M,
                "v_length": length_m * FT_PER_M,
                "v_Width": width_m * FT_PER_M,
                "v_Class": v_class,
                "v_Vel": v * FT_PER_M,
                "v_Acc": a * FT_PER_M,
                "Lane_ID": lane,
                "O_Zone": 101,
                "D_Zone": 201,
                "Int_ID": int_id,
                "Section_ID": 0,
                "Direction": direction,
                "Movement": movement,
                "Preceding": 0,
                "Following": 0,
                "Space_Headway": 0.0,
                "Time_Headway": 0.0,
            }
        )
        x += ux * v * 0.1
        y += uy * v * 0.1
    return rows


def stopping_speeds(v0: float, stop_after_s: float, total_s: float) -> list[float]:
    """Constant deceleration from v0 to rest over ``stop_after_s``, then standing."""
    n = round(total_s / 0.1)
    decel = v0 / stop_after_s
    return [max(0.0, v0 - decel * 0.1 * k) for k in range(n)]


def format_cell(value: float | str) -> str:
    if isinstance(value, str):
        return value
    if float(value).is_integer() and abs(value) < 1e15:
        return str(int(value))
    return f"{value:.3f}"


def write_trajectories(
    path: Path, rows: Sequence[dict[str, float | str]], *, header: bool = True, whitespace: bool = False
) -> Path:
    sep = "   " if whitespace else ","
    lines = [sep.join(TRAJECTORY_COLUMNS)] if header else []
    lines += [sep.join(format_cell(r[c]) for c in TRAJECTORY_COLUMNS) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_signals(path: Path, rows: Sequence[tuple[float, int, int, int, str]]) -> Path:
    """rows: (t_s after T0, Int_ID, Direction, Movement, State)."""
    lines = ["Global_Time,Int_ID,Direction,Movement,State"]
    lines += [f"{T0_MS + round(t * 1000)},{i},{d},{m},{s}" for t, i, d, m, s in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


#: A map with one intersection: NB stop bar at y = 0 ft, SB at y = 60 ft, 3 lanes of 12 ft.
MAP_YAML = """\
units: feet
speed_limit_mph: 35
frame: local
intersections:
  - id: 1
    approaches:
      - direction: 2
        movement: 1
        stop_bar: [[0, 0], [36, 0]]
        lanes: 3
        upstream_length_ft: 400
      - direction: 4
        movement: 1
        stop_bar: [[-36, 60], [0, 60]]
        speed_limit_mph: 30
"""


def scenario(tmp_path: Path) -> tuple[Path, Path, Path]:
    """Three vehicles over 8 s at one intersection: NB passes, NB stops at the bar on red, SB."""
    ft = 1.0 / FT_PER_M
    rows = vehicle_rows(1, speeds_mps=[12.0] * 60, start_xy_m=(18 * ft, -60.0))
    rows += vehicle_rows(
        2,
        speeds_mps=stopping_speeds(10.0, 5.0, 8.0),
        start_xy_m=(6 * ft, -26.5),
        lane=1,
        first_frame=1,
    )
    rows += vehicle_rows(
        3, speeds_mps=[11.0] * 50, start_xy_m=(-18 * ft, 80.0), direction=4, lane=2, first_frame=11, v_class=3
    )
    t = write_trajectories(tmp_path / "trajectories.csv", rows)
    s = write_signals(
        tmp_path / "signals.csv",
        [
            (0.0, 1, 2, 1, "G"),
            (2.0, 1, 2, 1, "Y"),
            (5.5, 1, 2, 1, "R"),
            (0.0, 1, 4, 1, "G"),
            (2.0, 1, 4, 1, "Y"),
            (5.5, 1, 4, 1, "R"),
        ],
    )
    m = tmp_path / "map.yaml"
    m.write_text(MAP_YAML)
    return t, s, m


def approx_equal(a: float, b: float, tol: float = 1e-6) -> bool:
    return math.isclose(a, b, rel_tol=0.0, abs_tol=tol) or (math.isnan(a) and math.isnan(b))
