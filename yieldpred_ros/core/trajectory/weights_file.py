"""Learned trajectory weights as plain JSON: theta per mode, normalisers, curve, config."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from yieldpred_ros.core.errors import ModelFileError
from yieldpred_ros.core.safe_load import SafeLoadError, load_json_file
from yieldpred_ros.core.trajectory.features import FEATURE_NAMES, N_FEATURES, PASS_MASK, STOP_MASK
from yieldpred_ros.core.trajectory.reference import ReferenceSpeedConfig
from yieldpred_ros.core.types import FloatArray, Intention

FORMAT = "yieldpred.trajectory_weights"
VERSION = 1

#: Features scaled by lambda (efficiency) and by 1 - lambda (smoothness), paper IV-C.
EFFICIENCY = (0, 5)
SMOOTHNESS = (1,)


def lambda_scale(driver_lambda: float) -> FloatArray:
    """Per-feature factors ``2 lambda`` (f1, f6) and ``2 (1 - lambda)`` (f2), 1 elsewhere.

    The factor 2 makes ``lambda = 0.5`` reproduce the learned weights exactly.
    """
    lam = min(max(driver_lambda, 0.0), 1.0)
    s = np.ones(N_FEATURES)
    for k in EFFICIENCY:
        s[k] = 2.0 * lam
    for k in SMOOTHNESS:
        s[k] = 2.0 * (1.0 - lam)
    return s


@dataclass(frozen=True)
class TrajectoryWeights:
    """theta_pass / theta_stop over normalised features, and what produced them."""

    theta_pass: tuple[float, ...]
    theta_stop: tuple[float, ...]
    normalisers_pass: tuple[float, ...]
    normalisers_stop: tuple[float, ...]
    feature_names: tuple[str, ...] = FEATURE_NAMES
    config: dict[str, Any] = field(default_factory=dict)
    curve: dict[str, list[dict[str, float]]] = field(default_factory=dict)
    theta_green: tuple[float, ...] | None = None
    """Pass-mode weights for driving on green (``green.py``); None in files without them."""
    normalisers_green: tuple[float, ...] | None = None
    _effective: dict[tuple[int, float, bool], FloatArray] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    """``effective`` by (mode, lambda, green): a cycle asks for a few distinct values, ~600 times."""

    def effective(self, mode: Intention, driver_lambda: float = 0.5, green: bool = False) -> FloatArray:
        """Optimiser weights: theta / normaliser, mode's features only, lambda applied.

        ``green``: the vehicle is on green or past the stop bar; its pass mode then uses
        theta_green where the file has it. The array is shared by every caller: read-only."""
        key = (int(mode), float(driver_lambda), bool(green))
        got = self._effective.get(key)
        if got is None:
            got = self._effective_uncached(mode, driver_lambda, green)
            got.setflags(write=False)
            if len(self._effective) < 4096:  # lambdas are few; any float is accepted
                self._effective[key] = got
        return got

    def _effective_uncached(self, mode: Intention, driver_lambda: float, green: bool) -> FloatArray:
        if mode == Intention.STOP:
            theta, norm, mask = self.theta_stop, self.normalisers_stop, STOP_MASK
        elif green and self.theta_green is not None and self.normalisers_green is not None:
            theta, norm, mask = self.theta_green, self.normalisers_green, PASS_MASK
        else:
            theta, norm, mask = self.theta_pass, self.normalisers_pass, PASS_MASK
        out: FloatArray = np.asarray(theta) / np.asarray(norm) * mask * lambda_scale(driver_lambda)
        return out

    @property
    def reference(self) -> ReferenceSpeedConfig:
        """The PASS target speed the weights were learned with (``reference.py``); files from
        before it learned against the speed limit."""
        irl = self.config.get("irl") if isinstance(self.config, dict) else None
        return ReferenceSpeedConfig.from_dict(irl.get("reference") if isinstance(irl, dict) else None)

    @classmethod
    def default(cls) -> TrajectoryWeights:
        """Untrained weights: all ones over unit normalisers of typical magnitudes."""
        norm = (20.0, 0.5, 0.5, 1e-3, 1e-4, 100.0)
        return cls((1.0,) * 6, (1.0,) * 6, norm, norm, config={"trained": False})

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "format": FORMAT,
            "version": VERSION,
            "feature_names": list(self.feature_names),
            "theta_pass": list(self.theta_pass),
            "theta_stop": list(self.theta_stop),
            "normalisers_pass": list(self.normalisers_pass),
            "normalisers_stop": list(self.normalisers_stop),
            "config": self.config,
            "curve": self.curve,
        }
        if self.theta_green is not None and self.normalisers_green is not None:
            out["theta_green"] = list(self.theta_green)
            out["normalisers_green"] = list(self.normalisers_green)
        return out

    def save(self, path: str | Path) -> None:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(self.to_json(), indent=1, sort_keys=True) + "\n", encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path) -> TrajectoryWeights:
        p = Path(path)
        try:
            data = load_json_file(p)  # duplicate keys, NaN/Infinity, deep nesting refused
        except SafeLoadError as exc:
            problem = str(exc)[len(str(p)) :].lstrip(",: ") if str(exc).startswith(str(p)) else str(exc)
            if problem == "does not exist":
                raise ModelFileError(f"{p}: trajectory weights file does not exist") from None
            raise ModelFileError(f"{p}: not readable JSON ({problem})") from None
        try:
            return cls.from_json(data, str(p))
        except (TypeError, ValueError, KeyError, AttributeError, IndexError) as exc:
            # a string where an object belongs, and the like: one sentence, not a traceback
            raise ModelFileError(
                f"{p}: not a valid trajectory weights file ({type(exc).__name__}: {exc})"
            ) from None

    @classmethod
    def from_json(cls, data: Any, where: str = "<json>") -> TrajectoryWeights:
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ModelFileError(f"{where}: not a trajectory weights file (format != {FORMAT!r})")
        if data.get("version") != VERSION:
            raise ModelFileError(f"{where}: version {data.get('version')!r}, this build reads {VERSION}")
        if tuple(data.get("feature_names", ())) != FEATURE_NAMES:
            got = data.get("feature_names")
            raise ModelFileError(f"{where}: feature_names {got} != {list(FEATURE_NAMES)}")
        vecs: dict[str, tuple[float, ...]] = {}
        optional = ("theta_green", "normalisers_green")
        if any(k in data for k in optional) and not all(k in data for k in optional):
            raise ModelFileError(f"{where}: theta_green and normalisers_green come together")
        for key in ("theta_pass", "theta_stop", "normalisers_pass", "normalisers_stop", *optional):
            if key in optional and key not in data:
                continue
            raw = data.get(key)
            if not isinstance(raw, list) or len(raw) != N_FEATURES:
                raise ModelFileError(f"{where}: {key} must be a list of {N_FEATURES} numbers")
            try:
                vals = tuple(float(x) for x in raw)
            except (TypeError, ValueError) as exc:
                raise ModelFileError(f"{where}: {key} has a non-number ({exc})") from exc
            if not all(math.isfinite(x) and x > 0.0 for x in vals):
                raise ModelFileError(f"{where}: {key} must be finite and > 0, got {list(vals)}")
            vecs[key] = vals
        irl = data.get("config", {}).get("irl") if isinstance(data.get("config"), dict) else None
        if isinstance(irl, dict) and "reference" in irl:
            try:
                ReferenceSpeedConfig.from_dict(irl["reference"])
            except (TypeError, ValueError) as exc:
                raise ModelFileError(f"{where}: config.irl.reference: {exc}") from None
        return cls(
            vecs["theta_pass"],
            vecs["theta_stop"],
            vecs["normalisers_pass"],
            vecs["normalisers_stop"],
            FEATURE_NAMES,
            dict(data.get("config", {})),
            dict(data.get("curve", {})),
            vecs.get("theta_green"),
            vecs.get("normalisers_green"),
        )
