"""build_tracks / TrackBuilder: grouping, gap splits, duplicate frames, both input forms, speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from yieldpred_ros.core.association import ApproachAssociator, Association
from yieldpred_ros.core.episodes import TrackBuilder, build_tracks, tracks_by_key
from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.geometry import Approach, IntersectionMap
from yieldpred_ros.core.tracks import FLOAT_COLUMNS, INT_COLUMNS
from yieldpred_ros.core.types import (
    ApproachState,
    Direction,
    Movement,
    PhaseState,
    TrackedObject,
    TrackedObjectFrame,
)

MAP = IntersectionMap((
    Approach(1, Direction.EB, Movement.THROUGH, ((0.0, 5.4), (0.0, -5.4)), 15.6),
    Approach(2, Direction.EB, Movement.THROUGH, ((150.0, 5.4), (150.0, -5.4)), 15.6),
))


def frame(t: float, *positions: tuple[int, float]) -> TrackedObjectFrame:
    return TrackedObjectFrame(t, tuple(TrackedObject(i, x, 0.0, 0.0, 10.0, 0.0, 4.0, 1.8)
                                       for i, x in positions))


def stamps(lo: float, hi: float) -> list[float]:
    return [round(lo + 0.1 * k, 6) for k in range(round((hi - lo) / 0.1) + 1)]


def test_episodes_tracks_split_on_gaps_longer_than_max_gap() -> None:
    assoc = ApproachAssociator(MAP)
    times = [t for t in stamps(0.0, 4.0) if not 2.05 < t < 2.55]  # 0.5 s hole
    times = [t for t in times if abs(t - 1.0) > 0.01]             # 0.2 s hole: bridged
    frames = [assoc.associate_columns(frame(t, (7, -100.0 + 10 * t)), {}) for t in times]
    tracks = build_tracks(frames, max_gap_s=0.35)
    assert [(tr.t[0], tr.t[-1]) for tr in tracks] == [(0.0, pytest.approx(2.0)), (pytest.approx(2.6), 4.0)]
    assert all(tr.key == (7, 1, 1, 1) for tr in tracks)
    assert len(tracks[0]) == 20


def test_episodes_tracks_group_by_vehicle_and_approach_and_drop_repeated_frames() -> None:
    assoc = ApproachAssociator(MAP)
    frames = []
    for t in stamps(0.0, 2.0):
        f = frame(t, (1, -50.0 + 10 * t), (2, 150.0 + 10 * t), (3, -12.0 + 10 * t))
        frames.append(assoc.associate_columns(f, {}))
    frames.append(frames[5])  # the same frame delivered twice
    tracks = build_tracks(frames)
    by = tracks_by_key(tracks)
    assert set(by) == {(1, 1, 1, 1), (2, 2, 1, 1), (3, 1, 1, 1), (3, 2, 1, 1)}  # 3 crosses into I2
    assert [len(tr) for tr in by[(1, 1, 1, 1)]] == [21]
    assert np.all(np.diff(by[(1, 1, 1, 1)][0].t) > 0)
    # vehicle 3 belongs to I1 up to its bar, then to I2 whose bar is next ahead
    assert by[(3, 1, 1, 1)][0].t[-1] == pytest.approx(1.0)
    assert by[(3, 2, 1, 1)][0].t[0] == pytest.approx(1.1)
    assert [tr.key for tr in tracks] == sorted(tr.key for tr in tracks)
    for tr in tracks:
        assert set(tr.columns) == set(FLOAT_COLUMNS) | set(INT_COLUMNS)


def test_episodes_tracks_from_states_equal_tracks_from_columns() -> None:
    assoc = ApproachAssociator(MAP)
    fr = [frame(t, (1, -50.0 + 10 * t), (2, -80.0 + 9 * t)) for t in stamps(0.0, 1.0)]
    from_cols = build_tracks(assoc.associate_columns(f, {}) for f in fr)
    from_states = build_tracks(assoc.associate(f, {}) for f in fr)
    assert [tr.key for tr in from_cols] == [tr.key for tr in from_states]
    for a, b in zip(from_cols, from_states, strict=True):
        for name in a.columns:
            np.testing.assert_array_equal(a.columns[name], b.columns[name])
        assert a.length_m == b.length_m == 4.0


def test_episodes_tracks_round_trip_to_states() -> None:
    assoc = ApproachAssociator(MAP)
    f = frame(0.0, (1, -50.0))
    want = assoc.associate(f, {}).states[0]
    (tr,) = build_tracks([Association(0.0, (want,), (), {}, ())])
    got = tr.state(0)
    assert isinstance(got, ApproachState) and got.phase == PhaseState.UNAVAILABLE
    assert got.distance_to_stop_bar_m == want.distance_to_stop_bar_m and got.leader_id == -1


def test_episodes_tracks_empty_input_gives_no_tracks() -> None:
    assert build_tracks([]) == []


def test_episodes_tracks_reject_non_positive_gap() -> None:
    with pytest.raises(ConfigError, match="max_gap_s"):
        TrackBuilder(max_gap_s=0.0)


def test_episodes_tracks_build_a_million_rows() -> None:
    """~ a 30-minute corridor's worth of rows (1 M states); how fast is for `make bench`."""
    assoc = ApproachAssociator(MAP)
    template = assoc.associate_columns(frame(0.0, *[(i, -140.0 + 0.7 * i) for i in range(200)]), {})
    n_frames = 5000
    builder = TrackBuilder()
    for k in range(n_frames):
        cols = dict(template.columns)
        cols["stamp_s"] = np.full(len(template), 0.1 * k)
        cols["vehicle_id"] = template.columns["vehicle_id"] + 1000 * (k // 600)  # new cars each minute
        builder.add(type(template)(0.1 * k, cols, (), {}, (), (), len(template)))
    tracks = builder.build()
    assert builder.rows == 200 * n_frames
    assert len(tracks) == 200 * math.ceil(n_frames / 600)
