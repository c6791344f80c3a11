"""The trajectory stage works on the newest data (issue 13): `yieldpred run` in its own process.

Inputs stamped 3 s before the node clock (a stage that fell behind, or a late tracker) are not
predicted: each due slot is skipped and counted on /diagnostics ("stale slot skipped"), so the
node never works through a queue of old frames. Fresh inputs are predicted at once.
"""

from __future__ import annotations

import signal
import time

import pytest
import ros_testlib as lib

from yieldpred_ros import conversions
from yieldpred_ros.ros import qos, topics

pytestmark = pytest.mark.ros


@pytest.mark.timeout(120)
def test_stale_slots_are_skipped_and_fresh_ones_predicted(spawn) -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    ns = "/rt"
    run = spawn("-m", "yieldpred_ros.cli", "run", "--namespace", ns, "--ros-args",
                "-p", "max_slot_age_s:=1.0", "-p", "max_jump_s:=10.0",
                "-p", "fit_cycle_to_period:=true")  # fmt: skip
    with lib.Probe("realtime_probe", namespace=ns) as p:
        t = p.types
        out = p.collect(t.PredictedTrajectoryArray, topics.PREDICTED_TRAJECTORIES, qos.TRAJECTORIES_QOS)
        diag_box = p.collect(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        map_pub = p.publisher(t.IntersectionMap, topics.INTERSECTION_MAP, qos.MAP_QOS)
        spat_pub = p.publisher(t.SignalPhaseAndTiming, topics.SPAT, qos.SPAT_QOS)
        obj_pub = p.publisher(t.TrackedObjectArray, topics.TRACKED_OBJECTS, qos.TRACKED_OBJECTS_QOS)
        map_pub.publish(conversions.map_to_msg(lib.MAP, t))
        p.wait_for_subscribers(obj_pub, alive=run)

        def send(lag_s: float) -> None:
            stamp = round(time.time() - lag_s, 1)
            spat_pub.publish(conversions.spat_to_msg(lib.spat(stamp), t))
            obj_pub.publish(conversions.tracked_frame_to_msg(lib.traffic(stamp, 4), t))
            p.spin_for(0.1)

        def skipped() -> bool:
            vals = lib.diagnostic_values(diag_box, f"{ns}/trajectory")
            return any(v.get("issue stale slot skipped", "0 total").split()[0] != "0" for v in vals)

        deadline = time.monotonic() + 40.0
        while not skipped():  # 3 s behind the node clock: every due slot is skipped
            send(3.0)
            assert time.monotonic() < deadline and run.alive(), "no 'stale slot skipped' on /diagnostics"
        p.spin_for(0.5)
        assert not out, f"{len(out)} trajectory arrays published from stale data"
        deadline = time.monotonic() + 40.0
        while not out:  # fresh data: predicted
            send(0.0)
            assert time.monotonic() < deadline and run.alive(), "fresh data was never predicted"
        newest = max(conversions.time_from_msg(m.header.stamp) for m in out)
        assert time.time() - newest < 2.0
        # the default layout: the trajectory node's solves spread over one process per core
        from yieldpred_ros.ros.trajectory_node import worker_count

        p.spin_for(1.5)
        vals = lib.diagnostic_values(diag_box, f"{ns}/trajectory")
        assert any(v.get("predictor processes") == str(worker_count(0)) for v in vals), vals[-1:]
        # the latched map published again, unchanged: the predictor (its pool, every lambda) stays
        map_pub.publish(conversions.map_to_msg(lib.MAP, t))
        for _ in range(40):  # 4 s: a rebuild (pool restart ~1 s) would show by then
            send(0.0)
        vals = lib.diagnostic_values(diag_box, f"{ns}/trajectory")
        assert vals and vals[-1].get("predictor builds") == "1", vals[-1:]
        # each cycle's loop budget leaves room for what the cycle does after it: below the period
        # (0.5 s) by at least the 30 ms margin, never above cycle_budget_s (0.45 s), never below 0.1 s
        key = "loop budget last cycle [ms]"
        budgets = [float(v[key]) for v in vals if key in v]
        assert budgets and all(100.0 <= b <= 450.0 for b in budgets), budgets[-5:]

    run.popen.send_signal(signal.SIGTERM)
    code = run.wait(timeout=20)
    _, err = run.communicate(timeout=5)
    assert code == 0 and "Traceback" not in err, err
