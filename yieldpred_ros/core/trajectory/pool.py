"""A trajectory predictor whose solves run on several cores: one predictor per worker process.

``TrajectoryPredictor`` does all of a cycle's solves in one Python thread; at 200 vehicles that is
~0.4 s of one core, and the interpreter lock keeps a second thread from helping. ``PredictorPool``
has the same interface (``observe``, ``predict``, ``expire``, ``reset``, ``last_stats``) and
splits each cycle by lane: a follower's prediction uses its leader's, and leaders are in the
same lane (``core.association``), so a lane is predicted by one predictor, front to back, as
in a single one. Worker 0 is the calling process itself; the others are child processes (``python
-c``, connected by a socket pair) that each hold a ``TrajectoryPredictor`` built from the same
weights, map, config and uncertainty model.

What keeps the pool's predictions equal to one predictor's (``test_pool``):

* every worker observes every vehicle, so the lambda update's history (the vehicle's and its
  leader's) is the same everywhere;
* what ``predict`` keeps per vehicle (lambda, warm starts: ``VehicleMemory``) moves with the
  vehicle when its lane goes to another worker (a lane change, or a lane moved to balance load);
* observations, expiries and resets reach a worker in the order they were made (queued and sent
  with its next request);
* deferred lambda updates (``PredictorConfig.lambda_after_publish``) run in each worker after
  its reply, before it reads the next request, as one predictor runs them before its next cycle.

Differences that remain: the cycle budget (wall time) is per worker, and a worker that dies or
does not answer within ``reply_timeout_s`` is restarted; its vehicles get flagged
constant-velocity predictions that cycle ("pool worker ...") and start over (lambda 0.5, cold
solves), as do the lanes it held.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.geometry import IntersectionMap
from yieldpred_ros.core.red_light import RedLightParams
from yieldpred_ros.core.trajectory.predictor import (
    PredictorConfig,
    PredictorStats,
    TrajectoryPredictor,
    VehicleMemory,
)
from yieldpred_ros.core.trajectory.uncertainty import UncertaintyModel
from yieldpred_ros.core.trajectory.weights_file import TrajectoryWeights
from yieldpred_ros.core.types import ApproachState, IntentionEstimate, PredictedTrajectory

LaneKey = tuple[int, int, int, int]
"""(intersection, direction, movement, lane): the unit of work of one worker."""

START_TIMEOUT_S = 120.0
"""How long a new worker may take to import and compile (numba's first compile is ~20 s)."""
_FLUSH_OPS = 20
"""Queued operations sent to a worker without waiting for its next cycle (observations at 10 Hz
while no prediction is due)."""
_START_KEEP_OPS = 50
"""Queued operations a still-starting worker keeps (the rest are dropped): 5 s of observations
at 10 Hz, more than the history a prediction needs (the reference speed's 4 s window)."""
_REBALANCE = 1.3
"""A lane moves to the least loaded worker when the most loaded one has this times the mean."""


def lane_key(s: ApproachState) -> LaneKey:
    return (s.intersection_id, s.direction, s.movement, s.lane)


@dataclass(frozen=True)
class PoolSpec:
    """What every worker builds its predictor from."""

    weights: TrajectoryWeights
    map: IntersectionMap
    config: PredictorConfig
    uncertainty: UncertaintyModel | None
    stopping: RedLightParams | None = None


# -- the worker process ---------------------------------------------------------------------------


def _run_ops(pred: TrajectoryPredictor, ops: Sequence[tuple[Any, ...]]) -> list[Any]:
    out: list[Any] = []
    for op in ops:
        kind = op[0]
        if kind == "observe":
            pred.observe(op[1])
        elif kind == "expire":
            pred.expire(op[1])
        elif kind == "reset":
            pred.reset()
        elif kind == "give":
            pred.give_vehicles(op[1])
        elif kind == "take":
            out.append(pred.take_vehicles(op[1]))
        elif kind == "predict":
            trajs = pred.predict(op[1], op[2], op[3], op[4])
            out.append((trajs, pred.last_stats, pred.last_solve_ms))
        else:
            raise ValueError(f"unknown pool operation {kind!r}")
    return out


def worker_main(fd: int) -> None:
    """Body of a worker process: build the predictor, then serve requests until EOF or close.

    A request is (reply wanted, operations); the reply is ("ok", results) or ("error", text)."""
    # Ctrl-C reaches the whole process group: the parent decides when this worker stops (it
    # closes the connection, or sends "close"), so a last cycle during shutdown still gets served
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    conn = Connection(fd)
    try:
        spec: PoolSpec = conn.recv()
        pred = TrajectoryPredictor(spec.weights, spec.map, spec.config, spec.uncertainty, spec.stopping)
        conn.send(("ready", os.getpid()))
        while True:
            want_reply, ops = conn.recv()
            if ops == "close":
                return
            try:
                reply: tuple[str, Any] = ("ok", _run_ops(pred, ops))
            except Exception as exc:  # reported to the caller, who restarts this worker
                reply = ("error", f"{type(exc).__name__}: {exc}")
            if want_reply:
                conn.send(reply)
            # lambda updates deferred past the reply (PredictorConfig.lambda_after_publish) run
            # while the caller merges and publishes; the next request waits in the socket
            pred.finish_cycle()
    except (EOFError, OSError, KeyboardInterrupt):
        return


class _Remote:
    """One worker process and the operations queued for it."""

    def __init__(self, spec: PoolSpec) -> None:
        parent, child = socket.socketpair()
        code = f"from yieldpred_ros.core.trajectory.pool import worker_main; worker_main({child.fileno()})"
        env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
        self.proc = subprocess.Popen(
            [sys.executable, "-c", code], pass_fds=(child.fileno(),), env=env, stdin=subprocess.DEVNULL
        )
        child.close()
        self.conn = Connection(parent.detach())
        self.conn.send(spec)
        self.pending: list[tuple[Any, ...]] = []
        self.ready = False
        self.started_s = time.monotonic()

    def poll_ready(self, timeout_s: float = 0.0) -> bool:
        if not self.ready and self.proc.poll() is None and self.conn.poll(timeout_s):
            try:
                self.ready = self.conn.recv()[0] == "ready"
            except (EOFError, OSError):
                self.ready = False
        return self.ready

    def alive(self) -> bool:
        return self.proc.poll() is None

    def send(self, ops: list[tuple[Any, ...]], reply: bool = True) -> None:
        self.conn.send((reply, ops))

    def recv(self, timeout_s: float) -> tuple[str, Any]:
        if not self.conn.poll(timeout_s):
            return ("error", f"no answer within {timeout_s:g} s")
        try:
            out: tuple[str, Any] = self.conn.recv()
            return out
        except (EOFError, OSError) as exc:
            return ("error", f"connection lost ({type(exc).__name__})")

    def close(self, timeout_s: float = 5.0) -> None:
        with contextlib.suppress(OSError):
            self.conn.send((False, "close"))
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.conn.close()


class PredictorPool:
    """``TrajectoryPredictor``'s interface over ``workers`` predictors (this process + children)."""

    def __init__(
        self,
        weights: TrajectoryWeights,
        map: IntersectionMap,
        config: PredictorConfig | None = None,
        uncertainty: UncertaintyModel | None = None,
        stopping: RedLightParams | None = None,
        *,
        workers: int = 2,
        reply_timeout_s: float = 10.0,
    ) -> None:
        if workers < 1:
            raise ConfigError(
                f"a predictor pool needs at least one worker, not {workers} (parameter workers)"
            )
        self.config = config or PredictorConfig()
        self.map = map
        self._spec = PoolSpec(weights, map, self.config, uncertainty, stopping)
        self.local = TrajectoryPredictor(weights, map, self.config, uncertainty, stopping)
        self.reply_timeout_s = reply_timeout_s
        self._remotes: list[_Remote] = [_Remote(self._spec) for _ in range(workers - 1)]
        self._lane_worker: dict[LaneKey, int] = {}
        self._owner: dict[int, int] = {}  # vehicle -> worker holding its VehicleMemory
        self._seen: dict[int, float] = {}  # vehicle -> last stamp observed
        self.last_stats = PredictorStats()
        self.last_solve_ms = np.zeros(0)
        self.restarts = 0
        """Workers restarted so far (died or did not answer)."""
        self.last_problem: str | None = None
        """What went wrong with a worker in the last cycle (None: nothing)."""
        deadline = time.monotonic() + START_TIMEOUT_S
        for i, r in enumerate(self._remotes, start=1):
            if not r.poll_ready(max(0.0, deadline - time.monotonic())):
                self.close()
                raise ConfigError(
                    f"trajectory pool worker {i} did not start within {START_TIMEOUT_S:g} s "
                    "(parameter workers; 1 runs every solve in this process)"
                )

    def wait_ready(self, timeout_s: float) -> bool:
        """Wait until every worker process is up (a restarted one takes a second or two)."""
        deadline = time.monotonic() + timeout_s
        return all(r.poll_ready(max(0.0, deadline - time.monotonic())) for r in self._remotes)

    @property
    def workers(self) -> int:
        return 1 + len(self._remotes)

    # -- TrajectoryPredictor's interface --------------------------------------------------------

    def observe(self, states: Sequence[ApproachState]) -> None:
        self.local.observe(states)
        for s in states:
            self._seen[s.vehicle_id] = s.stamp_s
        self._queue(("observe", list(states)))

    def expire(self, now_s: float) -> None:
        self.local.expire(now_s)
        self._queue(("expire", now_s))
        limit = self.config.driver_lambda.expiry_s
        for vid in [v for v, t in self._seen.items() if now_s - t > limit]:
            self._seen.pop(vid, None)
            self._owner.pop(vid, None)

    def reset(self) -> None:
        self.local.reset()
        for r in self._remotes:
            r.pending = [("reset",)]
        self._owner.clear()
        self._seen.clear()

    def finish_cycle(self) -> None:
        """The calling process's deferred lambda updates (``PredictorConfig.lambda_after_publish``);
        each worker process runs its own right after replying."""
        self.local.finish_cycle()

    def close(self) -> None:
        """Stop the worker processes (the pool is unusable afterwards)."""
        for r in self._remotes:
            r.close()
        self._remotes = []

    def predict(
        self,
        states: Sequence[ApproachState],
        intentions: Mapping[int, IntentionEstimate],
        now_s: float,
        budget_s: float | None = None,
    ) -> list[PredictedTrajectory]:
        t0 = time.perf_counter()
        self.last_problem = None
        self._restart_dead()
        share = self._assign(states)
        self._move_memories(share)
        parts: list[list[ApproachState]] = [[] for _ in range(self.workers)]
        for s in states:
            parts[share[s.vehicle_id]].append(s)
        asked: dict[int, str | None] = {}  # worker -> why its request could not be sent
        for i, r in enumerate(self._remotes, start=1):
            if parts[i]:
                mine = {
                    s.vehicle_id: intentions[s.vehicle_id] for s in parts[i] if s.vehicle_id in intentions
                }
                try:
                    r.send([*self._flush(r), ("predict", parts[i], mine, now_s, budget_s)])
                    asked[i] = None
                except OSError as exc:
                    asked[i] = f"send failed ({type(exc).__name__})"
        out = self.local.predict(parts[0], intentions, now_s, budget_s) if parts[0] else []
        stats = [self.local.last_stats] if parts[0] else []
        solve_ms = [self.local.last_solve_ms] if parts[0] else []
        t_wait = time.perf_counter()
        for i, unsent in asked.items():
            r = self._remotes[i - 1]
            reply: tuple[str, Any] = ("error", unsent) if unsent else r.recv(self.reply_timeout_s)
            kind, value = reply
            if kind == "ok":
                trajs, st, ms = value[-1]
                out.extend(trajs)
                stats.append(st)
                solve_ms.append(ms)
                continue
            self._lost(i, f"pool worker {i}: {value}")
            fb = self.local.fallback_all(parts[i], intentions, now_s, f"pool worker {i} failed: {value}")
            out.extend(fb)
            stats.append(PredictorStats(n_vehicles=len(parts[i]), n_fallbacks=len(fb)))
        self.last_solve_ms = np.concatenate(solve_ms) if solve_ms else np.zeros(0)
        self.last_stats = _merge(
            stats, self.last_solve_ms, (time.perf_counter() - t0) * 1e3, (time.perf_counter() - t_wait) * 1e3
        )
        return out

    # -- internals ------------------------------------------------------------------------------

    def _queue(self, op: tuple[Any, ...]) -> None:
        for r in self._remotes:
            r.pending.append(op)
            if len(r.pending) < _FLUSH_OPS:
                continue
            if r.ready:
                with contextlib.suppress(OSError):  # it died: the next predict restarts it
                    r.send(self._flush(r), reply=False)
            elif len(r.pending) > _START_KEEP_OPS:  # still starting: the last history's worth
                del r.pending[: len(r.pending) - _START_KEEP_OPS]

    @staticmethod
    def _flush(r: _Remote) -> list[tuple[Any, ...]]:
        ops, r.pending = r.pending, []
        return ops

    def _available(self) -> list[int]:
        return [0] + [i for i, r in enumerate(self._remotes, start=1) if r.ready]

    def _assign(self, states: Sequence[ApproachState]) -> dict[int, int]:
        """vehicle -> worker for this cycle: lanes stay where they were; a new lane goes to the
        least loaded worker, and one lane moves per cycle while the load is uneven."""
        avail = self._available()
        lanes: dict[LaneKey, list[int]] = {}
        for s in states:
            lanes.setdefault(lane_key(s), []).append(s.vehicle_id)
        load = dict.fromkeys(avail, 0)
        new: list[LaneKey] = []
        for key, ids in lanes.items():
            w = self._lane_worker.get(key)
            if w in load:
                load[w] += len(ids)
            else:
                new.append(key)
        for key in sorted(new, key=lambda k: -len(lanes[k])):
            w = min(avail, key=lambda i: (load[i], -i))  # ties: a child first (this one publishes)
            self._lane_worker[key] = w
            load[w] += len(lanes[key])
        if len(avail) > 1 and states:
            hi = max(avail, key=lambda i: load[i])
            lo = min(avail, key=lambda i: (load[i], -i))
            if load[hi] > _REBALANCE * len(states) / len(avail):
                movable = [k for k in lanes if self._lane_worker[k] == hi]
                # the lane that best evens the two out, if moving it lowers the maximum
                best = min(movable, key=lambda k: abs(load[hi] - load[lo] - 2 * len(lanes[k])))
                if max(load[hi] - len(lanes[best]), load[lo] + len(lanes[best])) < load[hi]:
                    self._lane_worker[best] = lo
        return {vid: self._lane_worker[key] for key, ids in lanes.items() for vid in ids}

    def _move_memories(self, share: Mapping[int, int]) -> None:
        """Hand each vehicle's ``VehicleMemory`` to the worker that predicts it this cycle."""
        moves: dict[int, list[int]] = {}  # from worker -> vehicles
        for vid, w in share.items():
            old = self._owner.get(vid)
            if old is not None and old != w:
                moves.setdefault(old, []).append(vid)
            self._owner[vid] = w
        if not moves:
            return
        taken: dict[int, VehicleMemory] = {}
        for src, ids in moves.items():
            if src == 0:
                taken.update(self.local.take_vehicles(ids))
                continue
            r = self._remotes[src - 1]
            if not r.ready:
                continue  # its memory died with it
            try:
                r.send([*self._flush(r), ("take", ids)])
                kind, value = r.recv(self.reply_timeout_s)
            except OSError as exc:
                kind, value = "error", f"send failed ({type(exc).__name__})"
            if kind == "ok":
                taken.update(value[-1])
            else:
                self._lost(src, f"pool worker {src}: {value}")
        gifts: dict[int, dict[int, VehicleMemory]] = {}
        for vid, mem in taken.items():
            gifts.setdefault(share[vid], {})[vid] = mem
        for dst, mems in gifts.items():
            if dst == 0:
                self.local.give_vehicles(mems)
            else:
                self._remotes[dst - 1].pending.append(("give", mems))

    def _lost(self, i: int, why: str) -> None:
        """Worker i failed: kill it, start a new one (ready in a later cycle), forget its lanes."""
        r = self._remotes[i - 1]
        r.proc.kill()
        r.proc.wait()
        r.conn.close()
        self._remotes[i - 1] = _Remote(self._spec)
        self.restarts += 1
        self.last_problem = why
        self._lane_worker = {k: w for k, w in self._lane_worker.items() if w != i}
        self._owner = {v: w for v, w in self._owner.items() if w != i}

    def _restart_dead(self) -> None:
        for i, r in enumerate(self._remotes, start=1):
            if r.ready and not r.alive():
                self._lost(i, f"pool worker {i} exited (code {r.proc.returncode})")
            elif not r.ready:
                r.poll_ready()
                if not r.ready and time.monotonic() - r.started_s > START_TIMEOUT_S:
                    self._lost(i, f"pool worker {i} did not start within {START_TIMEOUT_S:g} s")


def _merge(
    stats: Iterable[PredictorStats], solve_ms: np.ndarray, cycle_ms: float, wait_ms: float = math.nan
) -> PredictorStats:
    """One cycle's stats over the workers: counts summed, phase times the slowest worker's."""
    st = list(stats)

    def slowest(name: str) -> float:
        vals = [getattr(s, name) for s in st if math.isfinite(getattr(s, name))]
        return max(vals) if vals else math.nan

    return PredictorStats(
        n_vehicles=sum(s.n_vehicles for s in st),
        n_solves=sum(s.n_solves for s in st),
        n_fallbacks=sum(s.n_fallbacks for s in st),
        n_lambda_updates=sum(s.n_lambda_updates for s in st),
        n_lambda_deferred=sum(s.n_lambda_deferred for s in st),
        n_closed_form=sum(s.n_closed_form for s in st),
        solve_ms_median=float(np.median(solve_ms)) if len(solve_ms) else math.nan,
        solve_ms_max=float(np.max(solve_ms)) if len(solve_ms) else math.nan,
        cycle_ms=cycle_ms,
        loop_ms=slowest("loop_ms"),
        lambda_ms=slowest("lambda_ms"),
        uncertainty_ms=slowest("uncertainty_ms"),
        pool_wait_ms=wait_ms,
    )
