"""find_yellow_episodes on hand-made tracks: onset, window, yellow end, labels, discard reasons."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from yieldpred_ros.core.episodes import (
    EpisodeConfig,
    episode_summary,
    extract_yellow_episodes,
    find_yellow_episodes,
    split_by_vehicle,
)
from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.tracks import FLOAT_COLUMNS, ApproachTrack, is_test_vehicle
from yieldpred_ros.core.types import Intention, Movement, PhaseState

ONSET, YELLOW, RED = 10.05, 3.5, 20.0
G, Y, R = (int(PhaseState.PROTECTED_MOVEMENT_ALLOWED), int(PhaseState.PROTECTED_CLEARANCE),
           int(PhaseState.STOP_AND_REMAIN))


def track(t0: float, t1: float, d0: float, v: float, *, vid: int = 1, movement: int = Movement.THROUGH,
          planned_end: bool = True, unavailable: tuple[float, float] | None = None) -> ApproachTrack:
    """Constant-speed vehicle at distance d0 from the bar at onset, rows every 0.1 s in [t0, t1]."""
    t = np.round(np.arange(round(t0 * 10), round(t1 * 10) + 1) / 10.0, 6)
    n = t.shape[0]
    cols: dict[str, np.ndarray] = {name: np.full(n, np.nan) for name in FLOAT_COLUMNS}
    cols["stamp_s"] = t
    cols["distance_to_stop_bar_m"] = d0 - v * (t - ONSET)
    cols["speed_mps"] = np.full(n, v)
    ph = np.where(t < ONSET, G, np.where(t < ONSET + YELLOW, Y, np.where(t < ONSET + YELLOW + RED, R, G)))
    start = np.where(ph == Y, ONSET, np.where(ph == R, ONSET + YELLOW, np.where(t < ONSET, 0.0,
                                                                               ONSET + YELLOW + RED)))
    end = np.where(ph == Y, ONSET + YELLOW, np.where(ph == R, ONSET + YELLOW + RED, np.nan))
    cols["phase_elapsed_s"] = t - start
    cols["phase_remaining_s"] = end - t if planned_end else np.full(n, np.nan)
    cols["yellow_elapsed_s"] = np.where(ph == Y, cols["phase_elapsed_s"], np.nan)
    cols["yellow_remaining_s"] = np.where(ph == Y, cols["phase_remaining_s"], np.nan)
    if unavailable is not None:
        off = (t >= unavailable[0]) & (t <= unavailable[1])
        ph = np.where(off, int(PhaseState.UNAVAILABLE), ph)
        for name in ("phase_elapsed_s", "phase_remaining_s", "yellow_elapsed_s", "yellow_remaining_s"):
            cols[name] = np.where(off, np.nan, cols[name])
    cols["lane"] = np.full(n, 2, dtype=np.int64)
    cols["leader_id"] = np.full(n, -1, dtype=np.int64)
    cols["phase"] = ph.astype(np.int64)
    return ApproachTrack(vid, 1, 1, int(movement), 10 + int(movement), 4.5, cols)


def one(tr: ApproachTrack, cfg: EpisodeConfig | None = None) -> tuple[list[Intention], dict[str, int]]:
    found = find_yellow_episodes([tr], cfg)
    return [e.label for e in found.episodes], dict(found.discarded)


def test_episodes_threshold_rule_boundary() -> None:
    # distance at yellow end = d0 - v * 3.5
    assert one(track(5.0, 16.0, 1.99 + 7.0, 2.0)) == ([Intention.PASS], {})  # 1.99 m, moving: PASS
    assert one(track(5.0, 16.0, 2.01 + 7.0, 2.0)) == ([Intention.STOP], {})  # 2.01 m: STOP
    (e,) = extract_yellow_episodes([track(5.0, 16.0, 9.1, 2.0)])
    assert e.distance_at_yellow_end_m == pytest.approx(2.1)
    assert e.yellow_start_s == pytest.approx(ONSET) and e.yellow_end_s == pytest.approx(ONSET + YELLOW)


def test_episodes_creeping_to_the_bar_then_waiting_out_the_red_is_stop() -> None:
    """1.5 m before the bar and still rolling at yellow end, then standing 1 m before it
    through the red and crossing on green: the threshold rule alone says PASS."""
    tr = track(5.0, 40.0, 1.5 + 3.5, 1.0)  # 1 m/s: 1.5 m left at yellow end
    d, v, t = tr.columns["distance_to_stop_bar_m"], tr.columns["speed_mps"], tr.t
    y_end, green = ONSET + YELLOW, ONSET + YELLOW + RED
    waiting = (t >= y_end + 0.5) & (t < green)
    d[waiting], v[waiting] = 1.0, 0.0
    d[t >= green] = 1.0 - 2.0 * (t[t >= green] - green)  # crosses on green
    v[t >= green] = 2.0
    assert one(tr) == ([Intention.STOP], {})
    assert one(tr, EpisodeConfig(stopped_upstream_is_stop=False)) == ([Intention.PASS], {})
    # rolling through the bar in the red without stopping stays PASS (a red runner)
    assert one(track(5.0, 16.0, 1.5 + 3.5, 1.0)) == ([Intention.PASS], {})


def test_episodes_track_starting_at_onset_counts_but_later_entry_does_not() -> None:
    assert one(track(10.1, 16.0, 50.0, 10.0)) == ([Intention.STOP], {})  # first row 0.05 s after onset
    assert one(track(10.3, 16.0, 50.0, 10.0)) == ([], {"entered the approach during yellow": 1})
    cfg = EpisodeConfig(max_onset_lag_s=0.3)
    assert one(track(10.3, 16.0, 50.0, 10.0), cfg) == ([Intention.STOP], {})


def test_episodes_onset_window_edges() -> None:
    assert one(track(5.0, 16.0, 100.0, 1.0))[0] == [Intention.STOP]  # 100 m is inside (min, max]
    assert one(track(5.0, 16.0, 100.5, 1.0)) == ([], {"too far from the stop bar at onset": 1})
    assert one(track(5.0, 12.0, -1.0, 10.0)) == ([], {"at or past the stop bar at onset": 1})


def test_episodes_track_ending_past_the_bar_before_yellow_end_passes() -> None:
    (e,) = extract_yellow_episodes([track(5.0, 12.0, 10.0, 15.0)])  # leaves at d = -19.25
    assert e.label == Intention.PASS
    assert e.distance_at_yellow_end_m == pytest.approx(10.0 - 15.0 * YELLOW)


def test_episodes_track_ending_upstream_before_yellow_end_is_discarded() -> None:
    assert one(track(5.0, 12.0, 80.0, 10.0)) == (
        [], {"track ends upstream of the stop bar before the yellow does": 1})


def test_episodes_observed_yellow_end_without_a_plan() -> None:
    (e,) = extract_yellow_episodes([track(5.0, 16.0, 60.0, 5.0, planned_end=False)])
    assert e.yellow_end_s == pytest.approx(ONSET + YELLOW)  # from the red row's phase_elapsed


def test_episodes_yellow_end_unknown_without_plan_or_observation() -> None:
    assert one(track(5.0, 12.0, 10.0, 15.0, planned_end=False)) == ([], {"yellow end unknown": 1})


def test_episodes_unavailable_spat_during_or_at_onset_is_discarded() -> None:
    # the yellow is cut in two: the first part loses its end, the second its onset
    assert one(track(5.0, 16.0, 60.0, 5.0, unavailable=(12.0, 12.5))) == (
        [], {"SPaT unavailable during the yellow": 1, "SPaT unavailable at yellow onset": 1})
    assert one(track(5.0, 16.0, 60.0, 5.0, unavailable=(9.0, 10.0))) == (
        [], {"SPaT unavailable at yellow onset": 1})


def test_episodes_whole_track_without_spat_is_skipped() -> None:
    found = find_yellow_episodes([track(5.0, 16.0, 60.0, 5.0, unavailable=(0.0, 99.0))])
    assert found.episodes == () and found.candidates == 0 and found.tracks_without_spat == 1


def test_episodes_other_movements_are_not_selected() -> None:
    assert one(track(5.0, 16.0, 60.0, 5.0, movement=Movement.LEFT)) == ([], {"movement not selected": 1})
    cfg = EpisodeConfig(movements=(int(Movement.LEFT),))
    assert one(track(5.0, 16.0, 60.0, 5.0, movement=Movement.LEFT), cfg)[0] == [Intention.STOP]


def test_episodes_too_few_rows_in_the_yellow() -> None:
    assert one(track(5.0, 10.4, 10.0, 40.0), EpisodeConfig(min_yellow_rows=5)) == (
        [], {"too few rows during the yellow": 1})


def test_episodes_red_end_observed_or_planned() -> None:
    (seen,) = extract_yellow_episodes([track(5.0, 36.0, 60.0, 0.0)])
    assert seen.red_end_s == pytest.approx(ONSET + YELLOW + RED)
    (planned,) = extract_yellow_episodes([track(5.0, 25.0, 60.0, 0.0)])
    assert planned.red_end_s == pytest.approx(ONSET + YELLOW + RED)
    (passed,) = extract_yellow_episodes([track(5.0, 12.0, 10.0, 15.0)])
    assert math.isnan(passed.red_end_s)


def test_episodes_truncated_yellow_is_not_an_onset() -> None:
    tr = track(5.0, 16.0, 60.0, 5.0)
    short = EpisodeConfig(min_yellow_duration_s=3.6)
    assert one(tr, short) == ([], {"yellow too short (truncated phase)": 1})
    assert one(tr, EpisodeConfig(min_yellow_duration_s=3.4))[0] == [Intention.STOP]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_distance_at_onset_m": 0.0}, "max_distance_at_onset_m"),
        ({"label_threshold_m": math.nan}, "label_threshold_m"),
        ({"max_onset_lag_s": -0.1}, "max_onset_lag_s"),
        ({"min_yellow_rows": 0}, "min_yellow_rows"),
        ({"min_yellow_duration_s": -1.0}, "min_yellow_duration_s"),
        ({"movements": ()}, "movements"),
        ({"stopped_speed_mps": -1.0}, "stopped_speed_mps"),
    ],
)
def test_episodes_config_rejects_bad_values(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        EpisodeConfig(**kwargs)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Item:
    vehicle_id: int


def test_episodes_split_by_vehicle_deterministic_and_matches_is_test_vehicle() -> None:
    items = [Item(v) for v in range(400)] + [Item(3), Item(3)]
    train, test = split_by_vehicle(items, 0.25, salt="abc")
    assert (train, test) == split_by_vehicle(items, 0.25, salt="abc")
    assert all(is_test_vehicle(i.vehicle_id, 0.25, "abc") for i in test)
    assert not {i.vehicle_id for i in train} & {i.vehicle_id for i in test}
    assert 60 < len(test) < 140
    assert split_by_vehicle(items, 0.25, salt="xyz") != (train, test)
    assert split_by_vehicle(items, 0.0)[1] == [] and split_by_vehicle(items, 1.0)[0] == []


@pytest.mark.parametrize("fraction", [-0.1, 1.5, math.nan])
def test_episodes_split_rejects_bad_fraction(fraction: float) -> None:
    with pytest.raises(ConfigError, match="test_fraction"):
        split_by_vehicle([Item(1)], fraction)


def test_episodes_summary_of_nothing_and_bad_bin() -> None:
    s = episode_summary([])
    assert s["episodes"] == 0 and s["pass"] == 0 and s["yellow_duration_s"] == {}
    with pytest.raises(ConfigError, match="bin_m"):
        episode_summary([], bin_m=0.0)
