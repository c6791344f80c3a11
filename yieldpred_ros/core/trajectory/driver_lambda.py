"""Per-vehicle driver characteristic lambda, updated online (paper IV-C), with expiry.

Every ``update_period_s`` a vehicle's lambda is re-chosen among candidates around the current
value: each candidate's prediction from where the vehicle was ``window_s`` ago is compared
(ED, eq. 15) with where it actually went, and the closest wins. The next prediction uses the
new value. Efficiency weights (f1, f6) scale by ``2 lambda``, smoothness (f2) by
``2 (1 - lambda)`` (``weights_file.lambda_scale``), so 0.5 is the learned average driver.
The state lives here, keyed by vehicle id, so any caller (node, evaluation) shares it.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from yieldpred_ros.core.types import ApproachState, FloatArray


@dataclass(frozen=True)
class DriverLambdaConfig:
    """Sampling of lambda."""

    initial: float = 0.5
    """lambda of a vehicle never updated (the learned average driver)."""
    step: float = 0.15
    """Candidates are lambda - step, lambda, lambda + step (clipped to the bounds)."""
    bounds: tuple[float, float] = (0.05, 0.95)
    """Range of lambda."""
    update_period_s: float = 0.5
    """How often one vehicle's lambda is re-chosen [s]: every prediction cycle. Updating half the
    vehicles per cycle (1.0 s, staggered by id parity, ``stagger_s = 0.5``) halves the lambda
    solves but costs accuracy: on a development split of bag1 (20 episodes outside the
    training subset) all-vehicles ADE 0.689 m every 0.5 s vs 0.712 m staggered, yellow ADE
    1.131 vs 1.162 m (the standing-queue shortcut changed neither by more than 3e-4 m)."""
    stagger_s: float = 0.0
    """> 0: a vehicle's first update waits for its half, even ids in even multiples of this,
    odd ids in odd ones [s] (use with ``update_period_s = 2 stagger_s``). 0: no stagger."""
    window_s: float = 1.0
    """Length of the observed stretch the candidates are compared on [s]."""
    history_s: float = 2.0
    """How much history is kept per vehicle [s]."""
    expiry_s: float = 3.0
    """A vehicle not observed for this long is forgotten [s]."""


def euclidean_distance(x1: FloatArray, y1: FloatArray, x2: FloatArray, y2: FloatArray) -> float:
    """ED of eq. (15): mean point-wise Euclidean distance."""
    d = np.hypot(x1 - x2, y1 - y2)
    return float(d.sum()) / d.size if d.size else math.nan  # np.mean's sum, without its overhead


#: (lambda, past state, stamps of the window points) -> predicted (s, l) at those points
CandidatePredictor = Callable[[float, ApproachState, FloatArray], "tuple[FloatArray, FloatArray] | None"]


class DriverLambdaTracker:
    """History and lambda of every vehicle seen."""

    def __init__(self, config: DriverLambdaConfig | None = None) -> None:
        self.config = config or DriverLambdaConfig()
        self._hist: dict[int, deque[ApproachState]] = {}
        self._lam: dict[int, float] = {}
        self._last_update: dict[int, float] = {}
        self._last_seen: dict[int, float] = {}
        self._columns: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}

    def __len__(self) -> int:
        return len(self._hist)

    def observe(self, state: ApproachState) -> None:
        h = self._hist.setdefault(state.vehicle_id, deque())
        if h and state.stamp_s <= h[-1].stamp_s + 1e-9:
            return
        h.append(state)
        while h and h[0].stamp_s < state.stamp_s - self.config.history_s - 1e-6:
            h.popleft()
        self._last_seen[state.vehicle_id] = state.stamp_s
        self._columns.pop(state.vehicle_id, None)

    def history(self, vehicle_id: int) -> list[ApproachState]:
        return list(self._hist.get(vehicle_id, ()))

    def columns(self, vehicle_id: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(stamps, speeds, rear-bumper s) of the vehicle's history, oldest first, built once
        per observation (a cycle reads them for the reference speed, the speed trend and as a
        follower's observed leader). Shared by every caller until the next one: do not write to
        them (left writeable: the compiled kernels would need a read-only variant each)."""
        got = self._columns.get(vehicle_id)
        if got is None:
            hist = self._hist.get(vehicle_id, ())
            rows = np.array(
                [(h.stamp_s, h.speed_mps, -h.distance_to_stop_bar_m - h.length_m) for h in hist],
                dtype=np.float64,
            ).reshape(-1, 3)
            cols = rows.T.copy()  # one block, each column contiguous
            got = self._columns[vehicle_id] = (cols[0], cols[1], cols[2])
        return got

    def value(self, vehicle_id: int) -> float:
        return self._lam.get(vehicle_id, self.config.initial)

    def last_update(self, vehicle_id: int) -> float:
        """When this vehicle's lambda was last re-chosen (-inf: never) [s]."""
        return self._last_update.get(vehicle_id, -math.inf)

    def due(self, vehicle_id: int, now_s: float) -> bool:
        last = self._last_update.get(vehicle_id)
        if last is None:
            if self.config.stagger_s <= 0.0:
                return True
            # first update in the vehicle's half: even ids in even stagger slots, odd in odd
            slot = math.floor(now_s / self.config.stagger_s + 1e-6)
            return slot % 2 == vehicle_id % 2
        return now_s - last >= self.config.update_period_s - 1e-6

    def candidates(self, vehicle_id: int) -> list[float]:
        lo, hi = self.config.bounds
        lam = self.value(vehicle_id)
        vals = {round(min(max(lam + d, lo), hi), 6) for d in (-self.config.step, 0.0, self.config.step)}
        return sorted(vals)

    def update(self, vehicle_id: int, now_s: float, predict: CandidatePredictor) -> float | None:
        """Re-choose lambda from the last ``window_s`` of history; None if too little history."""
        hist = self.history(vehicle_id)
        self._last_update[vehicle_id] = now_s
        start_t = now_s - self.config.window_s
        past = [s for s in hist if s.stamp_s >= start_t - 0.051]
        if len(past) < 3 or past[0].stamp_s > start_t + 0.051:
            return None
        start, after = past[0], past[1:]
        stamps = np.array([s.stamp_s for s in after])
        xs = np.array([-s.distance_to_stop_bar_m for s in after])
        ys = np.array([s.lateral_offset_m for s in after])
        best, best_ed = self.value(vehicle_id), np.inf
        # current value first: it wins ties, and each solve warm-starts from the previous one
        for lam in sorted(self.candidates(vehicle_id), key=lambda c: abs(c - self.value(vehicle_id))):
            pred = predict(lam, start, stamps)
            if pred is None:
                continue
            ed = euclidean_distance(pred[0], pred[1], xs, ys)
            if ed < best_ed - 1e-9:
                best, best_ed = lam, ed
        self._lam[vehicle_id] = best
        return best

    def take(self, vehicle_id: int) -> tuple[float | None, float | None]:
        """Remove and return (lambda, time of its last update) of one vehicle, None where it has
        none, for another tracker to carry on with (``give``); its observed history stays."""
        return self._lam.pop(vehicle_id, None), self._last_update.pop(vehicle_id, None)

    def give(self, vehicle_id: int, lam: float | None, last_update_s: float | None) -> None:
        """Carry on with a vehicle's lambda and update time from another tracker (``take``)."""
        if lam is not None:
            self._lam[vehicle_id] = lam
        if last_update_s is not None:
            self._last_update[vehicle_id] = last_update_s

    def expire(self, now_s: float) -> list[int]:
        """Forget vehicles not seen for ``expiry_s``; returns their ids."""
        gone = [v for v, t in self._last_seen.items() if now_s - t > self.config.expiry_s]
        for v in gone:
            self._hist.pop(v, None)
            self._columns.pop(v, None)
            self._lam.pop(v, None)
            self._last_update.pop(v, None)
            self._last_seen.pop(v, None)
        return gone
