"""When the trajectory stage predicts: on a fixed grid of data time, not "period after the last".

Slot k covers [k * period, (k + 1) * period); the first frame of each new slot triggers a
prediction. Anchoring to the grid (not to the last prediction) means a dropped or late frame
shifts one prediction by a frame instead of shifting every later one, so a live node and the
offline pipeline predict at the same instants.
"""

from __future__ import annotations

import math


def cadence_slot(stamp_s: float, period_s: float) -> int:
    """Index of the prediction slot holding ``stamp_s`` (microsecond-rounded, so 0.1 s frames
    that are a hair below a boundary in floating point fall in the slot they name)."""
    stamp_us = round(stamp_s * 1e6)
    period_us = max(1, round(period_s * 1e6))
    return math.floor(stamp_us / period_us)
