"""Synthetic yellow episodes: a heterogeneous driver population for tests, CV and benchmarks.

Not a traffic simulator (the SUMO corridor is). Each vehicle is at 0-100 m from the bar at
yellow onset at 8-17 m/s, some behind a leader; after a reaction time it decides by a noisy
rule on TTI vs remaining yellow (shifted by a per-driver bias, more cautious when closing in
on a slower leader, forced to go when stopping would need > 4.5 m/s^2). Stoppers brake to a
point just short of the bar; passers hold or accelerate up to ~1.05 x the limit; a share of
"hesitant" drivers first accelerate and re-decide later (the paper's second case study). The
label follows the paper: STOP iff the front bumper is still short of the bar at yellow end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.tracks import ApproachTrack, YellowEpisode
from yieldpred_ros.core.types import FRAME_PERIOD_S, Intention, PhaseState


@dataclass(frozen=True)
class SyntheticConfig:
    """Population and signal of the synthetic episodes."""

    #: Number of vehicles (one episode each).
    n_vehicles: int = 300
    #: Yellow duration [s].
    yellow_s: float = 3.5
    #: Green rows before the yellow onset [s].
    pre_s: float = 1.0
    #: Red rows after the yellow end [s].
    post_s: float = 1.0
    #: Approach speed limit [m/s].
    speed_limit_mps: float = 15.65
    #: Share of vehicles with a front vehicle.
    leader_fraction: float = 0.4
    #: Share of hesitant drivers (accelerate first, re-decide later).
    hesitant_fraction: float = 0.15
    #: Standard deviation of the measured acceleration noise [m/s^2].
    accel_noise_mps2: float = 0.25
    #: Random seed (vehicle ids are offset by it so sets from different seeds don't collide).
    seed: int = 0


def _sigmoid(x: np.ndarray) -> np.ndarray:
    out: np.ndarray = 1.0 / (1.0 + np.exp(-x))
    return out


def synthetic_episodes(config: SyntheticConfig | None = None) -> list[YellowEpisode]:
    """One labelled YellowEpisode per synthetic vehicle (deterministic for a seed)."""
    c = config or SyntheticConfig()
    if c.n_vehicles < 1 or c.yellow_s <= 0:
        raise ConfigError("n_vehicles must be >= 1 and yellow_s > 0")
    rng = np.random.default_rng(c.seed)
    n, dt, Y, vlim = c.n_vehicles, FRAME_PERIOD_S, c.yellow_s, c.speed_limit_mps
    d0 = rng.uniform(2.0, 100.0, n)
    v0 = rng.uniform(8.0, 17.0, n)
    has_leader = rng.random(n) < c.leader_fraction
    rel0 = np.where(has_leader, rng.normal(0.0, 1.5, n), np.nan)
    gap = np.where(has_leader, rng.uniform(5.0, 70.0, n), np.nan)
    reaction = rng.uniform(0.3, 1.2, n)
    bias = rng.normal(0.5, 0.5, n)  # cautious on average: many who could pass stop
    a_pass = rng.uniform(0.0, 1.5, n)
    stop_short = rng.uniform(0.5, 3.0, n)
    hesitant = rng.random(n) < c.hesitant_fraction
    rethink = rng.uniform(1.0, 2.0, n)
    noise_u = rng.random(n)
    noise_u2 = rng.random(n)

    def decide(d: np.ndarray, v: np.ndarray, remaining: np.ndarray, u: np.ndarray) -> np.ndarray:
        margin = d / np.maximum(v, 0.5) - remaining + bias
        margin = margin + np.where(has_leader & (rel0 < -1.0), 0.4, 0.0)
        p_stop = _sigmoid(margin / 0.3)
        must_go = v**2 / (2.0 * np.maximum(d - v * 0.3, 0.1)) > 4.5
        stop: np.ndarray = (u < p_stop) & ~must_go
        return stop

    stop = decide(d0, v0, np.full(n, Y), noise_u)
    stop = np.where(hesitant, False, stop)
    t_axis = np.round(np.arange(-c.pre_s, Y + c.post_s - 1e-9, dt), 6)
    m = t_axis.size
    D = np.empty((m, n))
    V = np.empty((m, n))
    A = np.empty((m, n))
    G = np.empty((m, n))
    d = d0 + v0 * c.pre_s
    v = v0.copy()
    g = gap.copy()
    v_lead = v0 + rel0
    decided_again = np.zeros(n, dtype=bool)
    for k, t in enumerate(t_axis):
        if t >= 0:
            redo = hesitant & ~decided_again & (t >= rethink)
            if redo.any():
                again = decide(d, v, np.full(n, max(Y - t, 0.0)), noise_u2)
                stop = np.where(redo, again, stop)
                decided_again |= redo
        acting = t >= reaction
        a_stop = -(v**2) / (2.0 * np.maximum(d - stop_short, 0.3))
        a_stop = np.where(v < 0.2, 0.0, np.clip(a_stop, -6.0, 0.0))
        a_go = np.where(v < 1.05 * vlim, a_pass, 0.0)
        a_hes = np.where(hesitant & ~decided_again & (t >= 0), 1.0, 0.0)
        following_plan = acting & ~(hesitant & ~decided_again)
        a = np.where(t < 0, 0.0, np.where(following_plan, np.where(stop, a_stop, a_go), a_hes))
        D[k], V[k], A[k], G[k] = d, v, a, g
        v_new = np.maximum(v + a * dt, 0.0)
        d = d - 0.5 * (v + v_new) * dt
        g = np.maximum(g + (v_lead - 0.5 * (v + v_new)) * dt, 2.0)
        v = v_new
    A_meas = A + rng.normal(0.0, c.accel_noise_mps2, A.shape)
    V_meas = np.maximum(V + rng.normal(0.0, 0.05, V.shape), 0.0)
    end_row = int(np.searchsorted(t_axis, Y - 1e-6))
    episodes: list[YellowEpisode] = []
    for i in range(n):
        t0 = 1000.0 + 60.0 * (i // 8)
        stamp = t0 + t_axis
        in_y = (t_axis >= 0) & (t_axis < Y - 1e-6)
        phase = np.where(
            t_axis < 0,
            int(PhaseState.PROTECTED_MOVEMENT_ALLOWED),
            np.where(in_y, int(PhaseState.PROTECTED_CLEARANCE), int(PhaseState.STOP_AND_REMAIN)),
        ).astype(np.int64)
        vid = 100000 * (c.seed + 1) + i
        dist = D[:, i]
        sp = V_meas[:, i]
        tti = np.where(dist > 0, np.minimum(dist / np.maximum(sp, 0.5), 30.0), 0.0)
        lead_sp = np.full(m, v_lead[i]) if has_leader[i] else np.full(m, np.nan)
        cols: dict[str, np.ndarray] = {
            "stamp_s": stamp,
            "x_m": -dist,
            "y_m": np.zeros(m),
            "distance_to_stop_bar_m": dist,
            "lateral_offset_m": np.zeros(m),
            "speed_mps": sp,
            "accel_mps2": A_meas[:, i],
            "heading_rel_rad": np.zeros(m),
            "gap_m": G[:, i] if has_leader[i] else np.full(m, np.nan),
            "leader_speed_mps": lead_sp,
            "relative_speed_mps": lead_sp - sp,
            "phase_elapsed_s": np.where(t_axis < 0, t_axis + 30.0, np.where(in_y, t_axis, t_axis - Y)),
            "phase_remaining_s": np.where(t_axis < 0, -t_axis, np.where(in_y, Y - t_axis, 30.0)),
            "yellow_elapsed_s": np.where(in_y, t_axis, np.nan),
            "yellow_remaining_s": np.where(in_y, Y - t_axis, np.nan),
            "time_to_intersection_s": tti,
            "speed_limit_mps": np.full(m, vlim),
            "lane": np.ones(m, dtype=np.int64),
            "leader_id": np.full(m, vid + 50000 if has_leader[i] else -1, dtype=np.int64),
            "phase": phase,
        }
        track = ApproachTrack(vid, 1, 2, 1, 21, 4.5, cols)
        d_end = float(dist[min(end_row, m - 1)])
        label = Intention.STOP if d_end > 0.0 else Intention.PASS
        episodes.append(YellowEpisode(track, t0, t0 + Y, t0 + Y + 30.0, label, d_end))
    return episodes
