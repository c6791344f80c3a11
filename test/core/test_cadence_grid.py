"""The prediction cadence is a fixed data-time grid, so a missing frame moves one prediction only."""

from __future__ import annotations

from yieldpred_ros.core.cadence import cadence_slot


def _instants(stamps: list[float], period: float) -> list[float]:
    out, last = [], None
    for t in stamps:
        k = cadence_slot(t, period)
        if last is None or k > last:
            out.append(round(t, 1))
            last = k
    return out


def test_every_half_second_on_the_grid() -> None:
    stamps = [1118846980.0 + 0.1 * i for i in range(31)]
    assert _instants(stamps, 0.5) == [round(1118846980.0 + 0.5 * i, 1) for i in range(7)]


def test_a_dropped_frame_shifts_only_its_own_prediction() -> None:
    stamps = [1118846980.0 + 0.1 * i for i in range(31) if i != 5]
    got = _instants(stamps, 0.5)
    assert got[1] == round(1118846980.6, 1)  # the 0.5 frame is missing: 0.6 instead
    assert got[2:] == [round(1118846980.0 + 0.5 * i, 1) for i in range(2, 7)]


def test_float_noise_below_a_boundary_counts_as_the_boundary() -> None:
    assert cadence_slot(0.1 * 5, 0.5) == 1
    assert cadence_slot(1118846980.5 - 1e-9, 0.5) == cadence_slot(1118846980.5, 0.5)
