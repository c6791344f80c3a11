"""Perception input: tracked objects + SPaT + map -> one ApproachState per vehicle.

This is the single place where a detection becomes a road-frame state, so the live
perception-input node and offline training/evaluation compute identical features.

Per object: the front bumper (centre + length/2 along the heading) is expressed in every
approach's road frame at once (numpy, objects x approaches). Candidate approaches contain the
front bumper (``Approach.contains`` with the lateral margin) and point the way the vehicle
heads (unless it is nearly stopped, where perception headings are noise: then the bumper is
placed along the approach rather than along the noisy heading). Of several
candidates -- successive intersections of an arterial overlap: the downstream stretch of one
and the upstream stretch of the next -- the one whose stop bar is next ahead wins; if the
vehicle is past every candidate bar, the one passed most recently (a vehicle in the box keeps
its approach until ``downstream_length_m``). Within one (intersection, direction) the THROUGH
movement is preferred when several movements' stretches contain the vehicle: assigning turning
movements from the lane needs lane-level map data the map does not carry (out of scope).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.geometry import Approach, IntersectionMap
from yieldpred_ros.core.tracks import FLOAT_COLUMNS, INT_COLUMNS
from yieldpred_ros.core.types import (
    ApproachState,
    FloatArray,
    IntArray,
    Movement,
    PhaseState,
    SpatSnapshot,
    TrackedObject,
    TrackedObjectFrame,
)

_YELLOW_PHASES = np.array([int(p) for p in PhaseState if p.is_yellow], dtype=np.int64)


@dataclass(frozen=True)
class AssociationConfig:
    """Tunables of perception-input association (all SI).

    Time to intersection (TTI), exactly::

        TTI = 0                                                 if distance_to_stop_bar <= 0
        TTI = min(distance_to_stop_bar / max(speed, tti_speed_floor_mps), tti_cap_s)   otherwise

    so a stopped vehicle far upstream gets the cap rather than infinity.
    """

    heading_tolerance_rad: float = math.radians(60.0)
    """Largest |vehicle heading - approach heading| for the vehicle to be on that approach."""
    heading_check_min_speed_mps: float = 1.0
    """Below this speed the heading is not checked: headings of stopped vehicles are noise."""
    lateral_margin_m: float = 1.0
    """How far outside the stop bar's lateral extent a front bumper may still belong to it."""
    tti_speed_floor_mps: float = 0.5
    """Speed floor in the TTI denominator (see the class docstring)."""
    tti_cap_s: float = 15.0
    """Upper bound of TTI (see the class docstring)."""
    max_leader_gap_m: float = 120.0
    """A vehicle farther ahead than this (bumper to bumper) is not a leader."""
    beside_overlap_m: float = 1.0
    """A vehicle ahead in the lane whose rear is more than this behind the follower's front
    overlaps it: it drives beside it (two lanes taken as one, a lane change), so it is no
    leader; the nearest one ahead that does not overlap is. On the real CommonRoad clips two
    Peachtree vehicles side by side at 11 m/s were each other's leader 4.3 m "behind" (a gap of
    -4.3 m), and their paths braked for it."""
    turning_heading_rad: float = 0.1
    """A vehicle past the stop bar heading more than this off the approach is turning out of
    the lane (a left-turner waiting in the junction): it is no leader, the one ahead of it is.
    On the simulated corridor such waiting left-turners (~0.17 rad, 0.9 m left of the lane
    centre) made through followers brake for a car they drive past."""
    spat_staleness_s: float = 1.0
    """SPaT older (or, clock skew, newer) than this relative to the frame counts as unavailable."""
    negative_speed_tolerance_mps: float = 0.5
    """Speeds in [-tolerance, 0) are filter noise on a stopped vehicle and clamp to 0; a more
    negative speed (reversing, or a broken tracker) rejects the object."""

    def __post_init__(self) -> None:
        checks: tuple[tuple[str, float, bool], ...] = (
            ("heading_tolerance_rad", self.heading_tolerance_rad,
             0.0 < self.heading_tolerance_rad <= math.pi),
            ("heading_check_min_speed_mps", self.heading_check_min_speed_mps,
             self.heading_check_min_speed_mps >= 0.0),
            ("lateral_margin_m", self.lateral_margin_m, self.lateral_margin_m >= 0.0),
            ("tti_speed_floor_mps", self.tti_speed_floor_mps, self.tti_speed_floor_mps > 0.0),
            ("tti_cap_s", self.tti_cap_s, self.tti_cap_s > 0.0),
            ("max_leader_gap_m", self.max_leader_gap_m, self.max_leader_gap_m > 0.0),
            ("beside_overlap_m", self.beside_overlap_m, self.beside_overlap_m >= 0.0),
            ("turning_heading_rad", self.turning_heading_rad, 0.0 < self.turning_heading_rad <= math.pi),
            ("spat_staleness_s", self.spat_staleness_s, self.spat_staleness_s >= 0.0),
            ("negative_speed_tolerance_mps", self.negative_speed_tolerance_mps,
             self.negative_speed_tolerance_mps >= 0.0),
        )
        for name, value, ok in checks:
            if not (math.isfinite(value) and ok):
                raise ConfigError(f"AssociationConfig.{name} = {value!r} is out of range")


@dataclass(frozen=True)
class Association:
    """Result of associating one frame.

    ``states`` are sorted by approach (intersection, direction, movement), lane, then distance
    to the stop bar ascending (front to back). ``reasons[id]`` says why object ``id`` is in
    ``unassociated_ids``; its text is ``"<category> (<detail>)"`` with a fixed category (see
    ``reason_category``). ``stale_spat`` lists the map's intersections whose SPaT was missing or
    stale (their vehicles carry phase UNAVAILABLE). ``duplicate_ids`` are ids seen more than once
    in the frame; only the first copy was used.
    """

    stamp_s: float
    states: tuple[ApproachState, ...]
    unassociated_ids: tuple[int, ...]
    reasons: Mapping[int, str]
    stale_spat: tuple[int, ...]
    duplicate_ids: tuple[int, ...] = ()


def reason_category(reason: str) -> str:
    """The fixed category of an unassociation reason (text before the parenthesised detail)."""
    return reason.split(" (", 1)[0]


@dataclass(frozen=True)
class AssociationColumns:
    """One associated frame as numpy columns (the offline fast path; same numbers as states).

    Rows are in ``Association.states`` order. ``columns`` holds every name in
    ``tracks.FLOAT_COLUMNS`` and ``tracks.INT_COLUMNS`` plus the per-row identity columns
    ``vehicle_id``, ``intersection_id``, ``direction``, ``movement``, ``signal_group`` (int64)
    and ``length_m`` (float64).
    """

    stamp_s: float
    columns: Mapping[str, np.ndarray]
    unassociated_ids: tuple[int, ...]
    reasons: Mapping[int, str]
    stale_spat: tuple[int, ...]
    duplicate_ids: tuple[int, ...] = ()
    _n: int = field(default=0, repr=False)

    def __len__(self) -> int:
        return self._n

    def states(self) -> tuple[ApproachState, ...]:
        c = self.columns
        floats = {name: c[name].tolist() for name in (*FLOAT_COLUMNS, "length_m")}
        ints = {
            name: c[name].tolist()
            for name in (*INT_COLUMNS, "vehicle_id", "intersection_id", "direction", "movement",
                         "signal_group")
        }
        phases = [PhaseState(p) for p in ints["phase"]]
        out = []
        for k in range(self._n):
            out.append(
                ApproachState(
                    stamp_s=floats["stamp_s"][k],
                    vehicle_id=ints["vehicle_id"][k],
                    intersection_id=ints["intersection_id"][k],
                    direction=ints["direction"][k],
                    movement=ints["movement"][k],
                    lane=ints["lane"][k],
                    x_m=floats["x_m"][k],
                    y_m=floats["y_m"][k],
                    distance_to_stop_bar_m=floats["distance_to_stop_bar_m"][k],
                    lateral_offset_m=floats["lateral_offset_m"][k],
                    speed_mps=floats["speed_mps"][k],
                    accel_mps2=floats["accel_mps2"][k],
                    heading_rel_rad=floats["heading_rel_rad"][k],
                    length_m=floats["length_m"][k],
                    leader_id=ints["leader_id"][k],
                    gap_m=floats["gap_m"][k],
                    leader_speed_mps=floats["leader_speed_mps"][k],
                    relative_speed_mps=floats["relative_speed_mps"][k],
                    signal_group=ints["signal_group"][k],
                    phase=phases[k],
                    phase_elapsed_s=floats["phase_elapsed_s"][k],
                    phase_remaining_s=floats["phase_remaining_s"][k],
                    yellow_elapsed_s=floats["yellow_elapsed_s"][k],
                    yellow_remaining_s=floats["yellow_remaining_s"][k],
                    time_to_intersection_s=floats["time_to_intersection_s"][k],
                    speed_limit_mps=floats["speed_limit_mps"][k],
                )
            )
        return tuple(out)

    def to_association(self) -> Association:
        return Association(
            stamp_s=self.stamp_s,
            states=self.states(),
            unassociated_ids=self.unassociated_ids,
            reasons=self.reasons,
            stale_spat=self.stale_spat,
            duplicate_ids=self.duplicate_ids,
        )


def time_to_intersection(
    distance_m: FloatArray, speed_mps: FloatArray, speed_floor_mps: float, cap_s: float
) -> FloatArray:
    """TTI as ``AssociationConfig`` defines it (vectorised)."""
    d = np.asarray(distance_m, dtype=np.float64)
    v = np.maximum(np.asarray(speed_mps, dtype=np.float64), speed_floor_mps)
    tti = np.minimum(np.maximum(d, 0.0) / v, cap_s)
    return np.where(d <= 0.0, 0.0, tti)


def _wrap(a: FloatArray) -> FloatArray:
    return np.arctan2(np.sin(a), np.cos(a))


class ApproachAssociator:
    """Associates tracked-object frames with the approaches of one map (stateless per frame)."""

    def __init__(self, intersection_map: IntersectionMap, config: AssociationConfig | None = None) -> None:
        self.map = intersection_map
        self.config = config if config is not None else AssociationConfig()
        approaches = sorted(
            intersection_map.approaches, key=lambda a: (a.intersection_id, a.direction, a.movement)
        )
        self.approaches: tuple[Approach, ...] = tuple(approaches)
        origin = np.array([a.to_map(0.0, 0.0) for a in approaches], dtype=np.float64).reshape(-1, 2)
        self._heading = np.array([a.heading_rad for a in approaches], dtype=np.float64)
        self._mx, self._my = origin[:, 0], origin[:, 1]
        self._ux, self._uy = np.cos(self._heading), np.sin(self._heading)

        def arr(get: object) -> np.ndarray:
            return np.array([getattr(a, str(get)) for a in approaches], dtype=np.float64)

        self._upstream = arr("upstream_length_m")
        self._downstream = arr("downstream_length_m")
        self._half_width = arr("half_width_m")
        self._lane_width = arr("lane_width_m")
        self._speed_limit = arr("speed_limit_mps")
        self._lane_count = np.array([a.lane_count for a in approaches], dtype=np.int64)
        self._intersection = np.array([a.intersection_id for a in approaches], dtype=np.int64)
        self._direction = np.array([a.direction for a in approaches], dtype=np.int64)
        self._movement = np.array([a.movement for a in approaches], dtype=np.int64)
        self._signal_group = np.array([a.signal_group for a in approaches], dtype=np.int64)
        groups = {(a.intersection_id, a.direction) for a in approaches}
        group_index = {g: k for k, g in enumerate(sorted(groups))}
        self._group = np.array(
            [group_index[(a.intersection_id, a.direction)] for a in approaches], dtype=np.int64
        )
        self._not_through = (self._movement != int(Movement.THROUGH)).astype(np.float64)
        self._max_upstream = float(self._upstream.max()) if approaches else 0.0

    # -- public ---------------------------------------------------------------------------------

    def associate(self, frame: TrackedObjectFrame, spat: Mapping[int, SpatSnapshot]) -> Association:
        """Associate one frame; never raises on odd objects (they are skipped with a reason)."""
        return self.associate_columns(frame, spat).to_association()

    def associate_columns(
        self, frame: TrackedObjectFrame, spat: Mapping[int, SpatSnapshot]
    ) -> AssociationColumns:
        """Same as ``associate`` but as numpy columns (no per-state objects)."""
        cfg = self.config
        stamp = float(frame.stamp_s)
        reasons: dict[int, str] = {}
        objects, duplicates = self._unique(frame.objects)
        n = len(objects)
        ids = np.fromiter((int(o.object_id) for o in objects), dtype=np.int64, count=n)
        raw = np.array(
            [(o.x_m, o.y_m, o.heading_rad, o.speed_mps, o.accel_mps2, o.length_m) for o in objects],
            dtype=np.float64,
        ).reshape(n, 6)
        x, y, hdg, speed, accel, length = (raw[:, k] for k in range(6))
        lane_hint = np.fromiter((int(o.lane_hint) for o in objects), dtype=np.int64, count=n)

        valid = self._validate(ids, x, y, hdg, speed, accel, length, reasons)
        speed = np.where((speed < 0.0) & valid, 0.0, speed)
        # invalid rows are masked out below; zero them so numpy has nothing to warn about
        x, y, hdg, speed, accel, length = (np.where(valid, c, 0.0) for c in (x, y, hdg, speed, accel, length))

        # centre in every approach frame: (n, a)
        dx = x[:, None] - self._mx[None, :]
        dy = y[:, None] - self._my[None, :]
        s_c = dx * self._ux + dy * self._uy
        l_c = -dx * self._uy + dy * self._ux
        rel = _wrap(hdg[:, None] - self._heading[None, :])
        dh = np.abs(rel)
        heading_ok = dh <= cfg.heading_tolerance_rad
        slow = (speed < cfg.heading_check_min_speed_mps)[:, None]
        # front bumper along the vehicle heading; a slow vehicle whose heading disagrees with
        # the approach (noise) gets its bumper along the approach instead
        bumper_rel = np.where(heading_ok, rel, 0.0)
        half = (length / 2.0)[:, None]
        s = s_c + half * np.cos(bumper_rel)
        lat = l_c + half * np.sin(bumper_rel)
        inside = (
            (s >= -self._upstream) & (s <= self._downstream)
            & (np.abs(lat) <= self._half_width + cfg.lateral_margin_m)
        )
        cand = inside & (heading_ok | slow) & valid[:, None]

        # rank: heading-consistent before slow-exempt; next bar ahead before bars passed
        dist = -s
        rank = np.where(dist >= 0.0, dist, 1e6 - dist) + np.where(heading_ok, 0.0, 1e8)
        rank = np.where(cand, rank, np.inf)
        has = cand.any(axis=1) if n else np.zeros(0, dtype=bool)
        best = np.argmin(rank, axis=1) if self.approaches and n else np.zeros(n, dtype=np.int64)
        same_group = cand & (self._group[None, :] == self._group[best][:, None])
        rank2 = np.where(same_group, rank + self._not_through[None, :] * 1e9, np.inf)
        chosen = np.argmin(rank2, axis=1) if self.approaches and n else np.zeros(n, dtype=np.int64)

        for k in np.flatnonzero(valid & ~has):
            reasons[int(ids[k])] = self._why_not(int(k), s, lat, inside, dh, objects)

        rows = np.flatnonzero(has)
        a = chosen[rows]
        d = dist[rows, a]
        lat_r = lat[rows, a]
        lane = np.where(lane_hint[rows] > 0, lane_hint[rows], self._lane_of(a, lat_r))
        # sort by approach, lane, distance (front to back)
        order = np.lexsort((d, lane, a))
        rows, a, d, lat_r, lane = rows[order], a[order], d[order], lat_r[order], lane[order]
        m = rows.shape[0]
        v = speed[rows]
        ln = length[rows]
        s_front = -d

        # leader: the nearest row ahead in the sort on the same approach and lane that is not
        # turning out of it past the bar, nor beside the follower (overlapping it)
        rel_r = rel[rows, a]
        leads = ~((d < 0.0) & (np.abs(rel_r) > cfg.turning_heading_rad))
        leader_id = np.full(m, -1, dtype=np.int64)
        gap = np.full(m, np.nan)
        lead_v = np.full(m, np.nan)
        if m > 1:
            last = np.maximum.accumulate(np.where(leads, np.arange(m), -1))
            prev = np.concatenate([[-1], last[:-1]])  # nearest leading row before each row
            pj = np.maximum(prev, 0)
            g = np.empty(m)
            same = np.empty(m, dtype=bool)

            def link(k: IntArray) -> None:
                """Gap to, and same approach and lane as, each row ``k``'s candidate ``prev[k]``."""
                j = pj[k]
                g[k] = (s_front[j] - ln[j]) - s_front[k]
                same[k] = (prev[k] >= 0) & (a[j] == a[k]) & (lane[j] == lane[k])

            link(np.arange(m))
            beside = same & (g < -cfg.beside_overlap_m)
            while beside.any():  # the next leading row ahead of the one beside
                kb = np.flatnonzero(beside)
                prev[kb] = np.where(pj[kb] > 0, last[np.maximum(pj[kb] - 1, 0)], -1)
                pj[kb] = np.maximum(prev[kb], 0)
                link(kb)
                beside[kb] = same[kb] & (g[kb] < -cfg.beside_overlap_m)
            ok = same & (g <= cfg.max_leader_gap_m)
            idx = np.flatnonzero(ok)
            leader_id[idx] = ids[rows[pj[idx]]]
            gap[idx] = g[idx]
            lead_v[idx] = v[pj[idx]]
        rel_v = lead_v - v

        phase, elapsed, remaining, stale = self._signal(stamp, spat)
        ph = phase[a]
        yellow = np.isin(ph, _YELLOW_PHASES)
        el = elapsed[a]
        rem = remaining[a]

        cols: dict[str, np.ndarray] = {
            "stamp_s": np.full(m, stamp),
            "x_m": x[rows],
            "y_m": y[rows],
            "distance_to_stop_bar_m": d,
            "lateral_offset_m": lat_r,
            "speed_mps": v,
            "accel_mps2": accel[rows],
            "heading_rel_rad": rel_r,
            "gap_m": gap,
            "leader_speed_mps": lead_v,
            "relative_speed_mps": rel_v,
            "phase_elapsed_s": el,
            "phase_remaining_s": rem,
            "yellow_elapsed_s": np.where(yellow, el, np.nan),
            "yellow_remaining_s": np.where(yellow, rem, np.nan),
            "time_to_intersection_s": time_to_intersection(
                d, v, cfg.tti_speed_floor_mps, cfg.tti_cap_s
            ),
            "speed_limit_mps": self._speed_limit[a],
            "lane": lane.astype(np.int64),
            "leader_id": leader_id,
            "phase": ph,
            "vehicle_id": ids[rows],
            "intersection_id": self._intersection[a],
            "direction": self._direction[a],
            "movement": self._movement[a],
            "signal_group": self._signal_group[a],
            "length_m": ln,
        }
        unassoc = tuple(int(i) for i in ids[~has])
        return AssociationColumns(
            stamp_s=stamp,
            columns=cols,
            unassociated_ids=unassoc,
            reasons=reasons,
            stale_spat=stale,
            duplicate_ids=duplicates,
            _n=m,
        )

    # -- helpers --------------------------------------------------------------------------------

    @staticmethod
    def _unique(objects: Sequence[TrackedObject]) -> tuple[list[TrackedObject], tuple[int, ...]]:
        seen: set[int] = set()
        out: list[TrackedObject] = []
        dup: list[int] = []
        for o in objects:
            oid = int(o.object_id)
            if oid in seen:
                dup.append(oid)
                continue
            seen.add(oid)
            out.append(o)
        return out, tuple(dup)

    def _validate(
        self,
        ids: IntArray,
        x: FloatArray,
        y: FloatArray,
        hdg: FloatArray,
        speed: FloatArray,
        accel: FloatArray,
        length: FloatArray,
        reasons: dict[int, str],
    ) -> np.ndarray:
        tol = self.config.negative_speed_tolerance_mps
        tests: tuple[tuple[str, np.ndarray, FloatArray], ...] = (
            ("non-finite position", ~(np.isfinite(x) & np.isfinite(y)), x),
            ("non-finite heading", ~np.isfinite(hdg), hdg),
            ("non-finite speed", ~np.isfinite(speed), speed),
            ("negative speed", speed < -tol, speed),
            ("non-finite acceleration", ~np.isfinite(accel), accel),
            ("non-positive length", ~(length > 0.0), length),
        )
        valid = np.ones(ids.shape[0], dtype=bool)
        for category, bad, value in tests:
            for k in np.flatnonzero(bad & valid):
                reasons[int(ids[k])] = f"{category} ({float(value[k]):g})"
            valid &= ~bad
        return valid

    def _lane_of(self, a: IntArray, lat: FloatArray) -> IntArray:
        from_left = self._half_width[a] - lat
        lane = np.floor(from_left / self._lane_width[a]).astype(np.int64) + 1
        clipped: IntArray = np.clip(lane, 1, self._lane_count[a])
        return clipped

    def _why_not(
        self,
        k: int,
        s: FloatArray,
        lat: FloatArray,
        inside: np.ndarray,
        dh: FloatArray,
        objects: Sequence[TrackedObject],
    ) -> str:
        if not self.approaches:
            return "off the map (the map has no approaches)"
        if inside[k].any():
            j = int(np.argmin(np.where(inside[k], dh[k], np.inf)))
            deg = math.degrees(float(dh[k, j]))
            return (
                f"heading off the approach ({deg:.0f} deg off {self.approaches[j].approach_id}, "
                f"tolerance {math.degrees(self.config.heading_tolerance_rad):.0f} deg, "
                f"speed {objects[k].speed_mps:.1f} m/s)"
            )
        near = float(np.min(np.hypot(s[k], lat[k])))
        return (
            f"off the map (no approach within {self._max_upstream:.0f} m upstream; "
            f"nearest stop bar {near:.0f} m away)"
        )

    def _signal(
        self, stamp: float, spat: Mapping[int, SpatSnapshot]
    ) -> tuple[IntArray, FloatArray, FloatArray, tuple[int, ...]]:
        """Per approach: phase, phase elapsed, phase remaining at the frame stamp."""
        na = len(self.approaches)
        phase = np.zeros(na, dtype=np.int64)
        elapsed = np.full(na, np.nan)
        remaining = np.full(na, np.nan)
        stale: list[int] = []
        fresh: dict[int, tuple[SpatSnapshot, float]] = {}
        for iid in self.map.intersection_ids:
            snap = spat.get(iid)
            age = stamp - float(snap.stamp_s) if snap is not None else math.nan
            if snap is None or not (abs(age) <= self.config.spat_staleness_s):
                stale.append(iid)
            else:
                fresh[iid] = (snap, age)
        for j, ap in enumerate(self.approaches):
            got = fresh.get(ap.intersection_id)
            if got is None:
                continue
            snap, age = got
            mv = snap.movement(ap.signal_group)
            if mv is None or mv.phase == PhaseState.UNAVAILABLE:
                continue
            phase[j] = int(mv.phase)
            elapsed[j] = float(mv.time_since_phase_start_s) + age
            left = float(mv.likely_time_to_end_s) - age
            # a stale-but-accepted snapshot can put the planned end in the past: clamp to 0
            remaining[j] = left if math.isnan(left) else max(left, 0.0)
        return phase, elapsed, remaining, tuple(stale)


def associate(
    frame: TrackedObjectFrame,
    spat: Mapping[int, SpatSnapshot],
    intersection_map: IntersectionMap,
    config: AssociationConfig | None = None,
) -> Association:
    """One-shot form of ``ApproachAssociator(map, config).associate(frame, spat)``
    (docs/CONTRACTS.md); keep an ApproachAssociator for a stream of frames."""
    return ApproachAssociator(intersection_map, config).associate(frame, spat)
