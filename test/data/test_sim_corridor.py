"""`yieldpred simulate`: a real (short) SUMO run and the NGSIM-shaped files it writes."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
import yaml

from yieldpred_ros.cli import main
from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.data.ngsim_schema import M_PER_FT, SIGNAL_COLUMNS, TRAJECTORY_COLUMNS
from yieldpred_ros.sumo.corridor import SimulationSummary, simulate_corridor

pytestmark = pytest.mark.sumo

MINUTES = 3.0
SEED = 5
COL = {c: i for i, c in enumerate(TRAJECTORY_COLUMNS)}


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, SimulationSummary]:
    out = tmp_path_factory.mktemp("sim") / "corridor"
    return out, simulate_corridor(out, minutes=MINUTES, seed=SEED)


@pytest.fixture(scope="module")
def rows(run: tuple[Path, SimulationSummary]) -> np.ndarray:
    return np.loadtxt(run[0] / "trajectories.csv", delimiter=",", skiprows=1)


@pytest.fixture(scope="module")
def signals(run: tuple[Path, SimulationSummary]) -> list[tuple[int, int, int, int, str]]:
    lines = (run[0] / "signals.csv").read_text().splitlines()
    assert lines[0] == ",".join(SIGNAL_COLUMNS)
    out = []
    for line in lines[1:]:
        t, k, d, m, s = line.split(",")
        out.append((int(t), int(k), int(d), int(m), s))
    return out


@pytest.fixture(scope="module")
def bars(run: tuple[Path, SimulationSummary]) -> dict[tuple[int, int], list[list[float]]]:
    doc = yaml.safe_load((run[0] / "map.yaml").read_text())
    return {(i["id"], a["direction"]): a["stop_bar"] for i in doc["intersections"] for a in i["approaches"]}


def test_sim_writes_exactly_its_files_and_no_temp_leftovers(
    run: tuple[Path, SimulationSummary],
) -> None:
    out, summary = run
    files = ["drivers.csv", "map.yaml", "signals.csv", "trajectories.csv"]
    assert sorted(p.name for p in out.iterdir()) == files
    assert [p.name for p in out.parent.iterdir()] == [out.name]
    assert summary.rows > 10_000 and summary.vehicles > 100
    assert summary.episodes > 5 and summary.stops > 0 and summary.passes > 0
    assert 0.5 < summary.naive_point_accuracy < 1.0


def test_sim_trajectory_header_and_units(run: tuple[Path, SimulationSummary], rows: np.ndarray) -> None:
    header = (run[0] / "trajectories.csv").open().readline().strip().split(",")
    assert tuple(header) == TRAJECTORY_COLUMNS
    assert rows[:, COL["v_Vel"]].max() < 70.0
    assert rows[:, COL["v_Vel"]].min() >= 0.0
    span = rows[:, COL["Local_Y"]].max() - rows[:, COL["Local_Y"]].min()
    assert 1600.0 < span < 2000.0
    assert set(np.unique(rows[:, COL["v_Class"]])) <= {1.0, 2.0, 3.0}
    assert 3.0 in rows[:, COL["v_Class"]]  # trucks present
    assert set(np.unique(rows[:, COL["Direction"]])) == {1.0, 2.0, 3.0, 4.0}
    assert set(np.unique(rows[:, COL["Int_ID"]])) == {0.0, 1.0, 2.0, 3.0, 4.0}
    # northbound travel is +Local_Y and northbound lanes lie east of the centre line
    nb = (rows[:, COL["Direction"]] == 2) & (rows[:, COL["Int_ID"]] == 0) & (rows[:, COL["Section_ID"]] > 0)
    assert (rows[nb, COL["Local_X"]] > 0).all()
    lane = rows[nb, COL["Lane_ID"]]
    x = rows[nb, COL["Local_X"]]
    assert x[lane == 1].mean() < x[lane == 3].mean()  # lane 1 is the leftmost (west for NB)


def test_sim_frames_and_global_time_consistent(rows: np.ndarray) -> None:
    vid, frame = rows[:, COL["Vehicle_ID"]], rows[:, COL["Frame_ID"]]
    assert (np.lexsort((frame, vid)) == np.arange(len(rows))).all()
    assert (rows[:, COL["Global_Time"]] == 1118846980000 + (frame - 1) * 100).all()
    assert frame.min() == 1 and frame.max() == MINUTES * 600
    same = vid[1:] == vid[:-1]
    assert (np.diff(frame)[same] == 1).all()
    _, first, counts = np.unique(vid, return_index=True, return_counts=True)
    assert (rows[first, COL["Total_Frames"]] == counts).all()


def test_sim_preceding_is_same_lane_and_ahead(rows: np.ndarray) -> None:
    key = rows[:, COL["Vehicle_ID"]] * 1e6 + rows[:, COL["Frame_ID"]]
    has = (rows[:, COL["Preceding"]] > 0) & (rows[:, COL["Int_ID"]] == 0) & (rows[:, COL["Section_ID"]] > 0)
    mine = rows[has]
    leader_key = mine[:, COL["Preceding"]] * 1e6 + mine[:, COL["Frame_ID"]]
    pos = np.searchsorted(key, leader_key)
    assert (key[pos] == leader_key).all()
    lead = rows[pos]
    assert mine.shape[0] > 1000
    on_link = lead[:, COL["Int_ID"]] == 0
    assert (lead[on_link, COL["Lane_ID"]] == mine[on_link, COL["Lane_ID"]]).all()
    assert (lead[:, COL["Direction"]] == mine[:, COL["Direction"]]).all()
    sign = np.where(mine[:, COL["Direction"]] == 2, 1.0, -1.0)
    ahead = (lead[:, COL["Local_Y"]] - mine[:, COL["Local_Y"]]) * sign
    assert (ahead > 0).all()
    np.testing.assert_allclose(ahead, mine[:, COL["Space_Headway"]], atol=0.02)
    # the follower of my leader is me
    assert (lead[:, COL["Following"]] == mine[:, COL["Vehicle_ID"]]).all()
    stopped = mine[:, COL["v_Vel"]] < 0.1 / M_PER_FT
    assert (mine[stopped, COL["Time_Headway"]] == 9999.99).all()


def test_sim_signals_yellow_and_all_red(signals: list[tuple[int, int, int, int, str]]) -> None:
    t0 = signals[0][0]
    first = {(k, d, m): s for t, k, d, m, s in signals if t == t0}
    assert {(k, d, 1) for k in (1, 2, 3, 4) for d in (1, 2, 3, 4)} <= set(first)
    by_group: dict[tuple[int, int, int], list[tuple[int, str]]] = {}
    for t, k, d, m, s in signals:
        by_group.setdefault((k, d, m), []).append((t, s))
    yellows = 0
    for (k, d, m), seq in by_group.items():
        for (ta, a), (tb, b) in itertools.pairwise(seq):
            assert a != b
            if a == "Y":
                assert b == "R"
                assert 3000 <= tb - ta <= 4000, (k, d, m, ta, tb)
                yellows += 1
                if m == 1 and d in (2, 4):
                    # the cross street gets green after an all-red of 1-2 s
                    cross = [t for t, s in by_group[(k, 1, 1)] if s == "G" and t > tb]
                    if cross:
                        assert 1000 <= cross[0] - tb <= 2000
    assert yellows >= 20


def test_sim_stop_bars_are_where_queues_stop(
    rows: np.ndarray,
    signals: list[tuple[int, int, int, int, str]],
    bars: dict[tuple[int, int], list[list[float]]],
) -> None:
    assert len(bars) == 16
    t0 = signals[0][0]
    n_frames = int(rows[:, COL["Frame_ID"]].max())
    heads = []
    for k in (1, 2, 3, 4):
        for d, section in ((2, k), (4, k + 1)):
            (xl, y_bar), (xr, y_bar2) = bars[(k, d)]
            assert y_bar == y_bar2 and (xr > xl) == (d == 2)
            sign = 1.0 if d == 2 else -1.0
            red = np.zeros(n_frames + 2, dtype=bool)
            for t, kk, dd, m, state in signals:
                if (kk, dd, m) == (k, d, 1):
                    red[(t - t0) // 100 + 1 :] = state == "R"
            on = (
                (rows[:, COL["Direction"]] == d)
                & (rows[:, COL["Section_ID"]] == section)
                & (rows[:, COL["Int_ID"]] == 0)
                & (rows[:, COL["v_Vel"]] < 0.1 / M_PER_FT)
                & red[rows[:, COL["Frame_ID"]].astype(int)]
            )
            sel = rows[on]
            dist_m = (sel[:, COL["Local_Y"]] - y_bar) * sign * M_PER_FT
            # first in queue: the stopped vehicle closest to the bar in each lane at each frame
            group = sel[:, COL["Frame_ID"]] * 10 + sel[:, COL["Lane_ID"]]
            order = np.lexsort((-dist_m, group))
            first = order[np.r_[True, group[order][1:] != group[order][:-1]]]
            heads.append(dist_m[first][dist_m[first] > -15.0])
    dist = np.concatenate(heads)
    assert dist.size > 100
    # SUMO stops ~1 m before the line; a rare head of queue is still closing up at the frame
    assert (dist <= 0.5).all(), dist.max()
    assert np.mean(dist >= -3.0) > 0.95, np.percentile(dist, [1, 5, 50])
    assert -1.5 < np.median(dist) < 0.0


def test_sim_map_loads_with_the_converter(run: tuple[Path, SimulationSummary]) -> None:
    from yieldpred_ros.data.mapfile import load_map
    from yieldpred_ros.data.ngsim import check_map_covers, read_trajectories

    imap = load_map(run[0] / "map.yaml")
    assert len(imap.approaches) == 16
    nb1 = imap.find(1, 2, 1)
    assert nb1 is not None and abs(nb1.heading_rad - np.pi / 2) < 1e-6
    table = read_trajectories(run[0] / "trajectories.csv")
    check_map_covers(table, imap, str(run[0] / "map.yaml"))


def test_sim_same_seed_same_bytes(run: tuple[Path, SimulationSummary], tmp_path: Path) -> None:
    again = simulate_corridor(tmp_path / "again", minutes=MINUTES, seed=SEED)
    for name in ("trajectories.csv", "signals.csv", "map.yaml"):
        assert (run[0] / name).read_bytes() == (again.out_dir / name).read_bytes(), name


def test_sim_cli_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "--minutes" in text and "--seed" in text and "--demand-vph" in text


def test_sim_cli_runs_and_refuses_to_overwrite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    assert main(["simulate", "--out", str(out), "--minutes", "0.5", "--no-progress", "--warmup-s", "60"]) == 0
    assert "yellow episodes" in capsys.readouterr().out
    assert main(["simulate", "--out", str(out), "--minutes", "0.5", "--no-progress"]) == 1
    assert "--force" in capsys.readouterr().err


@pytest.mark.parametrize("minutes", [0.0, -3.0, float("nan")])
def test_sim_rejects_non_positive_minutes(tmp_path: Path, minutes: float) -> None:
    with pytest.raises(ConfigError, match="--minutes must be a positive"):
        simulate_corridor(tmp_path / "x", minutes=minutes, seed=1)
    assert not (tmp_path / "x").exists()


def test_sim_rejects_bad_seed(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="--seed must be in"):
        simulate_corridor(tmp_path / "x", minutes=1, seed=-1)


def test_sim_rejects_bad_demand(tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        main(["simulate", "--out", str(tmp_path / "x"), "--demand-vph", "abc"])
    assert main(["simulate", "--out", str(tmp_path / "x"), "--demand-vph", "0", "--no-progress"]) == 1


def test_sim_rejects_out_that_is_a_file(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match="is not a directory"):
        simulate_corridor(f, minutes=1, seed=1)


def test_sim_rejects_bad_warmup(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--out", str(tmp_path / "x"), "--warmup-s", "-5"]) == 1
    assert "--warmup-s must be in" in capsys.readouterr().err


def test_sim_conversion_is_causal(run: tuple[Path, SimulationSummary], tmp_path: Path) -> None:
    """Converting the simulated file and the same file cut at T gives identical tracked
    objects up to T: no state carries positions from after its stamp (heading included)."""
    from yieldpred_ros.data.mapfile import load_map
    from yieldpred_ros.data.ngsim import read_trajectories, tracked_frames

    imap = load_map(run[0] / "map.yaml")
    lines = (run[0] / "trajectories.csv").read_text().splitlines(keepends=True)
    t_col = COL["Global_Time"]
    times = sorted({int(float(r.split(",")[t_col])) for r in lines[1:]})
    t_cut = times[len(times) // 2]
    cut = tmp_path / "cut.csv"
    cut.write_text(lines[0] + "".join(r for r in lines[1:] if int(float(r.split(",")[t_col])) <= t_cut))

    def objects(path: Path) -> list[tuple[float, tuple[object, ...]]]:
        frames = tracked_frames(read_trajectories(path), imap)
        return [(f.stamp_s, f.objects) for f in frames if f.stamp_s * 1000 <= t_cut]

    full, part = objects(run[0] / "trajectories.csv"), objects(cut)
    assert len(full) == len(part) > 100
    assert sum(len(o) for _, o in part) > 1000
    assert full == part


def test_sim_other_corridor_has_its_own_geometry_and_timing(tmp_path: Path) -> None:
    """``--corridor other``: five intersections, two arterial lanes, a 30 mph limit and its own
    yellows, so a model trained on the default corridor can be checked on one it never saw."""
    from yieldpred_ros.data.mapfile import load_map
    from yieldpred_ros.sumo.corridor import corridor_config

    out = tmp_path / "other"
    assert main(["simulate", "--corridor", "other", "--out", str(out), "--minutes", "0.5",
                 "--warmup-s", "60", "--no-progress"]) == 0  # fmt: skip
    imap = load_map(out / "map.yaml")
    assert {a.intersection_id for a in imap.approaches} == {1, 2, 3, 4, 5}
    arterial = [a for a in imap.approaches if a.direction in (2, 4)]  # NB, SB
    assert arterial and all(abs(a.speed_limit_mps - 30.0 * 0.44704) < 1e-6 for a in arterial)
    rows = [r.split(",") for r in (out / "trajectories.csv").read_text().splitlines()[1:]]
    link_lanes = {int(r[13]) for r in rows if int(r[17]) > 0}  # Lane_ID on arterial links
    assert link_lanes == {1, 2}
    yellows = {p.yellow_s for p in corridor_config("other").layout.plans}
    assert yellows.isdisjoint({p.yellow_s for p in corridor_config("lankershim").layout.plans})
    with pytest.raises(ConfigError, match="--corridor"):
        corridor_config("peachtree")


def test_sim_drivers_csv_holds_every_recorded_vehicle_and_the_hidden_red_runners(
    run: tuple[Path, SimulationSummary],
) -> None:
    """drivers.csv: one row per planned vehicle with what SUMO was told; red runners (the
    jmDriveAfterRedTime attribute no tracker sees) only in the aggressive class."""
    import csv

    from yieldpred_ros.sumo.demand import DRIVER_COLUMNS

    out, _ = run
    with open(out / "drivers.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames or ()) == DRIVER_COLUMNS
        rows = {int(r["Vehicle_ID"]): r for r in reader}
    with open(out / "trajectories.csv", newline="") as f:
        recorded = {int(r["Vehicle_ID"]) for r in csv.DictReader(f)}
    assert recorded and recorded <= set(rows)
    runners = [r for r in rows.values() if r["red_runner"] == "1"]
    assert runners and {r["driver_class"] for r in runners} == {"aggressive"}
    assert all(0.2 <= float(r["drive_after_red_s"]) <= 1.0 for r in runners)
    assert all(r["drive_after_red_s"] == "" for r in rows.values() if r["red_runner"] == "0")
    assert {r["driver_class"] for r in rows.values()} == {"cautious", "normal", "aggressive"}
    aggressive = [r for r in rows.values() if r["driver_class"] == "aggressive"]
    assert 0.3 < len(runners) / len(aggressive) < 0.7  # red_runner_share 0.5
