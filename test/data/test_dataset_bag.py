"""load_dataset through a real replay bag equals dataset_from_frames on the same frames."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_dataset_scene import MAP, OFF, A, B, E, F, G, H, J, objects_at

from yieldpred_ros.core.errors import InputDataError
from yieldpred_ros.core.types import Intention, TrackedObjectFrame
from yieldpred_ros.data.bagio import write_replay
from yieldpred_ros.data.dataset import dataset_from_frames, load_dataset
from yieldpred_ros.data.signal_timing import read_signals

T0 = 1000.0  # data time of the scene's t = 0 [s]


def test_dataset_bag_round_trip_gives_the_same_episodes(tmp_path: Path) -> None:
    signals = tmp_path / "signals.csv"
    rows = [(T0 - 20.0, "G"), (T0 + 10.05, "Y"), (T0 + 13.55, "R"), (T0 + 40.05, "G")]
    signals.write_text("Global_Time,Int_ID,Direction,Movement,State\n"
                       + "".join(f"{round(t * 1000)},1,1,1,{s}\n" for t, s in rows))
    timeline = read_signals(signals, MAP)
    frames = [TrackedObjectFrame(T0 + k / 10.0, tuple(objects_at(k / 10.0))) for k in range(411)]
    write_replay(tmp_path / "bag", MAP, frames, timeline, progress=False)

    ds = load_dataset(tmp_path / "bag", progress=False)
    direct = dataset_from_frames(
        MAP, ((f, {1: timeline.snapshot(1, f.stamp_s)}) for f in frames)
    )
    assert ds.frames == 411 and ds.source == str(tmp_path / "bag")
    labels = {e.vehicle_id: e.label for e in ds.episodes}
    assert labels == {A: Intention.PASS, B: Intention.STOP, E: Intention.PASS,
                      F: Intention.STOP, G: Intention.STOP}
    assert labels == {e.vehicle_id: e.label for e in direct.episodes}
    for got, want in zip(ds.episodes, direct.episodes, strict=True):
        assert got.yellow_start_s == pytest.approx(T0 + 10.05, abs=1e-6)
        assert got.yellow_end_s == pytest.approx(want.yellow_end_s, abs=1e-6)
        assert got.distance_at_yellow_end_m == pytest.approx(want.distance_at_yellow_end_m, abs=1e-6)
    assert ds.discarded == direct.discarded
    assert {tr.vehicle_id for tr in ds.tracks}.isdisjoint({H, OFF, J})


def test_dataset_bag_missing_path_names_it(tmp_path: Path) -> None:
    with pytest.raises(InputDataError, match="no such bag"):
        load_dataset(tmp_path / "nope", progress=False)
