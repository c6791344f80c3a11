"""Trajectory node: approach states + intentions -> PredictedTrajectoryArray and path markers.

A thin adapter over ``core.trajectory.TrajectoryPredictor``. Every approach-state message is
``observe``d (the per-driver lambda is estimated from history). Prediction runs on a cadence of
``period_s`` of *data* time, not wall time: when the intentions for stamp t arrive (they carry
the stamp of the states they were computed from) and t is the first stamp of a new slot of the
data-time grid (``core.cadence``), the states of stamp t and those intentions are predicted
together. A replay at any
rate -- or through the offline evaluation -- therefore produces the same predictions.

Each cycle's predictions also go out as Autoware's ``autoware_perception_msgs/PredictedObjects``
on ``predicted_objects`` (``publish_predicted_objects``), so an Autoware CAV uses them as is.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
import sys
import time
from collections import OrderedDict, deque
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from yieldpred_ros import cdr, conversions
from yieldpred_ros.conversions import autoware as awc
from yieldpred_ros.core.cadence import cadence_slot
from yieldpred_ros.core.errors import ConfigError, ModelFileError, YieldpredError
from yieldpred_ros.core.geometry import IntersectionMap
from yieldpred_ros.ros import diagnostics as diag
from yieldpred_ros.ros import node_specs, qos, topics
from yieldpred_ros.ros.base_node import YieldpredNode
from yieldpred_ros.ros.intention_node import resolve_model_file
from yieldpred_ros.ros.params import ParamGuard, Value
from yieldpred_ros.ros.perception_node import load_map_file

NODE_NAME = node_specs.TRAJECTORY_NODE
SPECS = node_specs.TRAJECTORY_SPECS
_BUFFER = 64  # stamps of states/intentions kept while waiting for their partner
_OVERHEAD_CYCLES = 20
"""Cycles over which the node's own time around the vehicle loop (merging, covariances,
publishing, warnings, markers) is taken at its worst, to size the next loop's budget
(``fit_cycle_to_period``). Their median was tried: on the synthetic worst case cycles still
overran the period (p99 1.25-1.64 s) and 4.4 % of the predictions were fallbacks. The worst of
the last 5 was tried (2026-12-20, same day): p99 1.57-1.64 s and 39 % fallbacks, against
0.69 s with 20 (docs/notes/runtime.md)."""
_DEADLINE_MARGIN_S = 0.03
"""What is left of ``period_s`` at the end of a cycle that used its whole budget [s]."""
_MIN_LOOP_BUDGET_S = 0.1
"""The loop budget never goes below this, however slow publishing was [s]."""


def autoware_types() -> Any:
    """autoware_perception_msgs' rclpy classes, or a ConfigError saying how to get them."""
    try:
        return awc.rclpy_namespace()
    except ImportError as exc:
        raise ConfigError(
            f"publish_predicted_objects is true but autoware_perception_msgs does not import ({exc}); "
            "run `make setup` (it builds msg_defs/autoware_perception_msgs), source an Autoware "
            "install, or set publish_predicted_objects: false"
        ) from None


def _trajectory_api() -> Any:
    """core.trajectory, imported by name: its predictor is built in parallel with this node."""
    return importlib.import_module("yieldpred_ros.core.trajectory")


def load_weights(path: Path) -> Any:
    if not path.is_file():
        raise ModelFileError(f"trajectory weights file {path} does not exist (parameter weights_file)")
    api = _trajectory_api()
    if not hasattr(api, "TrajectoryWeights"):
        raise ModelFileError(f"cannot load {path}: the trajectory predictor code is not available")
    try:
        return api.TrajectoryWeights.load(path)
    except YieldpredError as exc:
        raise ModelFileError(f"trajectory weights file {path} is unusable: {exc}") from exc
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ModelFileError(
            f"trajectory weights file {path} is unusable: {type(exc).__name__}: {exc}"
        ) from exc


def load_red_light(value: str, weights_path: Path, diagnostics: Any) -> Any:
    """The red-light risk parameters: the file the parameter names (must exist), else the
    red_light.json beside the trajectory weights (the same model directory, as ``yieldpred run
    --models DIR`` and ``evaluate`` use it), else the documented prior (on /diagnostics)."""
    from yieldpred_ros.core.red_light import RED_LIGHT_FILE, RedLightParams

    if value:
        path = Path(value).expanduser()
        if not path.is_file():
            raise ModelFileError(
                f"red-light parameters file {path} does not exist (parameter red_light_file)"
            )
        params = RedLightParams.load(path)
    else:
        params, found = RedLightParams.load_beside(weights_path.parent)
        if found is None:
            missing = weights_path.with_name(RED_LIGHT_FILE)
            diagnostics.gauge("red-light model", f"prior parameters (no {missing})")
            return params
        path = found
    diagnostics.gauge("red-light model", str(path))
    return params


def worker_count(value: int) -> int:
    """The ``workers`` parameter as a process count: 0 = one per CPU core, at most 8."""
    if value > 0:
        return value
    return max(
        1, min(8, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
    )


def predictor_config(values: Mapping[str, Value]) -> Any:
    """PredictorConfig from the node parameters horizon_s and cycle_budget_s (ConfigError naming
    the parameter when a value cannot work)."""
    cls = _trajectory_api().PredictorConfig
    base = cls()
    dt = base.optimizer.dt_s
    horizon_s = float(values["horizon_s"])
    steps = round(horizon_s / dt)
    if abs(steps * dt - horizon_s) > 1e-6:
        raise ConfigError(
            f"parameter horizon_s ({horizon_s:g} s) is not a multiple of the {dt:g} s time step"
        )
    accels = _trajectory_api().CA_BLEND_ACCELS
    if values["ca_blend_accel"] not in accels:
        raise ConfigError(
            f"parameter ca_blend_accel ({values['ca_blend_accel']!r}) must be one of {', '.join(accels)}"
        )
    if bool(values["align_past_bar"]) and bool(values["past_bar_heading"]):
        raise ConfigError(
            "parameters align_past_bar and past_bar_heading are both true; they contradict each "
            "other (past the bar: the approach's axis, or the vehicle's heading): set one"
        )
    budget, period = float(values["cycle_budget_s"]), float(values["period_s"])
    if budget >= period:
        raise ConfigError(
            f"parameter cycle_budget_s ({budget:g} s) must be below period_s ({period:g} s), or "
            "cycles would overrun the cadence"
        )
    return dataclasses.replace(
        base,
        optimizer=dataclasses.replace(base.optimizer, horizon_steps=steps),
        cycle_budget_s=budget,
        lambda_budget_s=float(values["lambda_budget_s"]),
        lambda_after_publish=bool(values["lambda_after_publish"]),  # finish_cycle after publishing
        ca_blend=float(values["ca_blend"]),
        ca_blend_stop=float(values["ca_blend_stop"]),
        ca_blend_accel=str(values["ca_blend_accel"]),
        launch_reference=bool(values["launch_from_accel"]),
        launch_blend=bool(values["launch_from_accel"]),
        align_below_mps=float(values["align_below_mps"]),
        align_past_bar=bool(values["align_past_bar"]),
        reference_smoothing_s=float(values["reference_smoothing_s"]),
        past_bar_heading=bool(values["past_bar_heading"]),
        past_bar_turns=bool(values["past_bar_turns"]),
    )


def nearest_vehicles(states: Sequence[Any], limit: int) -> tuple[list[Any], int]:
    """The ``limit`` states nearest their stop bars (past the bar counts as nearest), and how many
    were left out."""
    if len(states) <= limit:
        return list(states), 0
    key = [s.distance_to_stop_bar_m if math.isfinite(s.distance_to_stop_bar_m) else math.inf for s in states]
    keep = sorted(range(len(states)), key=lambda i: key[i])[:limit]
    return [states[i] for i in sorted(keep)], len(states) - limit


def load_uncertainty(value: str, weights_path: Path) -> tuple[Any, str]:
    """(UncertaintyModel or None, what the diagnostics say about it): an explicit
    ``uncertainty_file`` must load; the default beside the weights may be missing."""
    from yieldpred_ros.core.trajectory.uncertainty import UncertaintyModel

    path = Path(value).expanduser() if value else weights_path.with_name("trajectory_uncertainty.json")
    if not path.is_file():
        if value:
            raise ModelFileError(f"uncertainty file {path} does not exist (parameter uncertainty_file)")
        return None, f"none: no {path.name} beside the weights (yieldpred calibrate); covariances are NaN"
    try:
        return UncertaintyModel.load(path), str(path)
    except YieldpredError as exc:
        raise ModelFileError(f"uncertainty file {path} is unusable: {exc}") from exc


class TrajectoryNode(YieldpredNode):
    """approach_states + intentions -> predicted_trajectories (+ markers, /diagnostics)."""

    def __init__(
        self,
        *,
        context: Context | None = None,
        parameter_overrides: Sequence[Parameter] | None = None,
        node_name: str = NODE_NAME,
    ) -> None:
        super().__init__(node_name, SPECS, context=context, parameter_overrides=parameter_overrides)
        values = self._values
        self._weights_path = resolve_model_file(str(values["weights_file"]), "trajectory.json")
        self._weights = load_weights(self._weights_path)
        self._params = ParamGuard(self, SPECS, values, check=self._check, apply=self._apply)
        self._markers = conversions.rclpy_marker_namespace()
        self._shown_markers: set[tuple[str, int]] = set()  # paths drawn by the last cycle
        self._diag.gauge("weights", str(self._weights_path))
        # per-point position covariances (issue 15 item 3); without a model, said once here
        self._uncertainty, why = load_uncertainty(str(values["uncertainty_file"]), self._weights_path)
        self._diag.gauge("position uncertainty", why)
        self._red_light = load_red_light(str(values["red_light_file"]), self._weights_path, self._diag)
        # every model file is loaded (a broken one stops the start with one sentence) before
        # anything is logged
        if self._uncertainty is None:
            self.get_logger().warning(f"position uncertainty {why}")  # type: ignore[no-untyped-call]
        self._predictor: Any = None
        self._built: tuple[Any, ...] | None = None  # (map, predictor config, workers) it was built for
        self._builds = 0
        self._states: OrderedDict[int, list[Any]] = OrderedDict()
        self._intentions: OrderedDict[int, list[Any]] = OrderedDict()
        self._early_states: OrderedDict[int, list[Any]] = OrderedDict()  # before the first map
        self._last_prediction_key: int | None = None
        # the time a cycle spends outside its vehicle loop, last cycles: a cycle's loop gets the
        # period minus the worst of it, so a whole cycle fits its period and the node never
        # works through a backlog (issue 13); cycle_budget_s stays the upper bound
        self._overheads: deque[float] = deque(maxlen=_OVERHEAD_CYCLES)
        self._last_states_s = -math.inf
        if values["map_file"]:
            self._set_map(load_map_file(str(values["map_file"])))
        else:
            self._diag.condition("map", diag.WARN, "no intersection map received yet")
            self.create_subscription(
                self._types.IntersectionMap, topics.INTERSECTION_MAP, self._on_map, qos.MAP_QOS
            )
        self._pub = self.create_publisher(
            self._types.PredictedTrajectoryArray, topics.PREDICTED_TRAJECTORIES, qos.TRAJECTORIES_QOS
        )
        self._marker_pub = self.create_publisher(
            self._markers.MarkerArray, topics.TRAJECTORY_MARKERS, qos.MARKERS_QOS
        )
        self._warnings_pub = self.create_publisher(
            self._types.RedLightWarningArray, topics.RED_LIGHT_WARNINGS, qos.RED_LIGHT_WARNINGS_QOS
        )
        self._aw_types: Any = None
        self._objects_pub: Any = None
        if values["publish_predicted_objects"]:
            self._aw_types = autoware_types()
            self._objects_pub = self.create_publisher(
                self._aw_types.PredictedObjects,
                topics.PREDICTED_OBJECTS,
                qos.qos_for_topic(topics.PREDICTED_OBJECTS),
            )
        # both read from the serialised bytes (conversions' bulk CDR paths): at 600 vehicles the
        # rclpy objects of the two 10 Hz inputs cost ~10 ms a frame of this node's core
        self.create_subscription(
            self._types.ApproachStateArray,
            topics.APPROACH_STATES,
            self._on_states,
            qos.APPROACH_STATES_QOS,
            raw=True,
        )
        self.create_subscription(
            self._types.IntentionArray, topics.INTENTIONS, self._on_intentions, qos.INTENTIONS_QOS, raw=True
        )

    # -- parameters / map -------------------------------------------------------------------

    @staticmethod
    def _check(values: Mapping[str, Value]) -> str | None:
        try:
            predictor_config(values)
        except (YieldpredError, ValueError, TypeError) as exc:
            return str(exc)
        return None

    def _apply(self, values: Mapping[str, Value]) -> None:
        if self._predictor is not None:
            self._set_map(self._predictor_map, values)

    def _set_map(self, imap: IntersectionMap, values: Mapping[str, Value] | None = None) -> None:
        """(Re)build the predictor for this map and these parameters; the same map again (a
        latched map re-published, a new subscriber's late join) or a change of a parameter the
        predictor does not use (the red-light threshold, marker width) keeps the running one,
        its pool processes and every driver's lambda."""
        api = _trajectory_api()
        config = predictor_config(values or self._params.values)
        workers = worker_count(int(self._params.values["workers"]))
        build = (imap, config, workers)
        if self._predictor is not None and build == self._built:
            return
        self._predictor_map = imap
        self._built = build
        self._builds += 1
        self._diag.gauge("predictor builds", self._builds)
        self.close()
        if workers > 1:
            from yieldpred_ros.core.trajectory.pool import PredictorPool

            self._predictor = PredictorPool(
                self._weights, imap, config, uncertainty=self._uncertainty, stopping=self._red_light,
                workers=workers,
            )  # fmt: skip
        else:
            self._predictor = api.TrajectoryPredictor(
                self._weights, imap, config, uncertainty=self._uncertainty, stopping=self._red_light
            )
        self._diag.gauge("predictor processes", workers)
        self._diag.condition("map", diag.OK)
        early, self._early_states = self._early_states, OrderedDict()
        for key, states in early.items():  # states that came before the first map, in order
            self._take_states(key, states)

    def close(self) -> None:
        """Stop the pool's worker processes (``spin_nodes`` calls this before destroying)."""
        close = getattr(self._predictor, "close", None)
        if callable(close):
            close()

    @diag.guarded
    def _on_map(self, msg: Any) -> None:
        try:
            imap = conversions.map_from_msg(msg)
        except (YieldpredError, ValueError) as exc:
            self._diag.issue("bad map", str(exc), level=diag.ERROR)
            return
        self._set_map(imap)

    # -- inputs -----------------------------------------------------------------------------

    @staticmethod
    def _key(stamp_s: float) -> int:
        return round(stamp_s * 1e6)  # microseconds: the stamps' real resolution, exact dict key

    def _remember(self, buf: OrderedDict[int, list[Any]], key: int, value: list[Any]) -> None:
        buf[key] = value
        while len(buf) > _BUFFER:
            buf.popitem(last=False)

    @diag.guarded
    def _on_states(self, data: bytes) -> None:
        self._diag.tick(topics.APPROACH_STATES)
        try:
            if cdr.is_plain_le(data):  # what rmw_fastrtps sends: read in bulk
                stamp, states = conversions.approach_states_from_cdr(data)
            else:
                msg = deserialize_message(data, self._types.ApproachStateArray)
                stamp, states = conversions.approach_states_from_msg(msg)
        except (YieldpredError, ValueError) as exc:
            self._diag.issue("undecodable approach states", str(exc))
            return
        self._input_age(topics.APPROACH_STATES, stamp)
        if stamp < self._last_states_s - 5.0:
            self._reset("time jumped back; predictor history cleared")
        elif stamp < self._last_states_s:
            self._diag.issue("timestamp went backwards", f"approach states at {stamp:.3f} s; dropped")
            return
        self._last_states_s = stamp
        key = self._key(stamp)
        if self._predictor is None:
            # kept (the last _BUFFER stamps) until the first map builds the predictor: the
            # latched map and the first states can arrive in either order
            self._remember(self._early_states, key, states)
            return
        self._take_states(key, states)

    def _take_states(self, key: int, states: list[Any]) -> None:
        try:
            self._predictor.observe(states)
        except Exception as exc:  # bad history for one vehicle must not kill the node
            self._diag.issue("observe failed", f"{type(exc).__name__}: {exc}", level=diag.ERROR)
        self._remember(self._states, key, states)
        self._maybe_predict(key)

    @diag.guarded
    def _on_intentions(self, data: bytes) -> None:
        self._diag.tick(topics.INTENTIONS)
        try:
            if cdr.is_plain_le(data):
                stamp, _version, estimates = conversions.intentions_from_cdr(data)
            else:
                msg = deserialize_message(data, self._types.IntentionArray)
                stamp, _version, estimates = conversions.intentions_from_msg(msg)
        except (YieldpredError, ValueError) as exc:
            self._diag.issue("undecodable intentions", str(exc))
            return
        self._input_age(topics.INTENTIONS, stamp)
        key = self._key(stamp)
        self._remember(self._intentions, key, estimates)
        self._maybe_predict(key)

    def _reset(self, why: str) -> None:
        self._diag.issue("time jumped back", why, level=diag.OK)
        self._states.clear()
        self._intentions.clear()
        self._early_states.clear()
        self._last_prediction_key = None
        if self._predictor is not None:
            self._predictor.reset()  # lambda, warm starts and state history of the old timeline

    # -- prediction -------------------------------------------------------------------------

    def _maybe_predict(self, key: int) -> None:
        if self._predictor is None or key not in self._states or key not in self._intentions:
            return
        slot = cadence_slot(key * 1e-6, float(self._params.values["period_s"]))
        if self._last_prediction_key is not None and slot <= self._last_prediction_key:
            return
        self._last_prediction_key = slot
        now_s = key * 1e-6
        age = self._age_s(now_s)
        limit = float(self._params.values["max_slot_age_s"])
        if 0.0 < limit < age and diag.ages_comparable(age):
            self._diag.issue(
                "stale slot skipped",
                f"data of {now_s:.1f} s was {age:.2f} s old when due (max_slot_age_s {limit:g}); "
                "the next slot is predicted from newer data",
            )
            return
        states, left_out = nearest_vehicles(self._states[key], int(self._params.values["max_vehicles"]))
        if left_out:
            self._diag.issue(
                "vehicles over max_vehicles",
                f"{left_out} vehicles farthest from their bars not predicted at {now_s:.1f} s",
                count=left_out,
            )
        by_vehicle = {e.vehicle_id: e for e in self._intentions[key]}
        budget = self._loop_budget(float(self._params.values["period_s"]))
        t0 = time.perf_counter()
        try:
            predictions = self._predictor.predict(states, by_vehicle, now_s, budget)
            self._predictor.expire(now_s)
        except Exception as exc:  # a solver bug must not kill the node; say so and go on
            self._diag.issue("prediction failed", f"{type(exc).__name__}: {exc}", level=diag.ERROR)
            return
        elapsed = time.perf_counter() - t0
        frame_id = str(self._params.values["frame_id"])
        t_pub = time.perf_counter()
        self._pub.publish(conversions.trajectories_to_cdr(now_s, predictions, frame_id))
        # Autoware's objects and the markers only while someone listens (a CAV, RViz, a
        # recorder): building them is work no one needs otherwise
        if self._objects_pub is not None and self._objects_pub.get_subscription_count() > 0:
            self._objects_pub.publish(
                awc.predicted_objects_to_cdr(now_s, states, predictions, frame_id, self.get_namespace())
            )
        self._publish_warnings(now_s, states, predictions, by_vehicle, frame_id)
        if self._marker_pub.get_subscription_count() > 0:
            data, self._shown_markers = conversions.trajectory_markers_update_cdr(
                now_s,
                predictions,
                self._shown_markers,
                frame_id,
                line_width_m=float(self._params.values["marker_line_width_m"]),
            )
            self._marker_pub.publish(data)
        self._diag.cycle("trajectory", elapsed)
        publish_s = time.perf_counter() - t_pub
        self._diag.gauge("publishing last cycle [ms]", round(publish_s * 1e3, 1))
        loop_ms = self._predictor.last_stats.loop_ms
        loop_s = loop_ms * 1e-3 if math.isfinite(loop_ms) else elapsed
        self._overheads.append(max(elapsed - loop_s, 0.0) + publish_s)
        if budget is not None:
            self._diag.gauge("loop budget last cycle [ms]", round(budget * 1e3, 1))
        self._report(predictions)
        try:  # the lambda updates: they only change the next cycle, so they come after publishing
            self._predictor.finish_cycle()
        except Exception as exc:
            self._diag.issue("lambda update failed", f"{type(exc).__name__}: {exc}", level=diag.ERROR)

    def _loop_budget(self, period_s: float) -> float | None:
        """This cycle's loop budget: the period, less a margin and the worst time of the last
        cycles outside their loops, never below ``_MIN_LOOP_BUDGET_S``, never above
        ``cycle_budget_s``. None before the first cycle (``cycle_budget_s`` alone)."""
        if not self._overheads or not bool(self._params.values["fit_cycle_to_period"]):
            return None
        room = max(period_s - _DEADLINE_MARGIN_S - max(self._overheads), _MIN_LOOP_BUDGET_S)
        return min(room, float(self._params.values["cycle_budget_s"]))

    def _publish_warnings(
        self,
        now_s: float,
        states: Sequence[Any],
        predictions: Sequence[Any],
        intentions: Mapping[int, Any],
        frame_id: str,
    ) -> None:
        """Red-light-running warnings and the all-red advice of this cycle (every cycle, so an
        empty array says "nobody is warned")."""
        from yieldpred_ros.core.red_light import WarningConfig, red_light_warnings

        v = self._params.values
        config = WarningConfig(
            float(v["red_light_threshold"]),
            float(v["all_red_clearance_m"]),
            float(v["all_red_max_extension_s"]),
        )
        warnings, advice = red_light_warnings(states, predictions, intentions, self._red_light, config, now_s)
        self._warnings_pub.publish(
            conversions.red_light_warnings_to_msg(now_s, warnings, advice, self._types, frame_id)
        )
        self._diag.gauge("red-light warnings last cycle", len(warnings))

    def _report(self, predictions: Sequence[Any]) -> None:
        d = self._diag
        d.gauge("vehicles predicted", len({p.vehicle_id for p in predictions}))
        fallbacks = [p for p in predictions if getattr(p, "fallback", False)]
        d.gauge("fallbacks last cycle", len(fallbacks))
        if fallbacks:
            d.issue(
                "solver fallback",
                f"vehicle {fallbacks[0].vehicle_id}: {fallbacks[0].status}",
                count=len(fallbacks),
            )
        problem = getattr(self._predictor, "last_problem", None)
        if problem:
            d.issue("predictor worker restarted", problem, level=diag.ERROR)
        restarts = getattr(self._predictor, "restarts", None)
        if restarts is not None:
            d.gauge("predictor worker restarts", restarts)
        raw = getattr(self._predictor, "last_stats", None)
        stats: dict[str, Any] = {}
        if dataclasses.is_dataclass(raw) and not isinstance(raw, type):
            stats = dataclasses.asdict(raw)
        elif isinstance(raw, Mapping):
            stats = dict(raw)
        for k, v in sorted(stats.items()):
            if isinstance(v, int | float | str):
                d.gauge(f"predictor {k}", v)


def main(argv: Sequence[str] | None = None) -> int:
    from yieldpred_ros.ros.runner import node_main

    return node_main(TrajectoryNode, argv)


if __name__ == "__main__":
    sys.exit(main())
