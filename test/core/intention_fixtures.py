"""Shared synthetic data and a trained model for the intention tests (cached per session)."""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache

from yieldpred_ros.core.intention import IntentionModel, IntentionTrainingConfig, train_intention
from yieldpred_ros.core.intention.synthetic import SyntheticConfig, synthetic_episodes
from yieldpred_ros.core.tracks import YellowEpisode
from yieldpred_ros.core.types import ApproachState, PhaseState


@cache
def train_episodes() -> tuple[YellowEpisode, ...]:
    return tuple(synthetic_episodes(SyntheticConfig(n_vehicles=300, seed=11)))


@cache
def held_out_episodes() -> tuple[YellowEpisode, ...]:
    return tuple(synthetic_episodes(SyntheticConfig(n_vehicles=200, seed=12)))


@cache
def trained_model() -> IntentionModel:
    return train_intention(train_episodes(), IntentionTrainingConfig())


def yellow_state(**overrides: object) -> ApproachState:
    """A plausible vehicle 40 m from the bar, 1 s into a 3.5 s yellow."""
    base = ApproachState(
        stamp_s=100.0,
        vehicle_id=7,
        intersection_id=1,
        direction=2,
        movement=1,
        lane=1,
        x_m=0.0,
        y_m=-40.0,
        distance_to_stop_bar_m=40.0,
        lateral_offset_m=0.0,
        speed_mps=12.0,
        accel_mps2=-0.5,
        heading_rel_rad=0.0,
        length_m=4.5,
        leader_id=-1,
        gap_m=math.nan,
        leader_speed_mps=math.nan,
        relative_speed_mps=math.nan,
        signal_group=21,
        phase=PhaseState.PROTECTED_CLEARANCE,
        phase_elapsed_s=1.0,
        phase_remaining_s=2.5,
        yellow_elapsed_s=1.0,
        yellow_remaining_s=2.5,
        time_to_intersection_s=40.0 / 12.0,
        speed_limit_mps=15.65,
    )
    return replace(base, **overrides)  # type: ignore[arg-type]
