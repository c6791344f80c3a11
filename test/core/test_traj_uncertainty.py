"""Per-point position uncertainty: the fit recovers known sigmas (also under a mode mixture),
covariances are symmetric PSD and turn with the heading, and bad model files are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from yieldpred_ros.core.errors import ModelFileError
from yieldpred_ros.core.trajectory.uncertainty import (
    ANY,
    FitConfig,
    ResidualSet,
    UncertaintyModel,
    fit_uncertainty,
    rotate,
)
from yieldpred_ros.core.types import ApproachState, Intention, PhaseState, PredictedTrajectory

H = 0.1 * np.arange(1, 31)


def _gaussian_rows(rng: np.random.Generator, m: int, along: tuple[float, float], cross: tuple[float, float]):
    sa, sc = along[0] + along[1] * H, cross[0] + cross[1] * H
    return rng.standard_normal((m, 30)) * sa, rng.standard_normal((m, 30)) * sc


def _single_mode_set(rng: np.random.Generator, m: int) -> ResidualSet:
    """Pass-mode predictions on green: fast ones (band 3) and standing-ish ones (band 0)."""
    ea1, ec1 = _gaussian_rows(rng, m, (0.2, 0.5), (0.1, 0.05))
    ea0, ec0 = _gaussian_rows(rng, m, (0.15, 0.1), (0.12, 0.02))
    return ResidualSet(
        instant=np.arange(2 * m),
        mode=np.zeros(2 * m, dtype=np.int64),
        signal=np.zeros(2 * m, dtype=np.int64),
        band=np.r_[np.full(m, 3), np.zeros(m, dtype=np.int64)],
        weight=np.ones(2 * m),
        along=np.vstack([ea1, ea0]),
        cross=np.vstack([ec1, ec0]),
        horizon_s=H,
    )


def _curve(model: UncertaintyModel, mode: int, signal: int, band: int) -> tuple[np.ndarray, np.ndarray]:
    sa, sc = model.sigmas(np.array([mode]), np.array([signal]), np.array([band]), H)
    return sa[0], sc[0]


def test_fit_recovers_known_sigmas_and_gaussian_needs_no_inflation() -> None:
    rng = np.random.default_rng(3)
    model = fit_uncertainty(_single_mode_set(rng, 4000))
    for band, along, cross in ((3, (0.2, 0.5), (0.1, 0.05)), (0, (0.15, 0.1), (0.12, 0.02))):
        sa, sc = _curve(model, 0, 0, band)
        np.testing.assert_allclose(sa, along[0] + along[1] * H, rtol=0.05)
        np.testing.assert_allclose(sc, cross[0] + cross[1] * H, rtol=0.05)
    fitted = {b.key(): b for b in model.bins}
    k0, k1 = fitted[("pass", "green", 3)].inflation_along
    assert abs(k0 - 1.0) < 0.05 and abs(k1) < 0.03  # Gaussian data: calibrated as it is
    # a cell never seen in training (stop on red) falls back to the pooled bin, which exists
    assert model.table_source[(1 * 5 + 2) * 4 + 3] == f"{ANY}/{ANY}/{ANY}"


def test_em_keeps_the_wrong_mode_out_of_the_fit() -> None:
    """Two modes 30 m apart with probabilities 0.6 / 0.4; the truth follows one of them. The
    residuals of the mode the vehicle did not follow must not blow up either mode's sigma."""
    rng = np.random.default_rng(5)
    m = 3000
    ea, ec = _gaussian_rows(rng, m, (0.3, 0.4), (0.1, 0.05))
    follows_pass = rng.random(m) < 0.6
    offset = 30.0 * H / H[-1] + 5.0
    rows = []
    for i in range(m):
        for mode, p in ((0, 0.6), (1, 0.4)):
            truth_here = follows_pass[i] == (mode == 0)
            rows.append(
                (i, mode, p, ea[i] + (0.0 if truth_here else (offset if mode == 1 else -offset)), ec[i])
            )
    r = ResidualSet(
        instant=np.array([x[0] for x in rows]),
        mode=np.array([x[1] for x in rows]),
        signal=np.ones(len(rows), dtype=np.int64),
        band=np.full(len(rows), 2),
        weight=np.array([x[2] for x in rows]),
        along=np.vstack([x[3] for x in rows]),
        cross=np.vstack([x[4] for x in rows]),
        horizon_s=H,
    )
    model = fit_uncertainty(r, FitConfig(min_predictions=100))
    for mode in (0, 1):
        sa, sc = _curve(model, mode, 1, 2)
        np.testing.assert_allclose(sa, 0.3 + 0.4 * H, rtol=0.08)
        np.testing.assert_allclose(sc, 0.1 + 0.05 * H, rtol=0.08)


def test_covariance_is_symmetric_psd_and_turns_with_the_heading() -> None:
    sa, sc = np.array([[2.0]]), np.array([[0.5]])
    east = rotate(sa, sc, np.array([[0.0]]))[0, 0]
    north = rotate(sa, sc, np.array([[math.pi / 2]]))[0, 0]
    np.testing.assert_allclose(east, np.diag([4.0, 0.25]), atol=1e-12)
    np.testing.assert_allclose(north, np.diag([0.25, 4.0]), atol=1e-12)
    rng = np.random.default_rng(1)
    psi = rng.uniform(-math.pi, math.pi, (50, 30))
    cov = rotate(rng.uniform(0.05, 3, (50, 30)), rng.uniform(0.05, 3, (50, 30)), psi)
    np.testing.assert_allclose(cov, np.swapaxes(cov, -1, -2))
    assert np.linalg.eigvalsh(cov).min() > 0
    # the long axis points along the heading
    c = rotate(np.array([3.0]), np.array([0.2]), np.array([0.7]))[0]
    _, v = np.linalg.eigh(c)
    assert abs(abs(float(v[:, 1] @ [math.cos(0.7), math.sin(0.7)])) - 1.0) < 1e-9


def _state(speed: float, phase: PhaseState = PhaseState.PROTECTED_MOVEMENT_ALLOWED) -> ApproachState:
    return ApproachState(
        100.0, 7, 1, 2, 1, 1, 0.0, 0.0, 40.0, 0.0, speed, 0.0, 0.0, 4.5, 0, math.nan, math.nan,
        math.nan, 21, phase, 3.0, 20.0, math.nan, math.nan, 4.0, 15.6,
    )  # fmt: skip


def test_apply_sets_point_and_initial_covariances_along_the_path() -> None:
    model = fit_uncertainty(_single_mode_set(np.random.default_rng(2), 800))
    psi = np.full(30, math.pi / 2)  # driving north: along-track is y
    p = PredictedTrajectory(
        7, 100.0, Intention.PASS, 1.0, 0.5, 0.1, H, np.zeros(30), 12.0 * H, 40 - 12 * H,
        np.full(30, 12.0), np.zeros(30), psi,
    )  # fmt: skip
    (out,) = model.apply([p], {7: _state(12.0)})
    assert out.position_cov is not None and out.position_cov.shape == (30, 2, 2)
    assert out.initial_position_cov is not None
    sa, sc = _curve(model, 0, 0, 3)
    np.testing.assert_allclose(out.position_cov[:, 1, 1], sa**2)
    np.testing.assert_allclose(out.position_cov[:, 0, 0], sc**2)
    assert out.initial_position_cov[1, 1] < out.position_cov[0, 1, 1]
    # a vehicle without a state keeps no covariance rather than a made-up one
    (bare,) = model.apply([p], {})
    assert bare.position_cov is None


def test_file_round_trip_and_one_sentence_errors(tmp_path) -> None:  # type: ignore[no-untyped-def]
    model = fit_uncertainty(_single_mode_set(np.random.default_rng(4), 500))
    path = tmp_path / "trajectory_uncertainty.json"
    model.save(path)
    back = UncertaintyModel.load(path)
    np.testing.assert_array_equal(back.table, model.table)
    good = model.to_dict()

    def broken(edit) -> str:  # type: ignore[no-untyped-def]
        doc = model.to_dict()
        edit(doc)
        with pytest.raises(ModelFileError) as exc:
            UncertaintyModel.from_dict(doc, "u.json")
        text = str(exc.value)
        assert text.startswith("u.json") and "\n" not in text
        return text

    assert "format" in broken(lambda d: d.update(format="other"))
    assert "bins[0].mode" in broken(lambda d: d["bins"][0].update(mode="maybe"))
    assert "bins[0].along" in broken(lambda d: d["bins"][0].update(along=[0.1, -1.0, 0.0]))
    assert "bins[0].inflation_along" in broken(lambda d: d["bins"][0].update(inflation_along=[0.0, 0.1]))
    assert "bins[0].inflation_cross" in broken(lambda d: d["bins"][0].update(inflation_cross=1.0))
    assert "speed_band" in broken(lambda d: d["bins"][0].update(speed_band=9))
    assert "any/any/any" in broken(lambda d: d.update(bins=[b for b in d["bins"] if b["mode"] != ANY]))
    assert good["bins"]
    path.write_text("{not json")
    with pytest.raises(ModelFileError, match="trajectory uncertainty"):
        UncertaintyModel.load(path)


def test_inflation_is_fitted_with_the_floor_as_applied() -> None:
    """Residuals near the 0.1 m floor with a heavy along-track tail: the fitted model, applied
    as published (sigma = max(k curve, floor)), holds 95 % of its own training residuals inside
    the 95 % ellipse at every step (a fit that put the floor under the factor instead over-covers
    here), and the heavy along axis gets its own factor."""
    rng = np.random.default_rng(11)
    m = 6000
    ea, ec = _gaussian_rows(rng, m, (0.03, 0.05), (0.03, 0.01))
    jump = rng.random(m) < 0.08  # a few vehicles that pull away: metres along, nothing across
    ea[jump] += rng.uniform(1.0, 4.0, (int(jump.sum()), 1)) * H
    r = ResidualSet(
        instant=np.arange(m), mode=np.ones(m, dtype=np.int64), signal=np.full(m, 2),
        band=np.zeros(m, dtype=np.int64), weight=np.ones(m), along=ea, cross=ec, horizon_s=H,
    )  # fmt: skip
    model = fit_uncertainty(r, FitConfig(min_predictions=100))
    sa, sc = model.sigmas(r.mode, r.signal, r.band, H)
    inside = (ea / sa) ** 2 + (ec / sc) ** 2 <= -2.0 * math.log(0.05)
    cover = inside.mean(axis=0)
    assert np.all(np.abs(cover[5:] - 0.95) < 0.02), cover  # the factor is a line in h: small steps bend
    b = {x.key(): x for x in model.bins}[("stop", "red", 0)]
    assert b.inflation_along != b.inflation_cross


def _standing_at_red(remaining: float) -> ApproachState:
    s = _state(0.0, PhaseState.STOP_AND_REMAIN)
    return ApproachState(**{**{f: getattr(s, f) for f in s.__slots__}, "phase_remaining_s": remaining})


def test_red_ending_within_the_horizon_has_its_own_bin_and_falls_back_to_red() -> None:
    from yieldpred_ros.core.trajectory.uncertainty import SIGNALS, signal_index

    assert SIGNALS[signal_index(_standing_at_red(2.0))] == "red_ending"
    assert SIGNALS[signal_index(_standing_at_red(20.0))] == "red"
    assert SIGNALS[signal_index(_standing_at_red(math.nan))] == "red"  # no SPaT timing: plain red
    rng = np.random.default_rng(6)
    m = 1500
    ea_s, ec_s = _gaussian_rows(rng, m, (0.1, 0.05), (0.1, 0.01))  # red, staying
    ea_l, ec_l = _gaussian_rows(rng, m, (0.2, 1.5), (0.1, 0.05))  # red ending: pulling away
    r = ResidualSet(
        instant=np.arange(2 * m), mode=np.ones(2 * m, dtype=np.int64),
        signal=np.r_[np.full(m, 2), np.full(m, 4)], band=np.zeros(2 * m, dtype=np.int64),
        weight=np.ones(2 * m), along=np.vstack([ea_s, ea_l]), cross=np.vstack([ec_s, ec_l]), horizon_s=H,
    )  # fmt: skip
    model = fit_uncertainty(r, FitConfig(min_predictions=500))
    sa_red, _ = _curve(model, 1, 2, 0)
    sa_end, _ = _curve(model, 1, 4, 0)
    assert sa_end[-1] > 5.0 * sa_red[-1]
    # a model without the red_ending bins (an older file, or too few of them) serves red's
    doc = model.to_dict()
    doc["bins"] = [b for b in doc["bins"] if b["signal"] != "red_ending"]
    older = UncertaintyModel.from_dict(doc)
    np.testing.assert_allclose(_curve(older, 1, 4, 0)[0], sa_red)


def test_version_1_files_load_with_one_factor_for_both_axes() -> None:
    model = fit_uncertainty(_single_mode_set(np.random.default_rng(4), 500))
    doc = model.to_dict()
    doc["version"] = 1
    for b in doc["bins"]:
        b["inflation"] = b.pop("inflation_along")
        del b["inflation_cross"]
    old = UncertaintyModel.from_dict(doc)
    for b in old.bins:
        assert b.inflation_along == b.inflation_cross
