"""Columnar per-vehicle series on one approach, and yellow-light episodes cut from them.

A track is what perception input produced for one vehicle on one approach, every 0.1 s, as
numpy columns (one row per ``ApproachState``), so learning and evaluation vectorise.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from yieldpred_ros.core.types import ApproachState, FloatArray, IntArray, Intention, PhaseState

#: Float columns of a track, in ApproachState field names.
FLOAT_COLUMNS: tuple[str, ...] = (
    "stamp_s",
    "x_m",
    "y_m",
    "distance_to_stop_bar_m",
    "lateral_offset_m",
    "speed_mps",
    "accel_mps2",
    "heading_rel_rad",
    "gap_m",
    "leader_speed_mps",
    "relative_speed_mps",
    "phase_elapsed_s",
    "phase_remaining_s",
    "yellow_elapsed_s",
    "yellow_remaining_s",
    "time_to_intersection_s",
    "speed_limit_mps",
)
#: Integer columns of a track.
INT_COLUMNS: tuple[str, ...] = ("lane", "leader_id", "phase")

TrackKey = tuple[int, int, int, int]  # vehicle_id, intersection_id, direction, movement


@dataclass(frozen=True)
class ApproachTrack:
    """One vehicle's consecutive approach states on one approach (time ascending)."""

    vehicle_id: int
    intersection_id: int
    direction: int
    movement: int
    signal_group: int
    length_m: float
    columns: dict[str, np.ndarray]

    @property
    def key(self) -> TrackKey:
        return (self.vehicle_id, self.intersection_id, self.direction, self.movement)

    def __len__(self) -> int:
        return int(self.columns["stamp_s"].shape[0])

    def f(self, name: str) -> FloatArray:
        """A float column by ApproachState field name."""
        return self.columns[name]

    def i(self, name: str) -> IntArray:
        """An integer column (lane, leader_id, phase)."""
        return self.columns[name]

    @property
    def t(self) -> FloatArray:
        return self.columns["stamp_s"]

    def index_at(self, stamp_s: float, tol_s: float = 0.051) -> int | None:
        """Row whose stamp is within ``tol_s`` of ``stamp_s``, or None."""
        t = self.t
        k = int(np.searchsorted(t, stamp_s))
        best: int | None = None
        for j in (k - 1, k):
            close = 0 <= j < len(t) and abs(t[j] - stamp_s) <= tol_s
            if close and (best is None or abs(t[j] - stamp_s) < abs(t[best] - stamp_s)):
                best = j
        return best

    def state(self, row: int) -> ApproachState:
        """Row ``row`` as an ApproachState."""
        c = self.columns
        kw: dict[str, object] = {name: float(c[name][row]) for name in FLOAT_COLUMNS}
        return ApproachState(
            vehicle_id=self.vehicle_id,
            intersection_id=self.intersection_id,
            direction=self.direction,
            movement=self.movement,
            lane=int(c["lane"][row]),
            leader_id=int(c["leader_id"][row]),
            phase=PhaseState(int(c["phase"][row])),
            signal_group=self.signal_group,
            length_m=self.length_m,
            **kw,  # type: ignore[arg-type]
        )

    def states(self) -> list[ApproachState]:
        return [self.state(r) for r in range(len(self))]

    @classmethod
    def from_states(cls, states: Sequence[ApproachState]) -> ApproachTrack:
        """Build from states of one vehicle on one approach (sorted by time here)."""
        if not states:
            raise ValueError("a track needs at least one approach state")
        ordered = sorted(states, key=lambda s: s.stamp_s)
        first = ordered[0]
        cols: dict[str, np.ndarray] = {
            name: np.fromiter((getattr(s, name) for s in ordered), dtype=np.float64, count=len(ordered))
            for name in FLOAT_COLUMNS
        }
        cols["lane"] = np.fromiter((s.lane for s in ordered), dtype=np.int64, count=len(ordered))
        cols["leader_id"] = np.fromiter((s.leader_id for s in ordered), dtype=np.int64, count=len(ordered))
        cols["phase"] = np.fromiter((int(s.phase) for s in ordered), dtype=np.int64, count=len(ordered))
        return cls(
            vehicle_id=first.vehicle_id,
            intersection_id=first.intersection_id,
            direction=first.direction,
            movement=first.movement,
            signal_group=first.signal_group,
            length_m=first.length_m,
            columns=cols,
        )

    def slice(self, start: int, stop: int) -> ApproachTrack:
        """Rows [start, stop) as a new track."""
        return ApproachTrack(
            self.vehicle_id,
            self.intersection_id,
            self.direction,
            self.movement,
            self.signal_group,
            self.length_m,
            {k: v[start:stop] for k, v in self.columns.items()},
        )


@dataclass(frozen=True)
class YellowEpisode:
    """A vehicle on a through approach when its signal turned yellow, with its outcome.

    ``label`` follows the paper: STOP if at the end of the yellow the front bumper is farther
    than the labelling threshold from the stop bar, PASS otherwise.
    """

    track: ApproachTrack
    yellow_start_s: float
    yellow_end_s: float
    red_end_s: float
    label: Intention
    distance_at_yellow_end_m: float

    @property
    def vehicle_id(self) -> int:
        return self.track.vehicle_id

    def yellow_rows(self) -> np.ndarray:
        """Indices of the track rows during this yellow (the paper's 0.1 s evaluation points)."""
        t = self.track.t
        return np.flatnonzero((t >= self.yellow_start_s - 1e-6) & (t < self.yellow_end_s - 1e-6))


def _field_names() -> set[str]:
    return {f.name for f in fields(ApproachState)}


assert set(FLOAT_COLUMNS) | set(INT_COLUMNS) <= _field_names()


def is_test_vehicle(vehicle_id: int, test_fraction: float, salt: str = "yieldpred") -> bool:
    """Deterministic train/test assignment by vehicle id (same answer on every machine)."""
    digest = hashlib.sha256(f"{salt}:{vehicle_id}".encode()).digest()
    u = int.from_bytes(digest[:8], "big") / 2**64
    return u < test_fraction
