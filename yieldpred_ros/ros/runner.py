"""Start nodes in one process (single-threaded executor by default); clean exit on Ctrl-C and SIGTERM.

Shutdown is lifecycle-aware: SIGINT or SIGTERM (or the end of ``duration_s``) stops the spin
loop while the ROS context is still up; then every node's timers are cancelled, each node
publishes a last ``/diagnostics`` status "shutting down" (level OK), the executor spins
briefly so it is sent (and an in-process recorder takes it in), the recorder closes its bag
complete, and the process exits 0. A second signal during that is ignored; it takes < 1 s.

The same function serves ``yieldpred run`` (three nodes, optionally a recorder) and each
node's own console script (``ros2 run yieldpred_ros intention_node``). A node that cannot
start (missing model, bad map, out-of-range parameter) raises a ``YieldpredError``; it is
printed as one sentence and the process exits with code 1, without a trace.
"""

from __future__ import annotations

import contextlib
import gc
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from yieldpred_ros.core.errors import YieldpredError

REPO_ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "yieldpred_ros"

NodeFactory = Callable[..., Any]


def share_dir() -> Path:
    """``config/`` and ``launch/`` live here: the source checkout, else the install's share."""
    if (REPO_ROOT / "config" / "yieldpred.yaml").exists():
        return REPO_ROOT
    for prefix in [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]:
        candidate = Path(prefix) / "share" / PACKAGE
        if (candidate / "config").exists():
            return candidate
    return REPO_ROOT


def default_params_file() -> Path:
    return share_dir() / "config" / "yieldpred.yaml"


def default_model_dir() -> Path:
    return share_dir() / "config" / "models"


def ros_args(
    params_file: str | Path | None = None,
    namespace: str | None = None,
    extra: Sequence[str] = (),
) -> list[str]:
    """Command-line arguments for rclpy.init: params file and namespace remap."""
    args = ["yieldpred", "--ros-args"]
    if params_file:
        args += ["--params-file", str(params_file)]
    if namespace:
        ns = "/" + namespace.strip("/")
        args += ["-r", f"__ns:={ns}"]
    args += list(extra)
    return args


def freeze_startup_heap() -> None:
    """Move everything alive after start-up out of the garbage collector's reach.

    The imports (numpy, scipy, pgmpy, CasADi) leave ~150k tracked objects that never die; a
    full collection walks them all and stalled a 10 Hz callback by 35-65 ms a few times a
    minute (measured in the node process: the p99 of tools/bench_nodes.py). Frozen, they are
    never scanned again; only objects created while running are.
    """
    gc.collect()
    gc.freeze()


def _check_params_files(args: Sequence[str]) -> None:
    from yieldpred_ros.ros.node_specs import NODE_NAMES, RECORDER_NODE
    from yieldpred_ros.ros.params import check_params_file, params_files

    names = {*NODE_NAMES, RECORDER_NODE}
    for path in params_files(args):
        check_params_file(path, names)


#: how long the executor keeps spinning after the last statuses were published [s]
FINAL_SPIN_S = 0.5


@contextlib.contextmanager
def _stop_on_signals(stop: threading.Event) -> Any:
    """SIGINT and SIGTERM set ``stop`` (instead of shutting the ROS context down at once);
    previous handlers come back afterwards. Only possible in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda _signum, _frame: stop.set())
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _spin_until(executor: Any, context: Any, stop: threading.Event, deadline: float | None) -> None:
    """Spin in short slices so a signal (which only sets ``stop``) is seen within 0.1 s."""
    while context.ok() and not stop.is_set():
        timeout = 0.1
        if deadline is not None:
            timeout = min(timeout, deadline - time.monotonic())
            if timeout <= 0:
                return
        executor.spin_once(timeout_sec=timeout)


CHILD_STOP_S = 30.0
"""How long the spin goes on for child processes (an isolated trajectory node) to stop."""


def _stop_children(children: Sequence[Any], executor: Any, context: Any) -> None:
    """Ask the child processes (``subprocess.Popen``) to stop with SIGINT and keep spinning
    while they do, so what they publish last (their "shutting down" status) is still heard and
    recorded by this process's nodes."""
    alive = [c for c in children if c.poll() is None]
    for child in alive:
        with contextlib.suppress(OSError):
            child.send_signal(signal.SIGINT)
    deadline = time.monotonic() + CHILD_STOP_S
    with contextlib.suppress(Exception):  # best effort: the caller kills what is left
        while context.ok() and time.monotonic() < deadline and any(c.poll() is None for c in alive):
            executor.spin_once(timeout_sec=0.05)


def _announce_shutdown(nodes: Sequence[Any], executor: Any, context: Any) -> None:
    """Stop every timer, publish each node's last status, let it go out (and be recorded)."""
    from yieldpred_ros.ros.diagnostics import NodeDiagnostics

    for node in nodes:
        for timer in list(node.timers):
            timer.cancel()
    for node in nodes:
        diag = getattr(node, "_diag", None)
        if isinstance(diag, NodeDiagnostics):
            diag.shutting_down()
    stop = threading.Event()
    with contextlib.suppress(Exception):  # best effort: the nodes are going anyway
        _spin_until(executor, context, stop, time.monotonic() + FINAL_SPIN_S)


def spin_nodes(
    factories: Sequence[NodeFactory],
    args: Sequence[str] | None = None,
    *,
    num_threads: int | None = None,
    on_started: Callable[[list[Any]], None] | None = None,
    duration_s: float | None = None,
    executor_kind: str = "single",
    children: Sequence[Any] = (),
) -> int:
    """Init rclpy with ``args``, build the nodes, spin until shutdown; returns an exit code.

    ``duration_s`` stops after that many wall seconds (recording a fixed span, tests). Nodes
    with a ``close()`` method (the recorder) are closed before they are destroyed.
    ``children`` (``subprocess.Popen``: nodes started in processes of their own) are stopped
    first, while this process still spins and records.
    """
    try:  # before rclpy parses them: its own errors would be tracebacks
        _check_params_files(list(args) if args is not None else sys.argv)
    except YieldpredError as exc:
        print(f"yieldpred: error: {exc}", file=sys.stderr)
        return 1
    stop = threading.Event()
    with _stop_on_signals(stop):  # from here a signal ends the spin loop, even during start-up
        return _init_and_spin(
            factories, args, stop, num_threads, on_started, duration_s, executor_kind, children
        )


def _init_and_spin(
    factories: Sequence[NodeFactory],
    args: Sequence[str] | None,
    stop: threading.Event,
    num_threads: int | None,
    on_started: Callable[[list[Any]], None] | None,
    duration_s: float | None,
    executor_kind: str,
    children: Sequence[Any] = (),
) -> int:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import (
        Executor,
        ExternalShutdownException,
        MultiThreadedExecutor,
        SingleThreadedExecutor,
    )
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import try_shutdown

    context = Context()
    # rclpy's own handlers would shut the context down at once, before a last status can be
    # published; ours (``_stop_on_signals``) only end the spin loop
    rclpy.init(
        args=list(args) if args is not None else sys.argv,
        context=context,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    nodes: list[Any] = []
    executor: Executor | None = None
    code = 0
    try:
        try:
            for factory in factories:
                nodes.append(factory(context=context))
        except YieldpredError as exc:
            print(f"yieldpred: error: {exc}", file=sys.stderr)
            return 1
        # Single-threaded by default: measured with 200 vehicles at 10 Hz, rclpy's multi-threaded
        # executor made the perception and intention callbacks 3-4x slower (its threads fight
        # over the interpreter lock) and fell behind (p50 latency 3-4 s, frames lost), where
        # the single-threaded one kept up (p50 18 ms). Long work belongs in its own process
        # (`yieldpred run --isolate trajectory`), not in another thread.
        if executor_kind == "multi":
            executor = MultiThreadedExecutor(
                num_threads=num_threads or max(2, len(nodes) + 1), context=context
            )
        else:
            executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        freeze_startup_heap()
        if on_started is not None:
            on_started(nodes)
        deadline = None if duration_s is None else time.monotonic() + duration_s
        with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
            _spin_until(executor, context, stop, deadline)
        if context.ok():
            stop.set()  # a second signal now changes nothing
            _stop_children(children, executor, context)
            _announce_shutdown(nodes, executor, context)
    finally:
        for node in reversed(nodes):
            close = getattr(node, "close", None)
            if callable(close):
                try:
                    close()
                except Exception as exc:  # one node failing to close must not block the rest
                    print(f"yieldpred: warning: closing {node.get_name()}: {exc}", file=sys.stderr)
        if executor is not None:
            executor.shutdown(timeout_sec=2.0)
        for node in nodes:
            node.destroy_node()
        try_shutdown(context=context)
    return code


def node_main(factory: NodeFactory, argv: Sequence[str] | None = None) -> int:
    """Console-script body for one node (``ros2 run yieldpred_ros <node>``)."""

    def started(nodes: list[Any]) -> None:
        names = ", ".join(n.get_fully_qualified_name() for n in nodes)
        print(f"yieldpred: started {names}", file=sys.stderr, flush=True)

    return spin_nodes([factory], argv if argv is not None else sys.argv, on_started=started)
