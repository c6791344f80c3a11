"""Plain-text, paper-style summary of an evaluation report (what a newcomer reads first)."""

from __future__ import annotations

import math
from typing import Any


def _finite(x: Any) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


def _pct(x: Any) -> str:
    return f"{100.0 * float(x):5.1f} %" if _finite(x) else "   n/a"


def _m(x: Any) -> str:
    return f"{float(x):5.2f} m" if _finite(x) else "   n/a"


def _f(x: Any) -> str:
    return f"{float(x):.3f}" if _finite(x) else "n/a"


def format_table(result: dict[str, Any]) -> str:
    lines = []
    it = result.get("intention")
    if it:
        bases = it.get("baselines", {})
        lines += [
            "Intention (point-wise over every 0.1 s of yellow; paper: 91.1 % vs 83.2 %)",
            f"  Bayesian network      {_pct(it.get('accuracy'))}   Brier {_f(it.get('brier'))}",
        ]
        for key, label in (
            ("logistic_regression", "logistic regression"),
            ("majority", "majority class"),
            ("naive", "naive rule, fitted"),
        ):
            if key in bases:
                b = bases[key]
                lines.append(f"  {label:20s} {_pct(b.get('accuracy'))}   Brier {_f(b.get('brier'))}")
        lines += [
            f"  naive, paper's rule   {_pct(it.get('naive_accuracy'))}   Brier {_f(it.get('naive_brier'))}",
            f"  {it.get('n_points', 0)} points, {it.get('n_trajectories', 0)} yellow-light trajectories",
        ]
    tr = result.get("trajectory")
    if tr:
        lines += [
            "Trajectory (3 s horizon, every 0.5 s, ED of eq. 15; paper: 0.85 m vs 1.75 m CV)",
            "  ADE / FDE [m]                  model          CV           CA           IDM       n",
            _traj_row("yellow episodes", tr),
        ]
        for name, did in (("pass", "went through"), ("stop", "stopped")):
            b = tr.get("by_label", {}).get(name)
            if b:
                lines.append(_traj_row(f"  vehicles that {did}", b))
        av = tr.get("all_vehicles")
        if av:
            lines.append(_traj_row("every vehicle", av))
            for name, b in av.get("by_motion", {}).items():
                lines.append(_traj_row(f"  {name}", b))
        if tr.get("oracle_mode_ade_m") is not None:
            lines.append(
                f"  true mode ADE {_m(tr.get('oracle_mode_ade_m'))}, "
                f"lambda fixed ADE {_m(tr.get('fixed_lambda_ade_m'))}"
            )
        if tr.get("n_fallback"):
            lines.append(f"  {tr['n_fallback']} constant-velocity fallbacks among the episode predictions")
        lines += _calibration_lines(tr.get("calibration"))
    lines += _red_light_rows(result.get("red_light_running"))
    return "\n".join(lines)


def _red_light_rows(rl: Any) -> list[str]:
    """Red-light running (issue 15): the model against the two rules at the same lead time."""
    if not isinstance(rl, dict):
        return []
    rows = [
        f"Red-light running ({rl.get('n_events', 0)} events of {rl.get('n_encounters', 0)} vehicles facing "
        f"yellow/red; warned >= {rl.get('min_lead_s')} s before crossing)",
        "                         recall  precision  false alarms / approach-hour",
        f"  risk model (p >= {rl.get('threshold')})  {_pct(rl.get('recall'))}  {_pct(rl.get('precision'))}"
        f"  {_f(rl.get('false_alarms_per_approach_hour'))}",
    ]
    for name, label in (("naive", "naive reachability"), ("time_to_bar", "time-to-bar rule")):
        b = rl.get("baselines", {}).get(name, {})
        rows.append(
            f"  {label:21s}  {_pct(b.get('recall'))}  {_pct(b.get('precision'))}"
            f"  {_f(b.get('false_alarms_per_approach_hour'))}"
        )
    # the rules tuned to the model's recall, and the model at each rule's (the best precision
    # at a recall at least the other's; evaluation.red_light.matched)
    units = {"comfort_decel_mps2": ("b", "m/s^2"), "margin_s": ("c", "s"), "threshold": ("p >=", "")}
    pairs = []
    for name, label in (("naive", "naive rule"), ("time_to_bar", "time-to-bar rule")):
        tuned = rl.get("baselines", {}).get(name, {}).get("at_model_recall")
        pairs.append((f"{label} tuned to the model's recall", tuned))
        pairs.append((f"model at the {label}'s recall", rl.get("at_rule_recall", {}).get(name)))
    for label, pt in pairs:
        if isinstance(pt, dict):
            key = next(k for k in pt if k in units)
            sym, unit = units[key]
            rows.append(
                f"  {label} ({sym} {pt[key]:g}{' ' + unit if unit else ''}): "
                f"{_pct(pt.get('recall'))}  {_pct(pt.get('precision'))}"
            )
        elif "at_rule_recall" in rl:
            rows.append(f"  {label}: no setting reaches that recall")
    return rows


def _calibration_lines(cal: Any) -> list[str]:
    """Position uncertainty (issue 15 item 3): coverage by horizon and the NLL comparison."""
    if not isinstance(cal, dict):
        return []
    if not cal.get("available"):
        return [f"Position uncertainty: {cal.get('note', 'not available')}"]

    def cov(name: str) -> str:
        return " / ".join(f"{100 * v:.1f} %" for v in cal.get(name, {}).values())

    return [
        "Position uncertainty (every vehicle; 1 / 2 / 3 s)",
        f"  inside the 95 % region  {cov('coverage_95')}   (target 92-97 %)",
        f"  inside the 50 % region  {cov('coverage_50')}",
        f"  NLL mixture {cal.get('nll', math.nan):.3f}, single Gaussian (most likely mode) "
        f"{cal.get('nll_single_gaussian', math.nan):.3f} nats per point, "
        f"{cal.get('n_predictions', 0)} predictions",
    ]


def _pair(b: Any) -> str:
    if not isinstance(b, dict):
        return "     n/a    "
    ade, fde = b.get("ade_m"), b.get("fde_m")
    ok = isinstance(ade, int | float) and isinstance(fde, int | float) and not math.isnan(ade)
    return f"{ade:5.2f} /{fde:5.2f}" if ok else "     n/a    "


def _traj_row(label: str, b: dict[str, Any]) -> str:
    bases = b.get("baselines", {})
    cells = [_pair(b)] + [_pair(bases.get(k)) for k in ("constant_velocity", "constant_acceleration", "idm")]
    return f"  {label:28s} " + " ".join(cells) + f" {b.get('n_predictions', 0):6d}"
