"""The red-light warning threshold on pooled development runs (not a test; issue 15).

For each development bag (never the test run): the stages' rows of every vehicle facing yellow
or red (as ``evaluate --red-light-only`` builds them), the risk model of ``--models`` scored at
every threshold 0.05, 0.10, ..., 0.95 and the two rules at their fitted constants. Counts are
pooled over the bags (true positives, alarms, events), and the threshold with the highest F1
at ``--min-lead`` is printed (ties: the lower threshold). That is the criterion
``core.red_light.DEFAULT_WARNING_THRESHOLD`` was chosen by, fixed before the runs were seen.

    .venv/bin/python tools/red_light_threshold.py --models MODELS --bag DEV_BAG [DEV_BAG ...] \
        [--drivers SIM/drivers.csv ...]

With ``--drivers`` (one ``drivers.csv`` of ``yieldpred simulate`` per bag, clean runs: the ids
are the simulated vehicles'), the encounters are also counted by what the simulator hid from
every tracker: the driver's class and whether it is one of the red runners
(``jmDriveAfterRedTime``), with the warnings of the model and the naive rule in each group. That
says which alarms no kinematic warning could avoid: a driver of the runners' class who lacks
only the hidden attribute looks the same until it brakes.

The figures in ``core/red_light.py`` come from models trained on a 30-minute corridor (seed 21)
and three 90-minute development runs (seeds 23, 24, 25), made as ``tools/red_light_study.sh``
makes its runs (``yieldpred simulate --minutes 90 --seed S`` then ``yieldpred convert``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from yieldpred_ros import workflow
from yieldpred_ros.core.red_light import DEFAULT_WARNING_THRESHOLD, naive_rule, time_to_bar_rule
from yieldpred_ros.evaluation.red_light import (
    MIN_LEAD_S,
    MODEL_THRESHOLDS,
    Scored,
    f1_score,
    metrics_at,
    prepare,
    probabilities,
    score_units,
)

THRESHOLDS = list(MODEL_THRESHOLDS)
MISS_KINDS = ("seen too late", "crossed within 0.3 s of red", "crossed slower than 5 m/s", "other")


def miss_kind(encounter: Any, first_row_s: float, min_lead_s: float) -> str:
    """Why neither the model nor the rule warned a runner in time: it was first assessed less
    than ``min_lead_s`` before its crossing; it crossed right at red onset (an arrival-time coin
    flip); it crept over the bar after braking; or none of these."""
    if not first_row_s <= encounter.crossing_s - min_lead_s + 1e-6:
        return MISS_KINDS[0]
    if encounter.crossing_s - encounter.red_onset_s < 0.3:
        return MISS_KINDS[1]
    if encounter.crossing_speed_mps < 5.0:
        return MISS_KINDS[2]
    return MISS_KINDS[3]


def event_outcomes(
    model: Scored, rule: Scored, threshold: float, encounters: Any, min_lead_s: float
) -> dict[str, int]:
    """Events by who warned them in time (model at ``threshold``, the naive rule), and the
    events neither did by ``miss_kind``."""
    out = dict.fromkeys(("both", "model only", "rule only", *MISS_KINDS), 0)
    for i in np.flatnonzero(model.event).tolist():
        m, r = bool(model.p_early[i] >= threshold), bool(rule.p_early[i] >= 0.5)
        if m or r:
            out["both" if m and r else "model only" if m else "rule only"] += 1
        else:
            first = model.rows[i][0][0] if model.rows[i] else math.inf
            out[miss_kind(encounters[i], first, min_lead_s)] += 1
    return out


HIDDEN_COLUMNS = ("encounters", "events", "model in time", "model false alarms", "rule in time",
                  "rule false alarms")  # fmt: skip


def hidden_groups(path: Path) -> dict[int, str]:
    """Vehicle id -> "class" or "class, red runner" from a simulator's ``drivers.csv``."""
    with open(path, newline="") as f:
        return {
            int(r["Vehicle_ID"]): r["driver_class"] + (", red runner" if r["red_runner"] == "1" else "")
            for r in csv.DictReader(f)
        }


HARD_BRAKE_MPS2 = -3.0
"""Braking this hard or harder marks when a warned vehicle that did not run began to stop."""


def hidden_counts(
    model: Scored, rule: Scored, threshold: float, encounters: Any, groups: dict[int, str], tracks: Any
) -> tuple[dict[str, list[int]], dict[str, list[float]]]:
    """Per hidden group (``hidden_groups``; "unknown" for an id it lacks): ``HIDDEN_COLUMNS``, and
    for the model's false alarms on vehicles that did not run, when each first braked harder
    than ``HARD_BRAKE_MPS2`` relative to its red onset [s] (from its track; NaN if it never did).
    An encounter counts for a warner's false alarms if it is warned and is no event."""
    by_key = {tr.key: tr for tr in tracks}
    out: dict[str, list[int]] = {}
    onsets: dict[str, list[float]] = {}
    for i, e in enumerate(encounters):
        g = groups.get(e.vehicle_id, "unknown")
        row = out.setdefault(g, [0] * len(HIDDEN_COLUMNS))
        row[0] += 1
        row[1] += int(e.event)
        for k, (sc, q) in enumerate(((model, threshold), (rule, 0.5))):
            if e.event:
                row[2 + 2 * k] += int(sc.p_early[i] >= q)
            else:
                row[3 + 2 * k] += int(sc.p_any[i] >= q)
        if not e.event and model.p_any[i] >= threshold and e.key in by_key:
            tr = by_key[e.key]
            t, a = tr.t, tr.f("accel_mps2")
            hard = t[(t >= e.start_s) & (a <= HARD_BRAKE_MPS2)]
            onsets.setdefault(g, []).append(float(hard[0] - e.red_onset_s) if hard.size else math.nan)
    return out, onsets


def f1(tp: int, alarms: int, events: int) -> float:
    """``evaluate``'s F1 (0 where recall or precision is undefined) of pooled counts."""
    recall = tp / events if events else math.nan
    return f1_score({"recall": recall, "precision": tp / alarms if alarms else math.nan})


def row(tp: int, alarms: int, events: int) -> str:
    r, p = tp / max(events, 1), tp / max(alarms, 1)
    return f"{r:6.3f}  {p:7.3f}  {f1(tp, alarms, events):6.3f}   ({tp}/{alarms}/{events})"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", type=Path, required=True, help="directory written by `yieldpred train`")
    ap.add_argument("--bag", type=Path, nargs="+", required=True, help="development replay bag(s)")
    ap.add_argument("--min-lead", type=float, default=MIN_LEAD_S, help="lead time an event needs [s]")
    ap.add_argument(
        "--threshold", type=float, default=DEFAULT_WARNING_THRESHOLD,
        help="the model's threshold for the table of events by who warned them",
    )  # fmt: skip
    ap.add_argument(
        "--drivers", type=Path, nargs="+", default=None,
        help="the simulator's drivers.csv of each bag, in --bag's order: counts by hidden driver group",
    )  # fmt: skip
    ap.add_argument("--out", type=Path, default=None, help="write the pooled table as JSON")
    args = ap.parse_args()
    if args.drivers is not None and len(args.drivers) != len(args.bag):
        ap.error(f"--drivers: {len(args.drivers)} file(s) for {len(args.bag)} bag(s); give one per bag")
    groups_of = [hidden_groups(p) for p in args.drivers] if args.drivers is not None else None
    hidden: dict[str, list[int]] = {}
    brake_onsets: dict[str, list[float]] = {}
    model = workflow.load_intention(args.models)
    weights = workflow.load_trajectory(args.models)
    params = workflow.load_red_light(args.models)
    pooled = {q: [0, 0, 0] for q in THRESHOLDS}
    rules: dict[str, list[int]] = {"naive": [0, 0, 0], "time_to_bar": [0, 0, 0]}
    outcomes: dict[str, int] = {}
    per_bag: list[dict[str, Any]] = []
    for b, bag in enumerate(args.bag):
        ds = workflow.load_episodes([bag], False)[0][0]
        prep = prepare(ds, model, weights, params, progress=True)
        stamps = [r.state.stamp_s for r in prep.rows]
        scored = score_units(prep.encounters, stamps, prep.unit, probabilities(prep, params), args.min_lead)
        for q in THRESHOLDS:
            m = metrics_at(scored, q, prep.approach_hours)
            for k, key in enumerate(("n_true_positive", "n_alarms", "n_events")):
                pooled[q][k] += int(m[key])
        for name, rule in (("naive", naive_rule), ("time_to_bar", time_to_bar_rule)):
            probs = [float(rule(r.state, params)) for r in prep.rows]
            scored_rule = score_units(prep.encounters, stamps, prep.unit, probs, args.min_lead)
            m = metrics_at(scored_rule, 0.5, prep.approach_hours)
            for k, key in enumerate(("n_true_positive", "n_alarms", "n_events")):
                rules[name][k] += int(m[key])
            if name == "naive":
                got = event_outcomes(scored, scored_rule, args.threshold, prep.encounters, args.min_lead)
                outcomes = {k: outcomes.get(k, 0) + v for k, v in got.items()}
                if groups_of is not None:
                    counts, onsets = hidden_counts(
                        scored, scored_rule, args.threshold, prep.encounters, groups_of[b], ds.tracks
                    )
                    for g, v in onsets.items():
                        brake_onsets.setdefault(g, []).extend(v)
                    for g, row_ in counts.items():
                        hidden[g] = [a + c for a, c in zip(hidden.get(g, [0] * len(row_)), row_, strict=True)]
        n_events = sum(e.event for e in prep.encounters)
        per_bag.append({"bag": str(bag), "n_events": int(n_events), "approach_hours": prep.approach_hours})
        print(f"{bag}: {n_events} events, {prep.approach_hours:.1f} approach-hours", flush=True)
    best = max(THRESHOLDS, key=lambda q: (round(f1(*pooled[q]), 9), -q))
    print(f"\npooled over {len(args.bag)} bag(s), min lead {args.min_lead} s")
    print("threshold  recall  precision    F1   (warned in time / alarms / events)")
    for q in THRESHOLDS:
        tp, al, ev = pooled[q]
        mark = "  <- highest F1" if q == best else ("  (default)" if q == DEFAULT_WARNING_THRESHOLD else "")
        print(f"   {q:4.2f}    {row(tp, al, ev)}{mark}")
    for name, (tp, al, ev) in rules.items():
        print(f"{name:>11s}  {row(tp, al, ev)}")
    print(f"\nevents warned >= {args.min_lead} s ahead, model at {args.threshold:g} and the naive rule:")
    for k in ("both", "model only", "rule only"):
        print(f"  {k:28s} {outcomes.get(k, 0):4d}")
    print("  by neither:")
    for k in MISS_KINDS:
        print(f"    {k:26s} {outcomes.get(k, 0):4d}")
    if hidden:
        print(f"\nencounters by the simulator's hidden driver group (model at {args.threshold:g}, rule):")
        print(f"  {'group':28s} " + "  ".join(f"{c:>18s}" for c in HIDDEN_COLUMNS))
        for g in sorted(hidden, key=lambda g: (-hidden[g][1], g)):
            print(f"  {g:28s} " + "  ".join(f"{v:18d}" for v in hidden[g]))
        print(f"the model's false alarms on vehicles that did not run: first braking <= {HARD_BRAKE_MPS2:g}")
        print("m/s^2 relative to red onset [s], median (10 % / 90 %; never):")
        for g, v in sorted(brake_onsets.items()):
            x = np.array(v)
            f = x[np.isfinite(x)]
            q = np.percentile(f, [50, 10, 90]) if f.size else [math.nan] * 3
            never = int(np.isnan(x).sum())
            print(f"  {g:28s} {q[0]:6.2f}  ({q[1]:.2f} / {q[2]:.2f}; never {never} of {x.size})")
    if args.out is not None:
        keys = ("n_true_positive", "n_alarms", "n_events")
        doc = {
            "bags": per_bag,
            "min_lead_s": args.min_lead,
            "model": {str(q): dict(zip(keys, pooled[q], strict=True)) for q in THRESHOLDS},
            "rules": {k: dict(zip(keys, v, strict=True)) for k, v in rules.items()},
            "highest_f1_threshold": best,
            "event_outcomes": {"threshold": args.threshold, **outcomes},
        }
        if hidden:
            doc["hidden_groups"] = {g: dict(zip(HIDDEN_COLUMNS, v, strict=True)) for g, v in hidden.items()}
            doc["false_alarm_brake_onset_s"] = {
                g: [x if math.isfinite(x) else None for x in v] for g, v in brake_onsets.items()
            }
        args.out.write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
