"""Signal timing CSV -> SPaT snapshots; bad rows name line and column."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from ngsim_rows import MAP_YAML, T0_MS, write_signals

from yieldpred_ros.core.errors import InputDataError
from yieldpred_ros.core.types import PhaseState
from yieldpred_ros.data.mapfile import load_map, load_map_spec
from yieldpred_ros.data.signal_timing import read_signals

T0 = T0_MS / 1000.0


@pytest.fixture
def map_path(tmp_path: Path) -> Path:
    p = tmp_path / "map.yaml"
    p.write_text(MAP_YAML)
    return p


def test_snapshot_phase_elapsed_and_time_to_end(tmp_path: Path, map_path: Path) -> None:
    s = write_signals(
        tmp_path / "s.csv",
        [(0.0, 1, 2, 1, "G"), (20.0, 1, 2, 1, "Y"), (23.5, 1, 2, 1, "R"), (10.0, 1, 4, 1, "R")],
    )
    tl = read_signals(s, load_map(map_path))
    snap = tl.snapshot(1, T0 + 21.0)
    assert snap.intersection_id == 1 and snap.stamp_s == T0 + 21.0
    nb = snap.movement(21)
    assert nb is not None
    assert nb.phase == PhaseState.PROTECTED_CLEARANCE
    assert nb.time_since_phase_start_s == pytest.approx(1.0)
    assert nb.likely_time_to_end_s == pytest.approx(2.5)
    assert nb.min_time_to_end_s == pytest.approx(2.5)
    sb = snap.movement(41)
    assert sb is not None and sb.phase == PhaseState.STOP_AND_REMAIN
    assert math.isnan(sb.likely_time_to_end_s)  # last phase: end unknown
    early = tl.snapshot(1, T0 + 5.0).movement(41)
    assert early is not None and early.phase == PhaseState.UNAVAILABLE
    assert math.isnan(early.time_since_phase_start_s)
    # exactly at the change instant the new phase holds
    at = tl.snapshot(1, T0 + 20.0).movement(21)
    assert at is not None and at.phase.is_yellow and at.time_since_phase_start_s == pytest.approx(0.0)
    np.testing.assert_allclose(tl.change_times(), T0 + np.array([0.0, 10.0, 20.0, 23.5]))
    phases = tl.phases(1, 21)
    assert [p.state for p in phases] == [
        PhaseState.PROTECTED_MOVEMENT_ALLOWED,
        PhaseState.PROTECTED_CLEARANCE,
        PhaseState.STOP_AND_REMAIN,
    ]
    got = tl.phase_at(1, 21, T0 + np.array([-1.0, 1.0, 21.0, 30.0]))
    assert got.tolist() == [0, 6, 8, 3]


def test_rows_in_any_order_and_repeated_states_are_merged(tmp_path: Path, map_path: Path) -> None:
    s = write_signals(
        tmp_path / "s.csv",
        [(20.0, 1, 2, 1, "Y"), (0.0, 1, 2, 1, "G"), (10.0, 1, 2, 1, "G"), (23.5, 1, 2, 1, "R")],
    )
    tl = read_signals(s, load_map(map_path))
    assert tl.redundant_rows == 1
    g = tl.snapshot(1, T0 + 15.0).movement(21)
    assert g is not None and g.time_since_phase_start_s == pytest.approx(15.0)


def test_map_groups_without_rows_are_unavailable(tmp_path: Path, map_path: Path) -> None:
    s = write_signals(tmp_path / "s.csv", [(0.0, 1, 2, 1, "G")])
    snap = read_signals(s, load_map_spec(map_path)).snapshot(1, T0 + 1.0)
    assert [m.signal_group for m in snap.movements] == [21, 41]
    sb = snap.movement(41)
    assert sb is not None and sb.phase == PhaseState.UNAVAILABLE


def test_intersection_not_in_the_map(tmp_path: Path, map_path: Path) -> None:
    s = write_signals(tmp_path / "s.csv", [(0.0, 1, 2, 1, "G"), (0.0, 7, 2, 1, "G")])
    with pytest.raises(
        InputDataError, match=r"s\.csv, line 3, column 'Int_ID': intersection 7 is not in the map"
    ):
        read_signals(s, load_map(map_path))


def test_unknown_state_letter(tmp_path: Path, map_path: Path) -> None:
    s = write_signals(tmp_path / "s.csv", [(0.0, 1, 2, 1, "G"), (5.0, 1, 2, 1, "F")])
    with pytest.raises(InputDataError, match=r"line 3, column 'State': unknown signal state 'F'"):
        read_signals(s, load_map(map_path))


def test_empty_signal_file(tmp_path: Path, map_path: Path) -> None:
    s = tmp_path / "s.csv"
    s.write_text("")
    with pytest.raises(InputDataError, match=r"s\.csv: empty file"):
        read_signals(s, load_map(map_path))


def test_header_only_signal_file(tmp_path: Path, map_path: Path) -> None:
    s = write_signals(tmp_path / "s.csv", [])
    with pytest.raises(InputDataError, match=r"no signal rows after the header"):
        read_signals(s, load_map(map_path))


def test_missing_signal_column(tmp_path: Path, map_path: Path) -> None:
    s = tmp_path / "s.csv"
    s.write_text("Global_Time,Int_ID,Direction,State\n1,1,2,G\n")
    with pytest.raises(InputDataError, match=r"line 1: missing column\(s\) Movement"):
        read_signals(s, load_map(map_path))


def test_non_numeric_signal_time(tmp_path: Path, map_path: Path) -> None:
    s = tmp_path / "s.csv"
    s.write_text("Global_Time,Int_ID,Direction,Movement,State\n08:30:01,1,2,1,G\n")
    with pytest.raises(InputDataError, match=r"line 2, column 'Global_Time': not a number: '08:30:01'"):
        read_signals(s, load_map(map_path))


def test_conflicting_states_at_one_instant(tmp_path: Path, map_path: Path) -> None:
    s = write_signals(tmp_path / "s.csv", [(0.0, 1, 2, 1, "G"), (0.0, 1, 2, 1, "R")])
    with pytest.raises(
        InputDataError, match=r"line 3: signal group 21 of intersection 1 changes to both G \(line 2\) and R"
    ):
        read_signals(s, load_map(map_path))


def test_bad_movement_code(tmp_path: Path, map_path: Path) -> None:
    s = write_signals(tmp_path / "s.csv", [(0.0, 1, 2, 4, "G")])
    with pytest.raises(InputDataError, match=r"line 2, column 'Movement': 4 is not a Movement code"):
        read_signals(s, load_map(map_path))
