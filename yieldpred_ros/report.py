"""Plain-text, paper-style summary of an evaluation report (what a newcomer reads first)."""

from __future__ import annotations

from typing import Any


def _pct(x: Any) -> str:
    return f"{100.0 * float(x):5.1f} %" if isinstance(x, int | float) else "   n/a"


def _m(x: Any) -> str:
    return f"{float(x):5.2f} m" if isinstance(x, int | float) else "   n/a"


def _f(x: Any) -> str:
    return f"{float(x):.3f}" if isinstance(x, int | float) else "n/a"


def format_table(result: dict[str, Any]) -> str:
    lines = []
    it = result.get("intention")
    if it:
        lines += [
            "Intention (point-wise over every 0.1 s of yellow; paper: 91.1 % vs 83.2 %)",
            f"  Bayesian network   {_pct(it.get('accuracy'))}   Brier {_f(it.get('brier'))}",
            f"  naive kinematic    {_pct(it.get('naive_accuracy'))}   Brier {_f(it.get('naive_brier'))}",
            f"  {it.get('n_points', 0)} points, {it.get('n_trajectories', 0)} yellow-light trajectories",
        ]
    tr = result.get("trajectory")
    if tr:
        lines += [
            "Trajectory (3 s horizon, every 0.5 s; ED of eq. 15; paper: 0.85 m vs 1.75 m)",
            f"  IRL + lambda       ADE {_m(tr.get('ade_m'))}   FDE {_m(tr.get('fde_m'))}",
            f"  constant velocity  ADE {_m(tr.get('cv_ade_m'))}   FDE {_m(tr.get('cv_fde_m'))}",
        ]
        if "oracle_mode_ade_m" in tr:
            lines.append(
                f"  oracle mode ADE {_m(tr.get('oracle_mode_ade_m'))}, "
                f"fixed lambda ADE {_m(tr.get('fixed_lambda_ade_m'))}"
            )
        vehicles = f" of {tr['n_vehicles']} vehicles" if "n_vehicles" in tr else ""
        fallbacks = f" ({tr['n_fallback']} constant-velocity fallbacks)" if tr.get("n_fallback") else ""
        lines.append(f"  {tr.get('n_predictions', 0)} predictions{vehicles}{fallbacks}")
        av = tr.get("all_vehicles")
        if av:
            lines.append(
                f"  all approaching vehicles: ADE {_m(av.get('ade_m'))} vs CV {_m(av.get('cv_ade_m'))} "
                f"({av.get('n_predictions', 0)} predictions)"
            )
    return "\n".join(lines)
