"""Demonstrations of driving on green, for a third weight set beyond the paper's two.

The paper learns theta_pass and theta_stop from yellow-light trajectories only. A roadside unit
predicts every vehicle, and most of them, most of the time, are following a leader on green --
a regime the yellow-pass demonstrations hardly contain (a vehicle that goes on yellow seldom
has a close leader). Trained on those alone, the pass weights price car following so high that
a follower on green is predicted to brake away from its leader (measured on the sample: 7.5 m
behind the truth after 3 s, twice the constant-velocity error). theta_green is learned by the
same Algorithm 1 with the pass-mode features on windows that stay green over the horizon, and
the predictor uses it for the pass mode of vehicles on green or already past the stop bar.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from yieldpred_ros.core.tracks import ApproachTrack, is_test_vehicle
from yieldpred_ros.core.trajectory.features import FeatureEvaluator
from yieldpred_ros.core.trajectory.irl import Demonstration, IrlConfig, demo_reference, leader_rear_future
from yieldpred_ros.core.trajectory.optimizer import ProblemInput
from yieldpred_ros.core.types import Intention, PhaseState

TrackLookup = Callable[[int, float], ApproachTrack | None]

_GREEN = (int(PhaseState.PERMISSIVE_MOVEMENT_ALLOWED), int(PhaseState.PROTECTED_MOVEMENT_ALLOWED))


def green_demonstrations(
    tracks: Sequence[ApproachTrack],
    lookup: TrackLookup,
    cfg: IrlConfig,
    max_demos: int,
    share: float = 0.1,
    salt: str = "green",
) -> list[Demonstration]:
    """Pass-mode demonstrations: 3 s windows every ``window_step_s`` that stay green, upstream
    of the stop bar at their start, of a deterministic ``share`` of the vehicles (by id hash),
    evenly thinned to ``max_demos``."""
    n = cfg.optimizer.horizon_steps
    stride = max(1, round(cfg.window_step_s / cfg.optimizer.dt_s))
    evaluator = FeatureEvaluator(n, cfg.optimizer.features)
    out: list[Demonstration] = []
    for tr in tracks:
        if len(tr) <= n or not is_test_vehicle(tr.vehicle_id, share, salt):
            continue
        t = tr.t
        s = -tr.f("distance_to_stop_bar_m")
        v, a = tr.f("speed_mps"), tr.f("accel_mps2")
        lat, psi = tr.f("lateral_offset_m"), tr.f("heading_rel_rad")
        green = np.isin(tr.i("phase"), _GREEN)
        for r in range(0, len(tr) - n, stride):
            window = slice(r, r + 1 + n)
            if s[r] > 0.0 or not green[window].all():
                continue
            if not (np.all(np.isfinite(s[window])) and np.all(np.isfinite(v[window]))):
                continue
            fut = slice(r + 1, r + 1 + n)
            lid = int(tr.i("leader_id")[r])
            lead = leader_rear_future(lookup(lid, float(t[r])), t[fut]) if lid >= 0 else None
            prob = ProblemInput(
                x0=float(s[r]),
                y0=float(lat[r]),
                v0=float(v[r]),
                a0=float(a[r]),
                psi0=float(psi[r]),
                v_lim=float(tr.f("speed_limit_mps")[r]),
                weights=np.zeros(6),
                lead_rear=lead,
                x_queue=0.0,
                i_launch=0,
                cap=False,
                v_ref=demo_reference(t, v, r, float(tr.f("speed_limit_mps")[r]), cfg),
            )
            f = evaluator(s[fut], v[fut], a[fut], psi[fut], lead, prob.v_target, 0.0, np.zeros(n))
            out.append(
                Demonstration(
                    Intention.PASS, prob, s[fut].copy(), lat[fut].copy(), f, tr.vehicle_id, float(t[r])
                )
            )
    if len(out) > max_demos:
        idx = np.linspace(0, len(out) - 1, max_demos).round().astype(int)
        out = [out[i] for i in idx]
    return out
