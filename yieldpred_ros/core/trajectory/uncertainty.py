"""Calibrated per-point position uncertainty of the predicted trajectories.

Each predicted point of each mode gets a 2x2 position covariance in the map frame,
``Sigma = R(psi) diag(sigma_along^2, sigma_cross^2) R(psi)^T`` with ``psi`` the point's
predicted heading: the error along the path (timing: how far the vehicle gets) and across it
(lateral placement) are modelled separately, because they differ by an order of magnitude.

Model: per bin of (mode, signal state at prediction time, speed band at prediction time),

    sigma(h) = max(k(h) * (a + b h + c h^2), sigma_min)     b, c >= 0,  k(h) = k0 + k1 h

for along and cross track (each its own ``a, b, c`` and ``k``), ``h`` the point's horizon [s].
``a, b, c`` maximise the Gaussian
likelihood of the residuals of the model's own predictions on the training bag; because a
vehicle follows one of its published modes, the fit is an EM over the per-point mixture
``sum_k p_k N(truth | mu_k, Sigma_k)`` with the intention probabilities ``p_k`` as weights
(the E-step says how much each residual belongs to each mode; a single-mode prediction belongs
to its mode). Residuals are heavy-tailed (a standing vehicle that launches, a driver who brakes
late), so the Gaussian MLE alone does not cover 95 %: ``k`` is then fitted per bin on the same
training residuals so that at every horizon step 95 % of them (responsibility-weighted) fall
inside the bin's 95 % chi-square ellipse, computed with the floor exactly as it is applied. A
95 % ellipse leaves one free shape parameter, the ratio of the along and cross factors: of the
ratios on a grid, the fit takes the one whose ellipse gives the residuals the highest Gaussian
likelihood (a shared factor let the along-track sigma shrink with the cross-track one, and the
residuals beyond the ellipse, which decide the likelihood, then sat far out). The per-step
factors are smoothed by a weighted line in h; fitted on training data only, never on test data. A bin with
fewer than ``min_predictions`` training predictions falls back to the pooled bin (mode, any
signal, same speed band), then (mode, any, any), then (any, any, any), so every cell of the
table has a fitted curve. The model file is plain JSON (``trajectory_uncertainty.json``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize

from yieldpred_ros.core.errors import ModelFileError
from yieldpred_ros.core.types import ApproachState, FloatArray, IntArray, Intention, PredictedTrajectory

UNCERTAINTY_FORMAT = "yieldpred-trajectory-uncertainty"
UNCERTAINTY_VERSION = 2
"""Version 2: separate along and cross inflation (``inflation_along``, ``inflation_cross``);
version-1 files (one ``inflation`` for both) still load."""

MODES: tuple[str, ...] = ("pass", "stop")
SIGNALS: tuple[str, ...] = ("green", "yellow", "red", "unknown", "red_ending")
"""Signal state at prediction time. ``red_ending``: red that the SPaT says ends within the
prediction horizon (``phase_remaining_s`` < :data:`RED_ENDING_WITHIN_S`): its standing vehicles
pull away at green within the horizon, an along-track spread of metres where the rest of red's
standing vehicles have centimetres (on the development replay these 3 % of predictions carried
57 % of the whole negative log-likelihood while they shared the red bins). A red without a
remaining time (no SPaT timing) is ``red``; a bin that was not fitted falls back to ``red``'s."""
SIGNAL_PARENT: dict[str, str] = {"red_ending": "red"}
RED_ENDING_WITHIN_S = 3.0
"""The prediction horizon [s]."""
SPEED_EDGES_MPS: tuple[float, ...] = (0.3, 5.0, 10.0)
"""Speed bands at prediction time: standing (< 0.3 m/s, the evaluation's split), slow, medium,
fast."""
N_BANDS = len(SPEED_EDGES_MPS) + 1
ANY = "any"
MIN_INFLATION = 0.05
CHI2_2DOF_95 = -2.0 * math.log(1.0 - 0.95)
"""The 95 % quantile of the chi-square distribution with 2 degrees of freedom (5.991)."""


def chi2_2dof(level: float) -> float:
    """Squared Mahalanobis radius of the ``level`` ellipse of a 2-D Gaussian."""
    return -2.0 * math.log(1.0 - level)


def mode_index(mode: Intention) -> int:
    """0 pass, 1 stop (UNKNOWN is treated as pass, the rule's default)."""
    return 1 if mode == Intention.STOP else 0


def signal_index(state: ApproachState) -> int:
    ph = state.phase
    if ph.is_red:
        return 4 if state.phase_remaining_s < RED_ENDING_WITHIN_S else 2  # NaN compares False
    return 0 if ph.is_green else 1 if ph.is_yellow else 3


def speed_bands(speed_mps: FloatArray) -> IntArray:
    """Band index of each speed (NaN counts as standing)."""
    v = np.nan_to_num(np.asarray(speed_mps, dtype=np.float64), nan=0.0)
    return np.digitize(v, SPEED_EDGES_MPS).astype(np.int64)


@dataclass(frozen=True)
class UncertaintyBin:
    """One fitted bin; ``signal``/``speed_band`` may be ``"any"`` (pooled), ``mode`` too."""

    mode: str
    signal: str
    speed_band: int | str
    along: tuple[float, float, float]
    """(a [m], b [m/s], c [m/s^2]) of sigma_along(h) = a + b h + c h^2 before inflation."""
    cross: tuple[float, float, float]
    inflation_along: tuple[float, float]
    """(k0, k1 [1/s]) of the along-track calibration factor k(h) = k0 + k1 h (floored at 0.05)."""
    inflation_cross: tuple[float, float]
    """The same for the cross-track sigma."""
    n_predictions: int

    def key(self) -> tuple[str, str, int | str]:
        return (self.mode, self.signal, self.speed_band)


@dataclass(frozen=True)
class UncertaintyModel:
    """The bins of a fit and the table every (mode, signal, speed band) cell resolves to."""

    bins: tuple[UncertaintyBin, ...]
    sigma_min_m: float = 0.1
    info: Mapping[str, Any] = field(default_factory=dict)
    table: FloatArray = field(init=False, repr=False, compare=False)
    """(2 modes, 5 signals, 4 bands, 10): a, b, c along; a, b, c cross; k0, k1 along; k0, k1
    cross."""
    table_source: tuple[str, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        by_key = {b.key(): b for b in self.bins}
        table = np.zeros((len(MODES), len(SIGNALS), N_BANDS, 10))
        sources = []
        for mi, m in enumerate(MODES):
            for si, s in enumerate(SIGNALS):
                for band in range(N_BANDS):
                    chain: list[tuple[str, str, int | str]] = [(m, s, band)]
                    if s in SIGNAL_PARENT:
                        chain.append((m, SIGNAL_PARENT[s], band))
                    for key in (*chain, (m, ANY, band), (m, ANY, ANY), (ANY, ANY, ANY)):
                        b = by_key.get(key)
                        if b is not None:
                            break
                    else:
                        raise ModelFileError(
                            "trajectory uncertainty: no bin covers "
                            f"mode {m}, signal {s}, speed band {band} (the pooled bin any/any/any is missing)"
                        )
                    table[mi, si, band] = (*b.along, *b.cross, *b.inflation_along, *b.inflation_cross)
                    sources.append("/".join(map(str, b.key())))
        object.__setattr__(self, "table", table)
        object.__setattr__(self, "table_source", tuple(sources))

    # -- evaluation ------------------------------------------------------------------------------
    def sigmas(
        self, mode: IntArray, signal: IntArray, band: IntArray, horizon_s: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """sigma_along, sigma_cross [m] for rows of cells (M,) and horizons (M, n) or (n,)."""
        row = self.table[np.asarray(mode), np.asarray(signal), np.asarray(band)]  # (M, 10)
        h = np.asarray(horizon_s, dtype=np.float64)
        if h.ndim == 1:
            h = np.broadcast_to(h, (row.shape[0], h.shape[0]))
        ka = np.maximum(row[:, 6:7] + row[:, 7:8] * h, MIN_INFLATION)
        kc = np.maximum(row[:, 8:9] + row[:, 9:10] * h, MIN_INFLATION)
        sa = np.maximum(ka * (row[:, 0:1] + row[:, 1:2] * h + row[:, 2:3] * h * h), self.sigma_min_m)
        sc = np.maximum(kc * (row[:, 3:4] + row[:, 4:5] * h + row[:, 5:6] * h * h), self.sigma_min_m)
        return sa, sc

    def covariances(
        self,
        mode: IntArray,
        signal: IntArray,
        band: IntArray,
        horizon_s: FloatArray,
        heading_rad: FloatArray,
    ) -> FloatArray:
        """(M, n, 2, 2) map-frame covariances: along/cross sigmas rotated by the heading."""
        sa, sc = self.sigmas(mode, signal, band, horizon_s)
        return rotate(sa, sc, np.asarray(heading_rad, dtype=np.float64))

    def apply(
        self, predictions: Sequence[PredictedTrajectory], states: Mapping[int, ApproachState]
    ) -> list[PredictedTrajectory]:
        """The predictions with ``position_cov`` set (one vectorised evaluation for all points);
        a prediction whose vehicle has no state, or whose points are not all finite, keeps None."""
        if not predictions:
            return []
        n = max(len(p.t_s) for p in predictions)
        rows = [i for i, p in enumerate(predictions) if len(p.t_s) == n and p.vehicle_id in states]
        out = list(predictions)
        if not rows:
            return out
        sel = [predictions[i] for i in rows]
        st = [states[p.vehicle_id] for p in sel]
        mode = np.fromiter((mode_index(p.mode) for p in sel), np.int64, len(sel))
        sig = np.fromiter((signal_index(s) for s in st), np.int64, len(sel))
        band = speed_bands(np.fromiter((s.speed_mps for s in st), np.float64, len(sel)))
        h = np.zeros((len(sel), n + 1))
        h[:, 1:] = np.stack([p.stamp_s - s.stamp_s + p.t_s for p, s in zip(sel, st, strict=True)])
        psi = np.empty((len(sel), n + 1))
        psi[:, 1:] = np.stack([p.heading_rad for p in sel])
        psi[:, 0] = psi[:, 1]  # column 0: the vehicle now (h = 0), for the initial covariance
        cov = self.covariances(mode, sig, band, h, np.nan_to_num(psi))
        bad = ~np.all(np.isfinite(psi), axis=1)
        for j, (i, p) in enumerate(zip(rows, sel, strict=True)):
            if not bad[j]:
                out[i] = dataclasses.replace(p, position_cov=cov[j, 1:], initial_position_cov=cov[j, 0])
        return out

    # -- file ------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "format": UNCERTAINTY_FORMAT,
            "version": UNCERTAINTY_VERSION,
            "model": "sigma(h) = max(max(k0 + k1 h, 0.05) * (a + b h + c h^2), sigma_min_m), along "
            "and cross track, each with its own [a, b, c] and inflation [k0, k1]",
            "sigma_min_m": self.sigma_min_m,
            "speed_edges_mps": list(SPEED_EDGES_MPS),
            "bins": [
                {
                    "mode": b.mode,
                    "signal": b.signal,
                    "speed_band": b.speed_band,
                    "along": list(b.along),
                    "cross": list(b.cross),
                    "inflation_along": list(b.inflation_along),
                    "inflation_cross": list(b.inflation_cross),
                    "n_predictions": b.n_predictions,
                }
                for b in self.bins
            ],
            "info": dict(self.info),
        }

    @staticmethod
    def from_dict(doc: Any, source: str = "trajectory uncertainty") -> UncertaintyModel:
        """Validate and build; a bad document raises ModelFileError with one sentence."""
        if not isinstance(doc, dict) or doc.get("format") != UNCERTAINTY_FORMAT:
            raise ModelFileError(
                f"{source}: not a yieldpred trajectory uncertainty file (format {UNCERTAINTY_FORMAT!r})"
            )
        version = doc.get("version")
        if version not in (1, UNCERTAINTY_VERSION):
            raise ModelFileError(f"{source}: version {version!r}, expected 1 or {UNCERTAINTY_VERSION}")
        if list(doc.get("speed_edges_mps", [])) != list(SPEED_EDGES_MPS):
            raise ModelFileError(f"{source}: speed_edges_mps must be {list(SPEED_EDGES_MPS)}")
        smin = doc.get("sigma_min_m")
        if not _positive(smin):
            raise ModelFileError(f"{source}: sigma_min_m must be a positive number, got {smin!r}")
        raw = doc.get("bins")
        if not isinstance(raw, list) or not raw:
            raise ModelFileError(f"{source}: 'bins' must be a non-empty list")
        bins = []
        for i, b in enumerate(raw):
            where = f"{source}: bins[{i}]"
            if not isinstance(b, dict):
                raise ModelFileError(f"{where} must be an object")
            if b.get("mode") not in (*MODES, ANY):
                raise ModelFileError(f"{where}.mode must be one of {[*MODES, ANY]}, got {b.get('mode')!r}")
            if b.get("signal") not in (*SIGNALS, ANY):
                raise ModelFileError(
                    f"{where}.signal must be one of {[*SIGNALS, ANY]}, got {b.get('signal')!r}"
                )
            band = b.get("speed_band")
            if band != ANY and not (
                isinstance(band, int) and not isinstance(band, bool) and 0 <= band < N_BANDS
            ):
                raise ModelFileError(f"{where}.speed_band must be 0..{N_BANDS - 1} or 'any', got {band!r}")
            curves = []
            for name in ("along", "cross"):
                c = b.get(name)
                if not (isinstance(c, list) and len(c) == 3 and all(_number(v) and v >= 0.0 for v in c)):
                    raise ModelFileError(
                        f"{where}.{name} must be three non-negative numbers [a, b, c], got {c!r}"
                    )
                curves.append((float(c[0]), float(c[1]), float(c[2])))
            factors = []
            for name in ("inflation",) if version == 1 else ("inflation_along", "inflation_cross"):
                k = b.get(name)
                if not (isinstance(k, list) and len(k) == 2 and all(_number(v) for v in k) and k[0] > 0):
                    raise ModelFileError(f"{where}.{name} must be [k0 > 0, k1], got {k!r}")
                factors.append((float(k[0]), float(k[1])))
            if version == 1:  # one factor for both axes
                factors.append(factors[0])
            n = b.get("n_predictions", 0)
            if not isinstance(n, int) or n < 0:
                raise ModelFileError(f"{where}.n_predictions must be a non-negative integer, got {n!r}")
            bins.append(
                UncertaintyBin(b["mode"], b["signal"], band, curves[0], curves[1], factors[0], factors[1], n)
            )
        keys = [b.key() for b in bins]
        if len(set(keys)) != len(keys):
            raise ModelFileError(f"{source}: two bins have the same (mode, signal, speed_band)")
        info = doc.get("info", {})
        if not isinstance(info, dict):
            raise ModelFileError(f"{source}: 'info' must be an object")
        try:
            return UncertaintyModel(tuple(bins), float(smin), info)  # type: ignore[arg-type]
        except ModelFileError as exc:
            raise ModelFileError(f"{source}: {str(exc).removeprefix('trajectory uncertainty: ')}") from None

    def save(self, path: Path) -> None:
        tmp = Path(path).with_name(Path(path).name + ".partial")
        tmp.write_text(json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n")
        tmp.replace(path)

    @staticmethod
    def load(path: Path) -> UncertaintyModel:
        from yieldpred_ros.core.safe_load import SafeLoadError, load_json_file

        try:
            doc = load_json_file(path)
        except SafeLoadError as exc:
            raise ModelFileError(f"trajectory uncertainty {exc}") from None
        return UncertaintyModel.from_dict(doc, str(path))


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _positive(v: Any) -> bool:
    return _number(v) and v > 0.0


def rotate(sigma_along: FloatArray, sigma_cross: FloatArray, heading_rad: FloatArray) -> FloatArray:
    """(..., 2, 2) covariances R diag(sa^2, sc^2) R^T with R the rotation by ``heading_rad``."""
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    va, vc = sigma_along**2, sigma_cross**2
    out = np.empty((*np.shape(heading_rad), 2, 2))
    out[..., 0, 0] = va * c * c + vc * s * s
    out[..., 1, 1] = va * s * s + vc * c * c
    out[..., 0, 1] = out[..., 1, 0] = (va - vc) * c * s
    return out


def along_cross(dx: FloatArray, dy: FloatArray, heading_rad: FloatArray) -> tuple[FloatArray, FloatArray]:
    """A map-frame offset split into along-track and cross-track components."""
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    return dx * c + dy * s, -dx * s + dy * c


# --------------------------------------------------------------------------------------------
# Fitting


@dataclass
class ResidualSet:
    """Residuals of the model's own predictions, one row per (prediction instant, mode).

    ``instant`` groups the rows of one prediction instant (its modes); ``weight`` is the mode's
    published probability; ``along``/``cross`` are truth minus prediction in the point's
    heading frame, (rows, n) at ``horizon_s`` (n,)."""

    instant: IntArray
    mode: IntArray
    signal: IntArray
    band: IntArray
    weight: FloatArray
    along: FloatArray
    cross: FloatArray
    horizon_s: FloatArray


@dataclass(frozen=True)
class FitConfig:
    min_predictions: int = 300
    """Training predictions a bin needs to be fitted on its own (else the pooled one serves)."""
    sigma_min_m: float = 0.1
    """Floor of every sigma [m]: a held vehicle's residual is exactly 0 on the simulator's clean
    positions, which no roadside tracker gives (its position noise is of this order; the
    rsu-lidar noise profile has 0.10-0.15 m): below it, simulator-trained ellipses would claim
    millimetres on real data."""
    em_iterations: int = 8
    coverage: float = 0.95
    """Level the inflation is fitted at."""


def _quadratic(coef: Sequence[float] | FloatArray, h: FloatArray) -> FloatArray:
    """a + b h + c h^2 of ``coef`` (a, b, c): a sigma curve before inflation."""
    out: FloatArray = coef[0] + coef[1] * h + coef[2] * h * h
    return out


def _fit_curve(w: FloatArray, s2: FloatArray, h: FloatArray, floor: float) -> tuple[float, float, float]:
    """a, b, c >= 0 (a >= floor) maximising sum_j -W_j log sigma_j - S_j / (2 sigma_j^2)."""
    wsum = float(w.sum())
    if wsum <= 0.0:
        return (floor, 0.0, 0.0)
    rms = np.sqrt(np.maximum(s2 / np.maximum(w, 1e-12), floor**2))

    def nll(p: FloatArray) -> tuple[float, FloatArray]:
        sig = np.maximum(_quadratic(p, h), 1e-9)
        f = float(np.sum(w * np.log(sig) + s2 / (2.0 * sig * sig))) / wsum
        g_sig = (w / sig - s2 / sig**3) / wsum
        return f, np.array([g_sig.sum(), (g_sig * h).sum(), (g_sig * h * h).sum()])

    # start: a line through the per-horizon RMS
    b0 = max(float(np.polyfit(h, rms, 1, w=np.sqrt(w + 1e-12))[0]), 0.0)
    a0 = max(float(rms[0] - b0 * h[0]), floor)
    res = minimize(
        nll, np.array([a0, b0, 0.0]), jac=True, method="L-BFGS-B",
        bounds=[(floor, None), (0.0, None), (0.0, None)],
    )  # fmt: skip
    a, b, c = (float(v) for v in res.x)
    return (a, b, c)


def _bin_keys() -> list[tuple[str, str, int | str]]:
    keys: list[tuple[str, str, int | str]] = [(ANY, ANY, ANY)]
    for m in MODES:
        keys.append((m, ANY, ANY))
        keys += [(m, ANY, band) for band in range(N_BANDS)]
        keys += [(m, s, band) for s in SIGNALS for band in range(N_BANDS)]
    return keys


def _member(key: tuple[str, str, int | str], r: ResidualSet) -> np.ndarray:
    m, s, b = key
    sel = np.ones(len(r.mode), dtype=bool)
    if m != ANY:
        sel &= r.mode == MODES.index(m)
    if s != ANY:
        sel &= r.signal == SIGNALS.index(s)
    if b != ANY:
        sel &= r.band == int(b)
    return sel


def _weighted_quantile(x: FloatArray, w: FloatArray, q: float) -> float:
    order = np.argsort(x)
    cw = np.cumsum(w[order])
    if cw[-1] <= 0:
        return math.nan
    i = int(np.searchsorted(cw, q * cw[-1]))
    return float(x[order][min(i, len(x) - 1)])


def fit_uncertainty(r: ResidualSet, config: FitConfig | None = None) -> UncertaintyModel:
    """EM fit of the bins (see the module docstring) on training residuals."""
    from yieldpred_ros.core.trajectory.condensed import single_threaded_blas

    with single_threaded_blas():  # ~1000 tiny L-BFGS-B problems: threaded BLAS only waits
        return _fit(r, config or FitConfig())


def _fit(r: ResidualSet, cfg: FitConfig) -> UncertaintyModel:
    h = np.asarray(r.horizon_s, dtype=np.float64)
    a2, c2 = r.along**2, r.cross**2
    n_inst = int(r.instant.max()) + 1 if len(r.instant) else 0
    keys = _bin_keys()
    members = {k: _member(k, r) for k in keys}
    counts = {k: len(np.unique(r.instant[members[k]])) for k in keys}
    fitted = [k for k in keys if counts[k] >= cfg.min_predictions or k == (ANY, ANY, ANY)]

    # start: each instant's closest mode owns its residuals
    resp = np.zeros_like(a2)
    ade = np.where(r.weight > 0.0, np.sqrt(a2 + c2).mean(axis=1), np.inf)
    best = np.full(n_inst, np.inf)
    np.minimum.at(best, r.instant, ade)
    own = ade <= best[r.instant]
    first = np.zeros(n_inst, dtype=bool)
    for i in np.flatnonzero(own):  # ties: one owner
        if not first[r.instant[i]]:
            first[r.instant[i]] = True
            resp[i] = 1.0

    live_rows = np.bincount(r.instant[r.weight > 0.0], minlength=n_inst)
    iterations = cfg.em_iterations if (live_rows > 1).any() else 1  # one mode each: no E-step
    model: UncertaintyModel | None = None
    for _ in range(iterations):
        bins = []
        for k in fitted:
            sel = members[k]
            w = resp[sel]
            along = _fit_curve(w.sum(0), (w * a2[sel]).sum(0), h, cfg.sigma_min_m)
            cross = _fit_curve(w.sum(0), (w * c2[sel]).sum(0), h, cfg.sigma_min_m)
            bins.append(UncertaintyBin(k[0], k[1], k[2], along, cross, (1.0, 0.0), (1.0, 0.0), counts[k]))
        model = UncertaintyModel(tuple(bins), cfg.sigma_min_m)
        resp = _responsibilities(model, r)
    assert model is not None

    # inflation per bin and horizon step: 95 % of its (responsibility-weighted) residuals inside
    # the 95 % ellipse, the along/cross ratio the likeliest; the steps' factors smoothed by a
    # weighted line in h
    final = []
    chi2 = chi2_2dof(cfg.coverage)
    for b in model.bins:
        sel = members[b.key()]
        w = resp[sel]
        curve_a, curve_c = _quadratic(b.along, h), _quadratic(b.cross, h)
        kas, kcs, ws = [], [], []
        for j in range(len(h)):
            ka, kc = _step_inflation(
                r.along[sel, j], r.cross[sel, j], w[:, j], float(curve_a[j]), float(curve_c[j]),
                cfg.sigma_min_m, chi2, cfg.coverage,
            )  # fmt: skip
            kas.append(ka)
            kcs.append(kc)
            ws.append(float(w[:, j].sum()))
        final.append(
            dataclasses.replace(
                b,
                inflation_along=_smoothed(h, np.asarray(kas), np.asarray(ws)),
                inflation_cross=_smoothed(h, np.asarray(kcs), np.asarray(ws)),
            )
        )
    return UncertaintyModel(
        tuple(final),
        cfg.sigma_min_m,
        {
            "fit": "EM over the per-point mode mixture, Gaussian MLE per bin, along and cross "
            f"inflation at {cfg.coverage:.0%} coverage, their ratio by likelihood",
            "min_predictions": cfg.min_predictions,
            "n_predictions": n_inst,
            "n_rows": len(r.instant),
            "horizon_s": [float(h[0]), float(h[-1])],
        },
    )


RATIO_GRID = tuple(float(x) for x in np.exp(np.linspace(-2.0, 2.0, 17)))
"""Along/cross inflation ratios the fit tries (0.14 to 7.4)."""


def _step_inflation(
    along: FloatArray,
    cross: FloatArray,
    w: FloatArray,
    curve_a: float,
    curve_c: float,
    floor: float,
    chi2: float,
    coverage: float,
) -> tuple[float, float]:
    """(k_along, k_cross) of one horizon step: for each ratio of the grid, the scale at which
    ``coverage`` of the weighted residuals fall inside the chi2 ellipse of
    ``max(k curve, floor)`` (exact: :func:`_min_scale` per residual, then a weighted quantile);
    of those, the pair with the highest weighted Gaussian log-likelihood."""
    if float(w.sum()) <= 0.0:
        return (1.0, 1.0)
    best: tuple[float, float, float] | None = None
    for ratio in RATIO_GRID:
        ra, rc = curve_a * math.sqrt(ratio), curve_c / math.sqrt(ratio)
        k = _weighted_quantile(_min_scale(along, cross, ra, rc, floor, chi2), w, coverage)
        k = max(k, MIN_INFLATION * max(math.sqrt(ratio), 1.0 / math.sqrt(ratio)))  # both >= the floor
        sa, sc = max(k * ra, floor), max(k * rc, floor)
        nll = float(np.average(np.log(sa * sc) + 0.5 * ((along / sa) ** 2 + (cross / sc) ** 2), weights=w))
        if best is None or nll < best[0] - 1e-12:
            best = (nll, k * math.sqrt(ratio), k / math.sqrt(ratio))
    assert best is not None
    return (best[1], best[2])


def _min_scale(
    along: FloatArray, cross: FloatArray, curve_a: float, curve_c: float, floor: float, chi2: float
) -> FloatArray:
    """Per residual, the smallest k >= 0 with (along / max(k curve_a, floor))^2 +
    (cross / max(k curve_c, floor))^2 <= chi2 (0 if the floors alone hold it). The left side
    falls with k and is continuous, so the root lies in exactly one of the pieces where neither,
    only one, or both sigmas are above the floor."""
    a2, c2 = along**2, cross**2
    ka, kc = floor / max(curve_a, 1e-12), floor / max(curve_c, 1e-12)  # where each leaves its floor
    with np.errstate(divide="ignore", invalid="ignore"):
        both = np.sqrt((a2 / curve_a**2 + c2 / curve_c**2) / chi2)
        only_a = np.sqrt(a2 / curve_a**2 / (chi2 - c2 / floor**2))  # cross at its floor
        only_c = np.sqrt(c2 / curve_c**2 / (chi2 - a2 / floor**2))
    out = np.where(both >= max(ka, kc), both, np.inf)
    ok_a = (chi2 - c2 / floor**2 > 0) & (only_a >= ka) & (only_a < kc)
    ok_c = (chi2 - a2 / floor**2 > 0) & (only_c >= kc) & (only_c < ka)
    out = np.where(ok_a, only_a, np.where(ok_c, only_c, out))
    inside: FloatArray = np.where((a2 + c2) / floor**2 <= chi2, 0.0, out)
    return inside


def _smoothed(h: FloatArray, ks: FloatArray, ws: FloatArray) -> tuple[float, float]:
    """(k0, k1) of the weighted line through the per-step factors; a flat factor if the line
    would start at or below MIN_INFLATION (the file's rule is k0 > 0)."""
    k1, k0 = np.polyfit(h, ks, 1, w=np.sqrt(ws + 1e-12))
    if k0 <= MIN_INFLATION:
        return (max(float(np.average(ks, weights=ws + 1e-12)), MIN_INFLATION), 0.0)
    return (float(k0), float(k1))


def log_density(model: UncertaintyModel, r: ResidualSet) -> FloatArray:
    """log N(residual | 0, Sigma) of every row and point (rows, n)."""
    sa, sc = model.sigmas(r.mode, r.signal, r.band, r.horizon_s)
    out: FloatArray = (
        -math.log(2.0 * math.pi) - np.log(sa) - np.log(sc) - 0.5 * ((r.along / sa) ** 2 + (r.cross / sc) ** 2)
    )
    return out


def _responsibilities(model: UncertaintyModel, r: ResidualSet) -> FloatArray:
    """Per-point posterior weight of each row's mode within its instant."""
    with np.errstate(divide="ignore"):
        lp = log_density(model, r) + np.log(np.maximum(r.weight, 0.0))[:, None]
    n_inst = int(r.instant.max()) + 1
    top = np.full((n_inst, lp.shape[1]), -np.inf)
    np.maximum.at(top, r.instant, lp)
    e = np.exp(lp - top[r.instant])
    tot = np.zeros_like(top)
    np.add.at(tot, r.instant, e)
    out: FloatArray = e / tot[r.instant]
    return out
