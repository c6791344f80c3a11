"""Declared, described and range-checked node parameters.

Each node lists its parameters as :class:`ParamSpec` (default, description, range) and calls
:func:`declare`; the values come from the params file (``/**`` keys for every node,
``/**/<node_name>`` keys for one node under any namespace). :class:`ParamGuard` refuses, with a
reason, any run-time change that is out of range, of the wrong type, read-only, or that the
node's own consistency check rejects -- and only then lets the node apply it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from yieldpred_ros.core.errors import ConfigError

Value = bool | int | float | str


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default (its type is the parameter's type), description, range."""

    name: str
    default: Value
    description: str
    min: float | None = None
    max: float | None = None
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        if self.min is not None and self.max is not None:
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.min), to_value=int(self.max), step=1)]
            elif isinstance(self.default, float):
                d.floating_point_range = [
                    FloatingPointRange(from_value=float(self.min), to_value=float(self.max), step=0.0)
                ]
        return d

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is not acceptable, or None."""
        want = type(self.default)
        if want is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, want) or (want is int and isinstance(value, bool)):
            return f"{self.name} must be a {want.__name__}, got {type(value).__name__} {value!r}"
        if isinstance(value, float) and not math.isfinite(value):
            return f"{self.name} must be finite, got {value!r}"
        if isinstance(value, int | float) and not isinstance(value, bool):
            if self.min is not None and value < self.min:
                return f"{self.name} = {value!r} is below the minimum {self.min:g}"
            if self.max is not None and value > self.max:
                return f"{self.name} = {value!r} is above the maximum {self.max:g}"
        return None


ConsistencyCheck = Callable[[Mapping[str, Value]], str | None]


#: parameters rclpy itself may be given for any node
_ROS_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})


def _coerce(spec: ParamSpec, value: Any) -> Any:
    """A float parameter written as an integer (``1`` for ``1.0``) is that float."""
    if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def overrides(node: Node) -> dict[str, Any]:
    """The values the params file(s), ``-p`` arguments and constructor gave this node."""
    given = getattr(node, "_parameter_overrides", {})  # rclpy keeps them there (Jazzy)
    return {name: p.value for name, p in given.items()}


def declare(
    node: Node, specs: Sequence[ParamSpec], known_elsewhere: Collection[str] = ()
) -> dict[str, Value]:
    """Declare every spec; returns the values in effect.

    A value from a params file or the command line is checked here, by the same rule as a
    change at run time, before rclpy sees it (rclpy would raise its own exception with a
    traceback for a wrong type or an out-of-range value). A parameter given to this node that
    no spec declares is an error too (a typo in a params file would otherwise be ignored),
    unless it is rclpy's own or ``known_elsewhere`` (another yieldpred node's: ``/**`` keys
    reach every node). Every problem is a ConfigError of one sentence.
    """
    given = overrides(node)
    where = f"node {node.get_name()}"
    names = {s.name for s in specs}
    unknown = sorted(
        n
        for n in given
        if n not in names
        and n not in _ROS_PARAMETERS
        and not n.startswith("qos_overrides.")
        and n not in known_elsewhere
    )
    if unknown:
        raise ConfigError(
            f"{where}: unknown parameter(s) {', '.join(unknown)} (a typo in the params file or "
            f"-p argument?); this node's parameters: {', '.join(sorted(names))}"
        )
    values: dict[str, Value] = {}
    for spec in specs:
        value = _coerce(spec, given.get(spec.name, spec.default))
        why = spec.problem(value)
        if why is not None:
            source = "params file or command line" if spec.name in given else "default"
            raise ConfigError(f"{where}: parameter {why} (from the {source})")
        try:
            param = node.declare_parameter(spec.name, value, spec.descriptor(), ignore_override=True)
        except (ParameterException, ValueError, TypeError) as exc:  # defence: our check missed it
            raise ConfigError(f"{where}: parameter {spec.name} = {value!r} refused: {exc}") from None
        values[spec.name] = _coerce(spec, param.value)
    return values


class ParamGuard:
    """On-set-parameters callback: validates, then hands accepted values to ``apply``."""

    def __init__(
        self,
        node: Node,
        specs: Sequence[ParamSpec],
        values: dict[str, Value],
        *,
        check: ConsistencyCheck | None = None,
        apply: Callable[[Mapping[str, Value]], None] | None = None,
    ) -> None:
        self._specs = {s.name: s for s in specs}
        self.values = values
        self._check = check
        self._apply = apply
        if check is not None:
            why = check(values)
            if why is not None:
                raise ConfigError(f"node {node.get_name()}: {why}")
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        candidate = dict(self.values)
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue  # not ours (use_sim_time, ...): let rclpy and other callbacks decide
            if spec.read_only:
                return SetParametersResult(successful=False, reason=f"{p.name} is read-only")
            why = spec.problem(p.value)
            if why is not None:
                return SetParametersResult(successful=False, reason=why)
            value = p.value
            if isinstance(spec.default, float) and isinstance(value, int):
                value = float(value)
            candidate[p.name] = value
        if self._check is not None:
            why = self._check(candidate)
            if why is not None:
                return SetParametersResult(successful=False, reason=why)
        if self._apply is not None:
            try:
                self._apply(candidate)
            except Exception as exc:  # an apply that fails must not leave a half-set node
                return SetParametersResult(successful=False, reason=f"cannot apply: {exc}")
        self.values.clear()
        self.values.update(candidate)
        return SetParametersResult(successful=True, reason="")


def common_specs() -> list[ParamSpec]:
    """Parameters every yieldpred node has."""
    return [
        ParamSpec("frame_id", "map", "map frame of all inputs and outputs (header.frame_id)"),
        ParamSpec(
            "hardware_id",
            "",
            "diagnostics hardware_id of this roadside unit; empty = the node's namespace ('yieldpred' at /)",
            read_only=True,
        ),
        ParamSpec(
            "input_age_warn_s",
            1.0,
            "/diagnostics WARN when an input's data stamp is this much older than the node clock "
            "when it arrives (median over a second) [s]",
            0.01,
            600.0,
        ),
        ParamSpec(
            "input_age_error_s",
            5.0,
            "/diagnostics ERROR above this input age [s]",
            0.01,
            600.0,
        ),
    ]


def _section_node(key: Any) -> str:
    """The node name a params-file section key is for (``*``/``**``: every node)."""
    return str(key).rstrip("/").rsplit("/", 1)[-1]


def check_params_file(path: str, node_names: Collection[str]) -> None:
    """Refuse a params file the nodes would silently half-ignore: not strict YAML (duplicate
    keys, alias bombs), a section for a node that does not exist (``/**/perceptoin_input``),
    or a section without a ``ros__parameters`` mapping. One ConfigError sentence with the line.
    Parameter names and values are then checked by each node (:func:`declare`)."""
    _checked_params_doc(path, node_names)


def _checked_params_doc(path: str, node_names: Collection[str]) -> dict[Any, Any]:
    """The params file's sections, after :func:`check_params_file`'s checks."""
    from yieldpred_ros.core.safe_load import SafeLoadError, load_yaml_file

    try:
        doc = load_yaml_file(path)
    except SafeLoadError as exc:
        raise ConfigError(f"params file {exc}") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"params file {path}: expected node sections (e.g. '/**/intention:'), got {doc!r}")
    known = sorted(node_names)
    for key, section in doc.items():
        name = _section_node(key)
        if name not in ("*", "**") and name not in node_names:
            raise ConfigError(
                f"params file {path}: section {key!r} names no yieldpred node ({', '.join(known)}; "
                "'/**' for all)"
            )
        params = section.get("ros__parameters") if isinstance(section, dict) else None
        if not isinstance(params, dict) or set(section) != {"ros__parameters"}:
            raise ConfigError(f"params file {path}: section {key!r} must hold one 'ros__parameters' mapping")
    return doc


def node_values_from_file(
    path: str, node: str, specs: Sequence[ParamSpec], node_names: Collection[str], every_name: Collection[str]
) -> dict[str, Value]:
    """One node's parameter values as a params file gives them to it (defaults, then ``/**``
    keys, then its own section's), with the checks the node makes at start-up, for offline
    tools that run the node's code without the node (``evaluate --params``). ``every_name``:
    every parameter some node declares (a ``/**`` key of a neighbour is not an error; a name
    nobody declares is). One ConfigError sentence naming the file and the parameter."""
    doc = _checked_params_doc(path, node_names)
    by_name = {sp.name: sp for sp in specs}
    values: dict[str, Value] = {sp.name: sp.default for sp in specs}
    # the node's own section last: its keys outrank the /** ones, as in ROS
    for key, section in sorted(doc.items(), key=lambda kv: _section_node(kv[0]) == node):
        mine = _section_node(key)
        if mine not in ("*", "**", node):
            continue
        for name, value in section["ros__parameters"].items():
            spec = by_name.get(str(name))
            if spec is None:
                if str(name) in _ROS_PARAMETERS:
                    continue
                if mine == node or str(name) not in every_name:
                    raise ConfigError(
                        f"params file {path}: section {key!r}: {node} has no parameter {name!r}"
                    )
                continue
            why = spec.problem(value)
            if why is not None:
                raise ConfigError(f"params file {path}: section {key!r}: {why}")
            values[spec.name] = _coerce(spec, value)
    return values


def params_files(args: Sequence[str]) -> list[str]:
    """The ``--params-file`` arguments of a ROS command line."""
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--params-file"]


def lift_command_line_parameters(
    ros_args: Sequence[str], specs_by_node: Mapping[str, Sequence[ParamSpec]]
) -> tuple[list[str], dict[str, dict[str, Any]]]:
    """Split ``-p NAME:=VALUE`` (``--param``) out of ``ros_args`` into per-node values.

    ROS gives a ``-p`` the rank of a ``/**`` key: a node's own section in a params file
    outranks it. ``yieldpred run`` loads ``config/yieldpred.yaml``, whose node sections list
    almost every parameter, so a user's ``-p period_s:=1.0`` would be silently ignored. The
    values returned here are written, node by node, into one last params file
    (:func:`write_overrides_file`), so a command-line value outranks every file. The value is
    read as rcl reads it (YAML; a number where the parameter is a float, e.g. ``1e3``). A name
    that no node declares (nor rclpy), or a value that is no scalar, stays a plain ``-p``, for
    the node's own one-sentence error. Returns the other arguments, in order, and
    ``{node: {name: value}}``.
    """
    rest: list[str] = []
    lifted: dict[str, dict[str, Any]] = {}
    i = 0
    while i < len(ros_args):
        arg = ros_args[i]
        if arg == "--":  # the end of the ROS arguments
            rest.extend(ros_args[i:])
            break
        if arg in ("-p", "--param") and i + 1 < len(ros_args) and ":=" in ros_args[i + 1]:
            name, text = ros_args[i + 1].split(":=", 1)
            declared = {
                n: next((sp for sp in specs if sp.name == name), None) for n, specs in specs_by_node.items()
            }
            nodes = [n for n, sp in declared.items() if sp is not None or name in _ROS_PARAMETERS]
            # a name means one parameter type in every node that declares it: parsed once
            value = _command_line_value(name, text, next((sp for sp in declared.values() if sp), None))
            if nodes and value is not None:
                for node in nodes:
                    lifted.setdefault(node, {})[name] = value
                i += 2
                continue
        rest.append(arg)
        i += 1
    return rest, lifted


def _command_line_value(name: str, text: str, spec: ParamSpec | None) -> Value | None:
    """``text`` of ``-p name:=text`` as the parameter's value; None when it is no scalar."""
    from yieldpred_ros.core.safe_load import SafeLoadError, load_yaml_text

    if text == "":
        return ""
    try:
        value = load_yaml_text(text, f"-p {name}")
    except SafeLoadError:
        return None
    if isinstance(value, str) and spec is not None and isinstance(spec.default, float):
        try:
            return float(text)
        except ValueError:
            return value
    if isinstance(value, bool | int | float | str):
        return value
    return None


def write_overrides_file(path: str, values: Mapping[str, Mapping[str, Any]]) -> None:
    """A params file with one ``/**/<node>`` section per node of ``values``."""
    import yaml

    doc = {f"/**/{node}": {"ros__parameters": dict(params)} for node, params in values.items() if params}
    with open(path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(doc, fh, sort_keys=True)
