"""Red-light running (issue 15): labels from a track and its SPaT, the risk model, the scoring,
the parameter file and the warnings with their all-red advice. Hand-built data, no ROS."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from yieldpred_ros.core.episodes import RedLightConfig, RedLightEncounter, red_light_encounters
from yieldpred_ros.core.errors import ModelFileError
from yieldpred_ros.core.red_light import (
    RedLightParams,
    WarningConfig,
    applicable,
    assess,
    naive_rule,
    p_no_stop,
    path_crossing,
    red_light_warnings,
    risk_from,
    time_to_bar_rule,
)
from yieldpred_ros.core.tracks import ApproachTrack
from yieldpred_ros.core.types import (
    ApproachState,
    Intention,
    IntentionEstimate,
    IntentionSource,
    PhaseState,
    PredictedTrajectory,
)
from yieldpred_ros.evaluation.red_light import (
    NAIVE_DECEL_SWEEP_MPS2,
    Prepared,
    StageRow,
    fit_red_light,
    matched,
    metrics_at,
    rule_curves,
    rule_probabilities,
    score_units,
)

YELLOW_S, RED_S = 10.0, 14.0  # yellow 10-14 s, red from 14 s, green from 40 s
Y, R, G = PhaseState.PROTECTED_CLEARANCE, PhaseState.STOP_AND_REMAIN, PhaseState.PROTECTED_MOVEMENT_ALLOWED


def _signal(t: float) -> tuple[PhaseState, float, float, float]:
    """(phase, elapsed, remaining, yellow remaining) of signal group 11 at time t."""
    if t < YELLOW_S:
        return G, t, YELLOW_S - t, math.nan
    if t < RED_S:
        return Y, t - YELLOW_S, RED_S - t, RED_S - t
    if t < 40.0:
        return R, t - RED_S, 40.0 - t, math.nan
    return G, t - 40.0, 30.0, math.nan


def state(
    t: float, d: float, v: float, a: float = 0.0, vid: int = 1, phase: PhaseState | None = None
) -> ApproachState:
    ph, el, rem, yrem = _signal(t)
    if phase is not None:  # a state on a phase of its own (not the time line above)
        left = 2.0 if phase.is_yellow else math.nan
        ph, el, rem, yrem = phase, 1.0, left, left
    return ApproachState(
        stamp_s=round(t, 3), vehicle_id=vid, intersection_id=1, direction=1, movement=1, lane=1,
        x_m=-d, y_m=0.0, distance_to_stop_bar_m=d, lateral_offset_m=0.0, speed_mps=v, accel_mps2=a,
        heading_rel_rad=0.0, length_m=4.5, leader_id=-1, gap_m=math.nan, leader_speed_mps=math.nan,
        relative_speed_mps=math.nan, signal_group=11, phase=ph, phase_elapsed_s=el,
        phase_remaining_s=rem, yellow_elapsed_s=el if ph.is_yellow else math.nan,
        yellow_remaining_s=yrem, time_to_intersection_s=d / max(v, 0.5), speed_limit_mps=15.6,
    )  # fmt: skip


def track(
    vid: int, d0: float, speed: float, t0: float = 8.0, t1: float = 20.0, stop_at: float | None = None
) -> ApproachTrack:
    """A vehicle at constant speed from d0 (or braking to stand at ``stop_at`` m before the bar)."""
    states, d, v = [], d0, speed
    for k in range(round((t1 - t0) / 0.1) + 1):
        t = t0 + 0.1 * k
        a = 0.0
        if stop_at is not None and t >= YELLOW_S and v > 0.0:
            a = -v * v / (2.0 * max(d - stop_at, 0.1))
        states.append(state(t, d, v, a, vid))
        v = max(v + a * 0.1, 0.0)
        d -= v * 0.1
    return ApproachTrack.from_states(states)


# -- labels -------------------------------------------------------------------------------------


def test_crossing_after_red_onset_is_an_event_and_before_it_is_not() -> None:
    on_yellow = track(1, 80.0, 15.0)  # 80 m at 8 s, 15 m/s: crosses at 13.33 s, 0.67 s before red
    early = track(2, 40.0, 15.0)  # crosses at 10.67 s: early in the yellow
    late = track(3, 100.0, 15.0)  # crosses at 14.67 s: 0.67 s into red
    stopper = track(4, 60.0, 15.0, stop_at=1.0)
    past = track(5, -5.0, 15.0)  # already past the bar before yellow: no encounter at all
    enc = {e.vehicle_id: e for e in red_light_encounters([on_yellow, early, late, stopper, past])}
    assert set(enc) == {1, 2, 3, 4}
    assert enc[1].crossing_s == pytest.approx(8.0 + 80.0 / 15.0, abs=0.02)
    assert not enc[1].event  # 13.33 s: still yellow
    assert not enc[2].event and enc[2].into_red_s < 0
    assert enc[3].event
    assert enc[3].red_onset_s == pytest.approx(RED_S, abs=1e-6)
    assert enc[3].into_red_s == pytest.approx(8.0 + 100.0 / 15.0 - RED_S, abs=0.02)
    assert enc[3].crossing_speed_mps == pytest.approx(15.0)
    assert enc[3].first_phase == Y
    assert not enc[4].event and math.isnan(enc[4].crossing_s)  # stopped before the bar
    assert enc[4].red_onset_s == pytest.approx(RED_S)


def test_a_vehicle_arriving_on_red_that_stops_and_leaves_on_green_is_no_event() -> None:
    states = [state(20.0 + 0.1 * k, max(30.0 - 1.0 * k, 2.0), max(10.0 - 0.5 * k, 0.0)) for k in range(200)]
    states += [state(40.0 + 0.1 * k, 2.0 - 0.8 * k, 8.0) for k in range(1, 20)]  # goes on green
    (enc,) = red_light_encounters([ApproachTrack.from_states(states)])
    assert enc.first_phase == R and not enc.event and math.isnan(enc.crossing_s)


def test_creeping_over_the_bar_on_red_is_no_event_and_turns_are_configurable() -> None:
    creep = [state(15.0 + 0.1 * k, 0.3 - 0.05 * k, 0.5) for k in range(12)]
    (enc,) = red_light_encounters([ApproachTrack.from_states(creep)])
    assert not enc.event and math.isfinite(enc.crossing_s)
    assert red_light_encounters([ApproachTrack.from_states(creep)], RedLightConfig(movements=(3,))) == []
    with pytest.raises(Exception, match="min_crossing_speed_mps"):
        RedLightConfig(min_crossing_speed_mps=-1.0)


# -- risk model ---------------------------------------------------------------------------------


def test_stopping_term_rises_with_required_deceleration_and_with_not_braking() -> None:
    params = RedLightParams()
    ps = [p_no_stop(state(15.0, d, 15.0), params) for d in (80.0, 40.0, 25.0, 15.0, 8.0)]
    assert all(b >= a for a, b in itertools.pairwise(ps)) and ps[0] < 0.01 and ps[-1] > 0.99
    fitted = replace(params, brake_accel_coef=0.7)
    braking, not_braking = state(15.0, 25.0, 15.0, a=-3.0), state(15.0, 25.0, 15.0, a=1.0)
    assert p_no_stop(not_braking, fitted) > p_no_stop(braking, fitted)
    # a vehicle that reaches the bar before red at its speed does not have to stop
    assert p_no_stop(state(12.0, 10.0, 15.0), params) == 0.0


def test_stopping_term_steps_where_the_naive_rule_says_runner() -> None:
    # the fitted form: no linear term, a step at the rule's test (4.5 m/s^2 comfortable)
    params = RedLightParams(
        brake_intercept=-5.0, brake_required_coef=0.0, brake_rule_coef=7.0, naive_comfort_decel_mps2=4.5
    )
    below, above = state(13.0, 26.0, 15.0), state(13.0, 24.0, 15.0)  # needs 4.33 / 4.69 m/s^2
    assert not naive_rule(below, params) and naive_rule(above, params)
    assert p_no_stop(below, params) < 0.01
    assert p_no_stop(above, params) > 0.5
    assert p_no_stop(above, params) == pytest.approx(1.0 / (1.0 + math.exp(-2.0)))


def test_fitting_puts_the_step_on_the_rule_test_not_on_a_slope() -> None:
    # runners need 4.8-7.3 m/s^2 and keep going; stoppers need 2-4.3 m/s^2, plus a few that brake
    # hard from 4.7-6 m/s^2: the event share is a step at the fitted comfortable deceleration
    encs, rows, unit = [], [], []
    cases = [(d, True) for d in np.linspace(15.5, 23.5, 16).tolist()]
    cases += [(d, False) for d in np.linspace(27.0, 55.0, 40).tolist()] + [(d, False) for d in (19.0, 24.0)]
    for vid, (d, runs) in enumerate(cases, start=1):
        encs.append(RedLightEncounter(vid, 1, 1, 1, 11, 13.0, 15.0, Y, d, RED_S, 15.0 if runs else math.nan,
                                      15.0, runs))  # fmt: skip
        rows.append(StageRow(state(13.0, d, 15.0, vid=vid), 0.0, math.nan, math.nan))
        unit.append(vid - 1)
    params = fit_red_light([Prepared(encs, rows, unit, 1.0, 1.0, 1)], min_lead_s=1.0)
    assert params.info["stopping_logistic"] == "fitted"
    assert params.brake_required_coef == 0.0 and params.brake_rule_coef > 1.0
    assert 4.25 <= params.naive_comfort_decel_mps2 <= 4.75
    assert p_no_stop(state(13.0, 20.0, 15.0), params) > 0.5 > p_no_stop(state(13.0, 35.0, 15.0), params)


def test_a_version_1_file_loads_without_the_rule_term_and_keeps_its_behaviour(tmp_path: Path) -> None:
    doc = RedLightParams(brake_intercept=-6.0, brake_required_coef=1.5, brake_accel_coef=0.7).to_dict()
    doc["version"] = 1
    del doc["params"]["brake_rule_coef"], doc["params"]["brake_speed_ratio_coef"]
    (tmp_path / "v1.json").write_text(json.dumps(doc))
    old = RedLightParams.load(tmp_path / "v1.json")
    assert old.brake_rule_coef == 0.0 and old.brake_required_coef == 1.5
    doc["params"]["brake_rule_coef"] = 1.0  # a version-1 file with the new key is not version 1
    (tmp_path / "v1x.json").write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match="exactly the keys"):
        RedLightParams.load(tmp_path / "v1x.json")


def test_a_version_2_file_loads_without_the_speed_term_and_keeps_its_behaviour(tmp_path: Path) -> None:
    doc = RedLightParams(
        brake_intercept=-5.0, brake_required_coef=0.0, brake_rule_coef=7.0, naive_comfort_decel_mps2=4.5
    ).to_dict()
    doc["version"] = 2
    del doc["params"]["brake_speed_ratio_coef"]
    (tmp_path / "v2.json").write_text(json.dumps(doc))
    old = RedLightParams.load(tmp_path / "v2.json")
    assert old.brake_speed_ratio_coef == 0.0 and old.brake_rule_coef == 7.0
    st = state(13.0, 24.0, 15.0)
    assert p_no_stop(st, old) == pytest.approx(1.0 / (1.0 + math.exp(-2.0)))
    doc["version"] = 4
    (tmp_path / "v4.json").write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match="version 4, expected 1 to 3"):
        RedLightParams.load(tmp_path / "v4.json")


def test_fitting_learns_that_speeders_flagged_by_the_rule_run() -> None:
    # half a second of yellow left; every vehicle near the bar needs 7-10 m/s^2 and cannot make
    # it (the rule says "runner"): those above the limit go on, those below it brake hard and
    # stop. The speed term, not the rule, tells them apart.
    encs, rows, unit = [], [], []
    t = RED_S - 0.5
    limit = state(t, 20.0, 15.0).speed_limit_mps
    fast_v, slow_v = 1.25 * limit, 0.8 * limit
    cases = [(d, fast_v, True) for d in np.linspace(22.0, 28.0, 24).tolist()]
    cases += [(d, slow_v, False) for d in np.linspace(8.0, 10.0, 24).tolist()]
    cases += [(d, slow_v, False) for d in np.linspace(35.0, 55.0, 20).tolist()]  # can stop
    for vid, (d, v, runs) in enumerate(cases, start=1):
        crossing = t + 2.0 if runs else math.nan
        encs.append(RedLightEncounter(vid, 1, 1, 1, 11, t, t + 2.0, Y, d, RED_S, crossing, v, runs))
        rows.append(StageRow(state(t, d, v, vid=vid), 0.0, math.nan, math.nan))
        unit.append(vid - 1)
    params = fit_red_light([Prepared(encs, rows, unit, 1.0, 1.0, 1)], min_lead_s=1.0)
    assert params.brake_speed_ratio_coef > 1.0
    fast, slow = state(t, 25.0, fast_v), state(t, 9.0, slow_v)
    assert naive_rule(fast, params) and naive_rule(slow, params)
    assert p_no_stop(fast, params) > 0.5 > p_no_stop(slow, params)


def _pass_path(st: ApproachState, speed: float, p: float) -> PredictedTrajectory:
    t = 0.1 * np.arange(1, 31)
    d = st.distance_to_stop_bar_m - speed * t
    z = np.zeros(30)
    return PredictedTrajectory(
        st.vehicle_id, st.stamp_s, Intention.PASS, p, 0.5, 0.1, t, -d, z, d, np.full(30, speed), z, z
    )


def test_risk_follows_the_pass_path_against_the_red_onset_and_stays_a_probability() -> None:
    params = RedLightParams()
    st = state(12.0, 32.0, 15.0)  # 2 s of yellow left; at 15 m/s it would arrive 0.13 s into red
    for speed, want in ((30.0, 0.0), (5.0, 1.0)):  # PASS path crosses at 13.07 s / at 18.4 s
        t_c, v_c = path_crossing(_pass_path(st, speed, 1.0))
        assert t_c == pytest.approx(12.0 + 32.0 / speed, abs=1e-6) and v_c == pytest.approx(speed)
        risk = risk_from(st, 1.0, t_c, v_c, params)
        assert risk.probability == pytest.approx(want, abs=0.02)
    t_c, v_c = path_crossing(_pass_path(st, 5.0, 1.0))
    probs = [risk_from(st, p, t_c, v_c, params).probability for p in (0.0, 0.3, 0.7, 1.0)]
    assert all(b >= a for a, b in itertools.pairwise(probs))
    assert all(0.0 <= p <= 1.0 for p in probs) and probs[0] < 0.5 < probs[-1]
    # P(pass) = 0: only the stopping term is left
    assert risk_from(st, 0.0, t_c, v_c, params).probability == pytest.approx(p_no_stop(st, params))
    assert 0.0 < p_no_stop(st, params) < 1.0


def test_rules_flag_a_vehicle_that_can_neither_stop_nor_make_it() -> None:
    params = RedLightParams(naive_comfort_decel_mps2=3.0, ttb_margin_s=1.0)
    caught = state(13.0, 25.0, 15.0)  # 1 s of yellow left, needs 4.5 m/s^2, 1.67 s to the bar
    assert naive_rule(caught, params) and time_to_bar_rule(caught, params)
    assert not naive_rule(state(13.0, 80.0, 15.0), params)  # can stop comfortably
    assert not time_to_bar_rule(state(13.0, 10.0, 15.0), params)  # makes it before red
    assert not naive_rule(state(13.0, 25.0, 0.2), params)  # standing: not assessed


# -- scoring -------------------------------------------------------------------------------------


def _enc(vid: int, event: bool, crossing: float) -> RedLightEncounter:
    return RedLightEncounter(vid, 1, 1, 1, 11, 10.0, 15.0, Y, 60.0, RED_S, crossing, 15.0, event)


def test_scoring_counts_recall_precision_and_lead_time_per_encounter() -> None:
    encs = [_enc(1, True, 15.0), _enc(2, True, 15.0), _enc(3, True, 15.0), _enc(4, False, math.nan),
            _enc(5, False, 12.0), _enc(6, False, math.nan)]  # fmt: skip
    rows = [  # (stamp, encounter, probability)
        (12.0, 0, 0.2), (13.5, 0, 0.9),  # event 1 warned 1.5 s ahead: true positive
        (14.5, 1, 0.95),  # event 2 warned 0.5 s ahead: too late, a false alarm
        (12.0, 2, 0.1),  # event 3 never warned: missed
        (11.0, 3, 0.6), (11.5, 3, 0.7),  # a vehicle that stopped: false alarm
        (11.0, 4, 0.3),  # below the threshold: nothing
    ]
    sc = score_units(encs, [r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows], 1.0)
    m = metrics_at(sc, 0.5, approach_hours=2.0)
    assert (m["n_events"], m["n_alarms"], m["n_true_positive"]) == (3, 3, 1)
    assert m["recall"] == pytest.approx(1 / 3) and m["precision"] == pytest.approx(1 / 3)
    assert m["n_events_warned_too_late"] == 1 and m["n_false_alarms_no_event"] == 1
    assert m["false_alarms_per_approach_hour"] == pytest.approx(1.0)
    assert m["lead_times_s"] == [0.5, 1.5]
    lax = score_units(encs, [r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows], 0.25)
    assert metrics_at(lax, 0.5, 2.0)["n_true_positive"] == 2  # a 0.25 s lead accepts event 2
    assert metrics_at(sc, 0.15, 2.0)["n_alarms"] == 4


def test_matched_takes_the_best_precision_at_a_recall_at_least_the_others() -> None:
    curve = {"threshold": [0.3, 0.5, 0.7, 0.9], "recall": [0.9, 0.8, 0.8, 0.5],
             "precision": [0.4, 0.6, 0.7, 0.9]}  # fmt: skip
    assert matched(curve, 0.8) == {"threshold": 0.7, "recall": 0.8, "precision": 0.7}
    assert matched(curve, 0.85) == {"threshold": 0.3, "recall": 0.9, "precision": 0.4}
    assert matched(curve, 0.95) is None  # no setting reaches it
    assert matched(curve, math.nan) is None


def test_a_rules_own_curve_passes_through_its_fitted_constant_and_trades_recall() -> None:
    """The naive rule swept over its comfortable deceleration: at the fitted constant it scores
    what the rule itself scores; a gentler constant flags more (more recall, more alarms)."""
    runner = track(1, 97.5, 15.0)  # constant speed: crosses 0.5 s after red onset
    stopper = track(2, 34.0, 15.0, t0=13.0, stop_at=2.0)  # seen 1 s before red, brakes at ~3.5 m/s^2
    encs = red_light_encounters([runner, stopper], RedLightConfig())
    rows = [StageRow(tr.state(k), 0.0, math.nan, math.nan) for tr in (runner, stopper)
            for k in range(0, len(tr), 5) if applicable(tr.state(k), RedLightParams())]  # fmt: skip
    index = {e.vehicle_id: i for i, e in enumerate(encs)}
    unit = [index.get(r.state.vehicle_id) if encs[index[r.state.vehicle_id]].start_s - 1e-6 <= r.state.stamp_s
            <= encs[index[r.state.vehicle_id]].end_s + 1e-6 else None for r in rows]  # fmt: skip
    prep = Prepared(encs, rows, unit, 1.0, 1.0, 1)
    params = RedLightParams(naive_comfort_decel_mps2=4.5)
    curves = rule_curves(prep, rule_probabilities(rows, params), 1.0)
    naive = curves["naive"]
    assert naive["comfort_decel_mps2"] == list(NAIVE_DECEL_SWEEP_MPS2)
    k = naive["comfort_decel_mps2"].index(4.5)
    stamps = [r.state.stamp_s for r in rows]
    own = metrics_at(
        score_units(encs, stamps, unit, [float(naive_rule(r.state, params)) for r in rows], 1.0), 0.5, 1.0
    )
    assert (naive["recall"][k], naive["precision"][k]) == (own["recall"], own["precision"])
    points = zip(naive["recall"], naive["precision"], strict=True)
    at = dict(zip(naive["comfort_decel_mps2"], points, strict=True))
    assert at[3.0] == (1.0, 0.5)  # a gentle constant flags the stopper too
    assert at[4.5] == (1.0, 1.0)
    assert at[8.0][0] == 0.0  # a harsh one flags the runner too late
    assert set(curves["time_to_bar"]) == {"margin_s", "recall", "precision", "false_alarms_per_approach_hour"}


# -- parameter file -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("mutate", "words"),
    [
        (lambda d: d.update(format="other"), "not a yieldpred red-light file"),
        (lambda d: d.update(version=7), "red-light version 7"),
        (lambda d: d["params"].pop("reach_m"), "exactly the keys"),
        (lambda d: d["params"].update(timing_sd0_s=-1.0), "params.timing_sd0_s"),
        (lambda d: d["params"].update(brake_intercept="x"), "params.brake_intercept"),
        (lambda d: d.update(info=[]), "'info' must be an object"),
    ],
)
def test_a_bad_parameter_file_is_refused_with_one_sentence(tmp_path: Path, mutate, words: str) -> None:
    doc = RedLightParams().to_dict()
    mutate(doc)
    path = tmp_path / "red_light.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelFileError) as exc:
        RedLightParams.load(path)
    text = str(exc.value)
    assert words in text and str(path) in text and "\n" not in text


def test_parameter_file_round_trips_and_unreadable_json_is_one_sentence(tmp_path: Path) -> None:
    params = RedLightParams(brake_intercept=-3.0, info={"n_events": 4})
    params.save(tmp_path / "a.json")
    assert RedLightParams.load(tmp_path / "a.json") == params
    (tmp_path / "b.json").write_text("{not json")
    with pytest.raises(ModelFileError, match="cannot read the red-light parameters"):
        RedLightParams.load(tmp_path / "b.json")


# -- warnings and the all-red advice ------------------------------------------------------------


def test_warnings_and_all_red_advice_capped_by_the_parameter() -> None:
    runner = state(15.0, 12.0, 15.0, vid=7, phase=R)  # on red, needs 9.4 m/s^2
    calm = state(15.0, 90.0, 10.0, vid=8, phase=R)
    other = replace(state(15.0, 50.0, 12.0, vid=9, phase=R), intersection_id=2)
    params = RedLightParams()
    warnings, advice = red_light_warnings([runner, calm, other], [], {}, params, WarningConfig(), 15.0)
    assert [w.vehicle_id for w in warnings] == [7]
    w = warnings[0]
    assert w.probability > 0.9 and w.crossing_s == pytest.approx(15.8) and w.warning_s == 15.0
    by_int = {a.intersection_id: a for a in advice}
    assert by_int[1].extension_advised and by_int[1].vehicle_ids == (7,)
    # clears 20 m + 4.5 m past the bar at 15 m/s after crossing at 15.8 s
    assert by_int[1].duration_s == pytest.approx(0.8 + 24.5 / 15.0)
    assert not by_int[2].extension_advised and by_int[2].duration_s == 0.0
    _, capped = red_light_warnings([runner], [], {}, params, WarningConfig(max_extension_s=1.0), 15.0)
    assert capped[0].duration_s == 1.0
    none, _ = red_light_warnings([runner], [], {}, params, WarningConfig(threshold=1.0), 15.0)
    assert none == []


def test_the_risk_takes_the_intentions_p_pass_not_the_corrected_pass_mode() -> None:
    """The published PASS mode already holds the stopping term's share (core.modes):
    the risk counts that term once, from the intention's own P(pass)."""
    params = RedLightParams()
    st = state(12.0, 32.0, 15.0)  # yellow, 2 s left, arrives just after red at its speed
    est = IntentionEstimate(st.vehicle_id, st.stamp_s, 0.2, 0.8, IntentionSource.LEARNED, "")
    path = _pass_path(st, 5.0, 0.9)  # published at 0.9 after the correction
    t_c, v_c = path_crossing(path)
    risk = assess(st, [path], params, est)
    assert risk is not None
    assert risk.p_pass == pytest.approx(0.2)
    assert risk.probability == pytest.approx(risk_from(st, 0.2, t_c, v_c, params).probability)
    assert risk.probability != pytest.approx(risk_from(st, 0.9, t_c, v_c, params).probability)
