"""A small synthetic signalised approach for tests and benchmarks (no SUMO needed).

IDM drivers with individual desired speed, acceleration and comfortable deceleration on a
two-lane eastbound approach with a fixed-time signal. At yellow onset each driver stops if
it can at its comfortable deceleration, otherwise it goes; a stopping driver sees a standing
virtual obstacle at the bar until the red ends. Lateral motion is a slow, small wander so
the heading features are not all zero. Every vehicle's true driving style differs, which is
what the per-driver lambda is meant to capture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from yieldpred_ros.core.geometry import Approach, IntersectionMap
from yieldpred_ros.core.tracks import FLOAT_COLUMNS, ApproachTrack, YellowEpisode
from yieldpred_ros.core.types import Intention, PhaseState


@dataclass(frozen=True)
class SyntheticScene:
    """Tracks, yellow episodes and the map of one synthetic run."""

    map: IntersectionMap
    tracks: list[ApproachTrack]
    episodes: list[YellowEpisode]

    def track_of(self, vehicle_id: int, stamp_s: float) -> ApproachTrack | None:
        for t in self.tracks:
            if t.vehicle_id == vehicle_id and t.t[0] - 1e-6 <= stamp_s <= t.t[-1] + 1e-6:
                return t
        return None


def synthetic_approach() -> Approach:
    return Approach(1, 1, 1, ((0.0, 3.6), (0.0, -3.6)), 15.6, lane_count=2, lane_width_m=3.6)


def simulate_scene(
    seed: int, duration_s: float = 260.0, green_s: float = 30.0, yellow_s: float = 3.5, red_s: float = 25.0
) -> SyntheticScene:
    """Run the approach for ``duration_s`` (10 Hz) with signal cycle green/yellow/red."""
    rng = np.random.default_rng(seed)
    ap = synthetic_approach()
    dt, length, s_start, s_end = 0.1, 4.5, -150.0, 30.0
    cycle = green_s + yellow_s + red_s
    lanes = {1: 1.8, 2: -1.8}
    next_arrival = {k: rng.uniform(0.0, 3.0) for k in lanes}
    veh: dict[int, dict[str, float]] = {}
    rows: dict[int, list[list[float]]] = {}
    next_id = 1

    def phase_at(t: float) -> tuple[PhaseState, float, float]:
        c = t % cycle
        if c < green_s:
            return PhaseState.PROTECTED_MOVEMENT_ALLOWED, c, green_s - c
        if c < green_s + yellow_s:
            return PhaseState.PROTECTED_CLEARANCE, c - green_s, green_s + yellow_s - c
        return PhaseState.STOP_AND_REMAIN, c - green_s - yellow_s, cycle - c

    steps = round(duration_s / dt)
    prev_phase = PhaseState.PROTECTED_MOVEMENT_ALLOWED
    for k in range(steps):
        t = k * dt
        phase, elapsed, remaining = phase_at(t)
        for lane, lat in lanes.items():
            if t >= next_arrival[lane]:
                ahead = [v for v in veh.values() if v["lane"] == lane and v["s"] < s_start + 20.0]
                if not ahead:
                    vd = rng.uniform(11.0, 16.5)
                    veh[next_id] = {
                        "lane": lane, "lat0": lat, "s": s_start, "v": vd * rng.uniform(0.85, 1.0), "a": 0.0,
                        "vd": vd, "amax": rng.uniform(1.0, 2.2), "b": rng.uniform(1.5, 3.5),
                        "T": rng.uniform(1.0, 1.8), "ph": rng.uniform(0, 2 * math.pi),
                        "wamp": rng.uniform(0.0, 0.3), "stop": -1.0, "l": lat, "go": rng.uniform(0.7, 1.2),
                    }
                    rows[next_id] = []
                    next_id += 1
                next_arrival[lane] = t + rng.uniform(2.0, 6.0)
        if phase.is_yellow and not prev_phase.is_yellow:
            for v in veh.values():
                if v["s"] < 0.0:
                    need = v["v"] ** 2 / (2.0 * v["b"])
                    reach = v["v"] * yellow_s * v["go"]
                    v["stop"] = 0.0 if (-v["s"] < reach or -v["s"] < need) else 1.0
        if phase.is_green:
            for v in veh.values():
                v["stop"] = -1.0
        prev_phase = phase
        # IDM step, front to back per lane
        for lane in lanes:
            order = sorted((i for i, v in veh.items() if v["lane"] == lane), key=lambda i: -veh[i]["s"])
            for j, i in enumerate(order):
                v = veh[i]
                gap, dv = math.inf, 0.0
                if j > 0:
                    ld = veh[order[j - 1]]
                    gap, dv = ld["s"] - length - v["s"], v["v"] - ld["v"]
                red_ahead = (phase.is_red or (phase.is_yellow and v["stop"] == 1.0)) and v["s"] < -0.5
                if red_ahead and v["stop"] != 0.0:
                    g2 = -1.0 - v["s"]
                    if g2 < gap:
                        gap, dv = g2, v["v"]
                s_star = 2.0 + v["v"] * v["T"] + v["v"] * dv / (2.0 * math.sqrt(v["amax"] * v["b"]))
                acc = v["amax"] * (1.0 - (v["v"] / v["vd"]) ** 4)
                if math.isfinite(gap):
                    acc -= v["amax"] * (max(s_star, 0.0) / max(gap, 0.1)) ** 2
                acc = max(-7.0, min(acc, v["amax"]))
                v["a"] = 0.7 * v["a"] + 0.3 * acc  # first-order lag: finite jerk
                v["v"] = max(0.0, v["v"] + v["a"] * dt)
                v["s"] += v["v"] * dt
                v["l"] = v["lat0"] + v["wamp"] * math.sin(0.15 * v["s"] + v["ph"])
        for lane in lanes:
            order = sorted((i for i, v in veh.items() if v["lane"] == lane), key=lambda i: -veh[i]["s"])
            for j, i in enumerate(order):
                v = veh[i]
                lid, gap, lsp = -1, math.nan, math.nan
                if j > 0:
                    ld = veh[order[j - 1]]
                    lid, gap, lsp = order[j - 1], ld["s"] - length - v["s"], ld["v"]
                psi = math.atan(v["wamp"] * 0.15 * math.cos(0.15 * v["s"] + v["ph"]))
                yel_el = elapsed if phase.is_yellow else math.nan
                yel_rem = remaining if phase.is_yellow else math.nan
                dist = -v["s"]
                tti = dist / v["v"] if v["v"] > 0.1 and dist > 0 else math.inf
                rows[i].append([
                    t, v["s"], v["l"], dist, v["l"], v["v"], v["a"], psi, gap, lsp,
                    (v["v"] - lsp) if lid >= 0 else math.nan, elapsed, remaining, yel_el, yel_rem, tti,
                    ap.speed_limit_mps, float(ap.lane_of(v["l"])), float(lid), float(int(phase)),
                ])
        for i in [i for i, v in veh.items() if v["s"] > s_end]:
            del veh[i]
    tracks: list[ApproachTrack] = []
    for i, r in rows.items():
        if len(r) < 5:
            continue
        arr = np.asarray(r, dtype=np.float64)
        cols: dict[str, np.ndarray] = {name: arr[:, c] for c, name in enumerate(FLOAT_COLUMNS)}
        nf = len(FLOAT_COLUMNS)
        cols["lane"] = arr[:, nf].astype(np.int64)
        cols["leader_id"] = arr[:, nf + 1].astype(np.int64)
        cols["phase"] = arr[:, nf + 2].astype(np.int64)
        tracks.append(ApproachTrack(i, 1, 1, 1, ap.signal_group, length, cols))
    episodes: list[YellowEpisode] = []
    n_cycles = int(duration_s // cycle)
    for c in range(n_cycles + 1):
        y0 = c * cycle + green_s
        y1, r1 = y0 + yellow_s, y0 + yellow_s + red_s
        if r1 > duration_s - 5.0:
            break
        for tr in tracks:
            r0 = tr.index_at(y0)
            re = tr.index_at(y1)
            if r0 is None or re is None:
                continue
            d0 = tr.f("distance_to_stop_bar_m")[r0]
            if not 0.0 < d0 < 80.0:
                continue
            d_end = float(tr.f("distance_to_stop_bar_m")[re])
            label = Intention.STOP if d_end > 2.0 else Intention.PASS
            episodes.append(YellowEpisode(tr, y0, y1, r1, label, d_end))
    return SyntheticScene(IntersectionMap((ap,)), tracks, episodes)
