"""The three node stages chained in one loop, for bags: what the live nodes compute, offline.

Perception input (association) -> intention -> trajectory, frame by frame in data time, with
the trajectory stage on the same ``period_s`` cadence as the trajectory node (the first frame
of every slot of the data-time grid, ``core.cadence``). The demo and the end-to-end
test compare what the live nodes recorded with this, so any difference is the transport's.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from yieldpred_ros.core.acceleration import AccelerationEstimator
from yieldpred_ros.core.association import ApproachAssociator, AssociationConfig
from yieldpred_ros.core.cadence import cadence_slot
from yieldpred_ros.core.geometry import IntersectionMap
from yieldpred_ros.core.types import (
    ApproachState,
    IntentionEstimate,
    PredictedTrajectory,
    SpatSnapshot,
    TrackedObjectFrame,
)


@dataclass
class PipelineStep:
    """Outputs of one input frame; ``trajectories`` is None on frames without a prediction."""

    stamp_s: float
    states: list[ApproachState]
    intentions: list[IntentionEstimate]
    trajectories: list[PredictedTrajectory] | None = None


@dataclass
class OfflinePipeline:
    """Association, intention model and trajectory predictor over a stream of frames."""

    map: IntersectionMap
    intention_model: Any
    predictor: Any | None = None
    period_s: float = 0.5
    assoc_config: AssociationConfig | None = None
    _associator: ApproachAssociator = field(init=False)
    _accel: AccelerationEstimator = field(init=False)
    _last_slot: int | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self._associator = ApproachAssociator(self.map, self.assoc_config)
        self._accel = AccelerationEstimator()

    def step(self, frame: TrackedObjectFrame, spat: Mapping[int, SpatSnapshot]) -> PipelineStep:
        association = self._associator.associate(self._accel.fill(frame), spat)
        states = list(association.states)
        intentions = list(self.intention_model.predict(states))
        out = PipelineStep(frame.stamp_s, states, intentions)
        if self.predictor is None:
            return out
        self.predictor.observe(states)
        slot = cadence_slot(frame.stamp_s, self.period_s)
        if self._last_slot is None or slot > self._last_slot:
            self._last_slot = slot
            by_vehicle = {e.vehicle_id: e for e in intentions}
            out.trajectories = list(self.predictor.predict(states, by_vehicle, frame.stamp_s))
            self.predictor.expire(frame.stamp_s)
        return out

    def run(
        self, frames: Iterable[tuple[TrackedObjectFrame, Mapping[int, SpatSnapshot]]]
    ) -> Iterator[PipelineStep]:
        for frame, spat in frames:
            yield self.step(frame, spat)
