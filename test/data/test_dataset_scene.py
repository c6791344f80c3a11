"""dataset_from_frames on a synthesised scene: one eastbound approach, G -> Y(3.5 s) -> R -> G.

Vehicles (front bumper positions, x = s since the stop bar is at x = 0):
  A lane 2, 18 m/s, 30 m out at onset: passes; leaves the approach before the yellow ends.
  E lane 2, 14 m/s, 50 m out, follows A: 1 m short of the bar at yellow end, moving -> PASS.
  B lane 1, 15 m/s, 60 m out, brakes at onset to stop 3 m before the bar -> STOP.
  C lane 1, 15 m/s, 120 m out: beyond the 100 m window.
  D lane 3, appears 0.95 s into the yellow: entered during yellow.
  F lane 3, standing 10 m before the bar (noisy heading) -> STOP.
  G lane 3, standing 1 m before the bar (within the 2 m threshold) -> STOP only with the
    stopped-upstream refinement, PASS under the bare paper rule.
  H westbound (wrong heading), OFF off the map, J NaN position: never associated.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from yieldpred_ros.core.association import AssociationConfig
from yieldpred_ros.core.episodes import EpisodeConfig, episode_summary, onset_distance_m, split_by_vehicle
from yieldpred_ros.core.geometry import Approach, IntersectionMap
from yieldpred_ros.core.types import (
    Direction,
    Intention,
    Movement,
    MovementState,
    PhaseState,
    SpatSnapshot,
    TrackedObject,
    TrackedObjectFrame,
)
from yieldpred_ros.data.dataset import Dataset, dataset_from_frames

L = 4.0
ONSET = 10.05
YELLOW = 3.5
RED_END = 40.05
T_END = 41.0
MAP = IntersectionMap(
    (Approach(1, Direction.EB, Movement.THROUGH, ((0.0, 5.4), (0.0, -5.4)), 15.6),)
)
A, B, C, D, E, F, G, H, OFF, J = range(1, 11)
B_DECEL = -(15.0**2) / (2 * 57.0)


def phase_at(t: float) -> MovementState:
    if t < ONSET:
        return MovementState(11, PhaseState.PROTECTED_MOVEMENT_ALLOWED, t + 20.0, ONSET - t, ONSET - t)
    if t < ONSET + YELLOW:
        left = ONSET + YELLOW - t
        return MovementState(11, PhaseState.PROTECTED_CLEARANCE, t - ONSET, left, left)
    if t < RED_END:
        return MovementState(11, PhaseState.STOP_AND_REMAIN, t - ONSET - YELLOW, RED_END - t, RED_END - t)
    return MovementState(11, PhaseState.PROTECTED_MOVEMENT_ALLOWED, t - RED_END)


def braking(t: float, s0: float, v0: float, a: float) -> tuple[float, float, float]:
    """(front s, speed, accel): constant speed until onset, then constant accel to a standstill."""
    tau = t - ONSET
    if tau <= 0.0:
        return s0 + v0 * tau, v0, 0.0
    t_stop = -v0 / a if a < 0 else math.inf
    if tau >= t_stop:
        return s0 + v0 * t_stop + 0.5 * a * t_stop**2, 0.0, 0.0
    return s0 + v0 * tau + 0.5 * a * tau**2, v0 + a * tau, a


def obj(oid: int, front: float, y: float, v: float, a: float = 0.0, heading: float = 0.0,
        length: float = L) -> TrackedObject:
    return TrackedObject(oid, front - length / 2 * math.cos(heading), y, heading, v, a, length, 1.8)


def objects_at(t: float) -> list[TrackedObject]:
    out = []
    for oid, s0, v0, acc, y in ((A, -30.0, 18.0, 0.0, 0.0), (E, -50.0, 14.0, 0.0, 0.0),
                                (B, -60.0, 15.0, B_DECEL, 3.6), (C, -120.0, 15.0, 0.0, 3.6)):
        s, v, a = braking(t, s0, v0, acc)
        if s < 60.0:
            out.append(obj(oid, s, y, v, a))
    if ONSET + 0.95 - 1e-9 <= t <= 15.0:
        out.append(obj(D, -140.0 + 15.0 * (t - ONSET - 0.95), -3.6, 15.0))
    # standing centre 12 m before the bar; its heading is noise, so its bumper goes along the road
    out.append(TrackedObject(F, -12.0, -3.6, math.pi / 2 if t < 20 else 0.05, 0.0, 0.0, L, 1.8))
    out.append(obj(G, -1.0, -3.6, 0.0))
    out.append(obj(H, -80.0, 0.0, 10.0, heading=math.pi))
    out.append(obj(OFF, -500.0, 0.0, 10.0))
    out.append(obj(J, math.nan, 0.0, 10.0))
    return out


def scene(spat_age_s: float = 0.0) -> Iterator[tuple[TrackedObjectFrame, dict[int, SpatSnapshot]]]:
    for k in range(round(T_END / 0.1) + 1):
        t = round(k * 0.1, 6)
        ts = t - spat_age_s
        yield (TrackedObjectFrame(t, tuple(objects_at(t))),
               {1: SpatSnapshot(ts, 1, (phase_at(ts),))})


@pytest.fixture(scope="module")
def ds() -> Dataset:
    return dataset_from_frames(MAP, scene(), source="synthetic")


def test_dataset_counts_frames_unassociated_and_discarded(ds: Dataset) -> None:
    assert ds.frames == 411 and ds.source == "synthetic"
    assert ds.unassociated["heading off the approach"] == 411
    assert ds.unassociated["non-finite position"] == 411
    assert ds.unassociated["off the map"] >= 411  # OFF always; B and C before they reach 150 m
    assert {tr.vehicle_id for tr in ds.tracks} == {A, B, C, D, E, F, G}
    assert ds.discarded == {"too far from the stop bar at onset": 1, "entered the approach during yellow": 1}
    assert ds.stale_spat_frames == 0


def test_dataset_episodes_labels_under_the_threshold_rule(ds: Dataset) -> None:
    by = {e.vehicle_id: e for e in ds.episodes}
    assert set(by) == {A, B, E, F, G}
    for e in ds.episodes:
        assert e.yellow_start_s == pytest.approx(ONSET)
        assert e.yellow_end_s == pytest.approx(ONSET + YELLOW)
    assert by[A].label == Intention.PASS and by[A].distance_at_yellow_end_m < -30.0  # extrapolated
    assert by[E].label == Intention.PASS
    assert by[E].distance_at_yellow_end_m == pytest.approx(50.0 - 14.0 * YELLOW, abs=1e-6)
    assert by[B].label == Intention.STOP
    b_end = 60.0 - 15.0 * YELLOW - 0.5 * B_DECEL * YELLOW**2
    assert by[B].distance_at_yellow_end_m == pytest.approx(b_end, abs=0.02)
    assert by[F].label == Intention.STOP and by[F].distance_at_yellow_end_m == pytest.approx(10.0)
    assert by[G].label == Intention.STOP  # standing still 1 m before the bar
    assert by[B].red_end_s == pytest.approx(RED_END)  # observed: B waits into the green
    assert math.isnan(by[A].red_end_s)
    assert onset_distance_m(by[E]) == pytest.approx(50.0)
    assert onset_distance_m(by[B]) == pytest.approx(60.0, abs=0.01)  # linear between frames
    rows = by[E].yellow_rows()
    assert len(rows) == 35 and by[E].track.t[rows[0]] == pytest.approx(10.1)


def test_dataset_bare_paper_rule_labels_standing_within_threshold_as_pass() -> None:
    cfg = EpisodeConfig(stopped_upstream_is_stop=False)
    got = dataset_from_frames(MAP, scene(), episode_config=cfg)
    assert {e.vehicle_id: e.label for e in got.episodes}[G] == Intention.PASS


def test_dataset_onset_window_is_configurable() -> None:
    cfg = EpisodeConfig(max_distance_at_onset_m=130.0, min_distance_at_onset_m=5.0)
    got = dataset_from_frames(MAP, scene(), episode_config=cfg)
    assert {e.vehicle_id for e in got.episodes} == {A, B, C, E, F}  # C now in, G (1 m) out
    assert got.discarded["at or past the stop bar at onset"] == 1


def test_dataset_association_fields_during_yellow(ds: Dataset) -> None:
    (e,) = [s for s in ds.states_at(11.0) if s.vehicle_id == E]
    assert e.lane == 2 and e.leader_id == A
    s_a, s_e = -30.0 + 18.0 * (11.0 - ONSET), -50.0 + 14.0 * (11.0 - ONSET)
    assert e.distance_to_stop_bar_m == pytest.approx(-s_e)
    assert e.gap_m == pytest.approx((s_a - L) - s_e)
    assert e.relative_speed_mps == pytest.approx(4.0)
    assert e.yellow_elapsed_s == pytest.approx(11.0 - ONSET)
    assert e.yellow_remaining_s == pytest.approx(ONSET + YELLOW - 11.0)
    assert e.time_to_intersection_s == pytest.approx(-s_e / 14.0)
    f = next(s for s in ds.states_at(11.0) if s.vehicle_id == F)
    assert f.time_to_intersection_s == 15.0  # 10 m / 0.5 m/s floor = 20 s, capped
    assert f.leader_id == G and f.gap_m == pytest.approx((-1.0 - L) + 10.0)
    assert f.heading_rel_rad == pytest.approx(math.pi / 2)  # slow: not rejected on heading


def test_dataset_states_at_is_sorted_like_association(ds: Dataset) -> None:
    states = ds.states_at(11.0)
    assert [s.vehicle_id for s in states] == [B, C, A, E, G, F, D]
    assert all(s.stamp_s == pytest.approx(11.0) for s in states)
    assert ds.states_at(11.0, intersection_id=2) == []
    assert ds.states_at(500.0) == []


def test_dataset_track_of_finds_the_leaders_track(ds: Dataset) -> None:
    tr = ds.track_of(A, 11.0)
    assert tr is not None and tr.vehicle_id == A and tr.index_at(11.0) is not None
    assert ds.track_of(A, 30.0) is None  # A has left
    assert ds.track_of(H, 11.0) is None
    assert len(ds.tracks_of(F)) == 1


def test_dataset_track_columns_are_read_only(ds: Dataset) -> None:
    with pytest.raises(ValueError, match="read-only"):
        ds.tracks[0].f("speed_mps")[0] = 1.0


def test_dataset_stale_spat_gives_unavailable_and_no_episodes() -> None:
    got = dataset_from_frames(MAP, scene(spat_age_s=1.5), AssociationConfig(spat_staleness_s=1.0))
    assert got.episodes == ()
    assert got.stale_spat_frames == 411
    assert all(np.all(tr.i("phase") == int(PhaseState.UNAVAILABLE)) for tr in got.tracks)
    assert got.discarded == {"track without SPaT": len(got.tracks)}


def test_dataset_split_by_vehicle_is_deterministic_and_disjoint(ds: Dataset) -> None:
    train, test = split_by_vehicle(ds.tracks, 0.5, salt="s1")
    train2, test2 = split_by_vehicle(list(ds.tracks), 0.5, salt="s1")
    assert [t.key for t in train] == [t.key for t in train2]
    assert [t.key for t in test] == [t.key for t in test2]
    assert not {t.vehicle_id for t in train} & {t.vehicle_id for t in test}
    assert len(train) + len(test) == len(ds.tracks)


def test_dataset_summary_counts(ds: Dataset) -> None:
    summary = episode_summary(ds.episodes)
    assert summary["episodes"] == 5 and summary["pass"] == 2 and summary["stop"] == 3
    assert summary["by_intersection"] == {"1": {"episodes": 5, "pass": 2, "stop": 3}}
    hist = summary["distance_at_onset_histogram"]
    assert isinstance(hist, dict)
    # onset distances 30, 50, 60, 10, 1 m -> bins [0,10) [10,20) ... [60,70)
    assert hist["counts"] == [1, 1, 0, 1, 0, 1, 1]
