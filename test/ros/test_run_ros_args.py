"""`yieldpred run ... --ros-args` passes remaps and parameters to ROS as `ros2 run` does, and
/diagnostics names the roadside unit (hardware_id = the namespace unless a parameter says).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import ros_testlib as lib
from test_autoware_map_and_frames import write_map

from yieldpred_ros.ros import qos, topics

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.ros


@pytest.mark.timeout(90)
def test_run_takes_remaps_and_parameters_after_ros_args(spawn, tmp_path: Path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    run = spawn(
        "-m", "yieldpred_ros.cli", "run", "--nodes", "perception", "--namespace", "/rsu7",
        "--map", str(write_map(tmp_path)),
        "--ros-args", "-r", "intersection_map:=cav_map", "-p", "frame_id:=rsu7_map",
    )  # fmt: skip
    with lib.Probe("ros_args_probe", namespace="/rsu7") as p:
        maps = p.collect(p.types.IntersectionMap, "/rsu7/cav_map", qos.MAP_QOS)
        diag_box = p.collect(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        p.wait(lambda: bool(maps), 30.0, "the map on the remapped topic", alive=run)
        p.wait(
            lambda: bool(lib.diagnostic_values(diag_box, "perception_input")), 15.0, "diagnostics", alive=run
        )
        # the map file says frame 'map', the -p override 'rsu7_map': the cross-check names both
        cond = lib.diagnostic_values(diag_box, "perception_input")[-1].get("condition frame_id", "")
        assert "the map 'map'" in cond and "parameter frame_id 'rsu7_map'" in cond, cond
        hw = {st.hardware_id for arr in diag_box for st in arr.status}
        assert hw == {"rsu7"}
    code, _, err = run.stop()
    assert code == 0, err


@pytest.mark.timeout(60)
def test_hardware_id_parameter_wins_over_the_namespace(spawn, tmp_path: Path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    node = spawn(
        "-m", "yieldpred_ros.ros.perception_node", "--ros-args",
        "-p", f"map_file:={write_map(tmp_path)}", "-p", "hardware_id:=lankershim-rsu-3",
    )  # fmt: skip
    with lib.Probe("hw_probe") as p:
        diag_box = p.collect(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        p.wait(lambda: bool(diag_box), 20.0, "diagnostics", alive=node)
        assert {st.hardware_id for arr in diag_box for st in arr.status} == {"lankershim-rsu-3"}


def _get_parameters(p: lib.Probe, node: str, names: list[str], alive: object) -> list[object]:
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    get = p.node.create_client(GetParameters, f"{node}/get_parameters")
    p.wait(get.service_is_ready, 30.0, f"{node}/get_parameters", alive=alive)
    future = get.call_async(GetParameters.Request(names=names))
    p.wait(future.done, 10.0, f"{node}/get_parameters response", alive=alive)
    return [parameter_value_to_python(v) for v in future.result().values]


@pytest.mark.timeout(120)
def test_command_line_outranks_the_params_file_in_every_process(spawn, tmp_path: Path) -> None:
    """config/yieldpred.yaml has a section for each node, which ROS ranks above a plain -p:
    `run` must still give the isolated trajectory node (a child process) the --models weights
    and a -p value, and the in-process nodes theirs, over the file's entries."""
    import shutil

    models = tmp_path / "models"
    shutil.copytree(REPO / "config" / "models", models)
    run = spawn(
        "-m", "yieldpred_ros.cli", "run", "--nodes", "intention", "trajectory", "--namespace", "/rsu8",
        "--models", str(models),
        "--ros-args", "-p", "period_s:=1.5", "-p", "red_light_threshold:=1", "-p", "frame_id:=rsu8_map",
    )  # fmt: skip
    with lib.Probe("precedence_probe", namespace="/rsu8") as p:
        traj = _get_parameters(
            p, "/rsu8/trajectory", ["weights_file", "period_s", "red_light_threshold", "frame_id"], run
        )
        assert traj == [str(models / "trajectory.json"), 1.5, 1.0, "rsu8_map"]
        intent = _get_parameters(p, "/rsu8/intention", ["model_file", "frame_id"], run)
        assert intent == [str(models / "intention.json"), "rsu8_map"]
    code, _, err = run.stop()
    assert code == 0, err


def test_lifting_minus_p_keeps_ros_semantics_for_what_it_cannot_place() -> None:
    from yieldpred_ros.ros.node_specs import SPECS_BY_NODE
    from yieldpred_ros.ros.params import lift_command_line_parameters

    rest, lifted = lift_command_line_parameters(
        [
            "-r", "spat:=/x/spat", "-p", "period_s:=1e0", "--param", "frame_id:=m1",
            "-p", "no_such_parameter:=3", "-p", "use_sim_time:=true", "-p", "map_file:=",
            "-p", "period_s:=[1, 2]", "--", "-p", "period_s:=9.0",
        ],
        SPECS_BY_NODE,
    )  # fmt: skip
    # unknown names and non-scalar values stay plain -p (the node's own error names them);
    # nothing after "--" is ROS's
    assert rest == [
        "-r", "spat:=/x/spat", "-p", "no_such_parameter:=3", "-p", "period_s:=[1, 2]",
        "--", "-p", "period_s:=9.0",
    ]  # fmt: skip
    assert lifted["trajectory"] == {"period_s": 1.0, "frame_id": "m1", "use_sim_time": True, "map_file": ""}
    assert lifted["perception_input"] == {"frame_id": "m1", "use_sim_time": True, "map_file": ""}
    assert lifted["intention"] == {"frame_id": "m1", "use_sim_time": True}
