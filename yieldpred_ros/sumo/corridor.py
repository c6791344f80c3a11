"""A Lankershim-like signalised corridor in Eclipse SUMO that writes NGSIM-shaped data.

Why: the NGSIM Lankershim set is 30 minutes and 361 yellow-light trajectories; a seeded
microsimulation of a similar corridor gives as much comparable data as needed, in exactly the
same files (``trajectories.csv``, ``signals.csv``, ``map.yaml``), so the converter and
everything downstream run unchanged on simulated and on real data.

Corridor design (defaults; see :class:`CorridorLayout`, :class:`DemandConfig`)
----------------------------------------------------------------------------------
Geometry
    A 600 m (1969 ft) arterial running south-north along Local_Y (x = 0 is the centre line,
    northbound lanes east of it), three 3.6 m (12 ft) through lanes per direction, 35 mph.
    Four signalised intersections at y = 125, 245, 370, 480 m (Int_ID 1..4 south to north),
    spacing 110-125 m like Lankershim's; each has a two-way cross street, 150 m per arm, 30 mph,
    one lane per direction (two at intersection 2). Left turns are permissive from the
    leftmost lane (no bays), rights from the rightmost. Section_ID 1..5 numbers the arterial
    links south to north (1 = south entry to intersection 1 ... 5 = intersection 4 to north end).
    Stop bars are the ends of SUMO's incoming lanes (junction radius 8 m), so the arterial stop
    bars sit 11.6 m from the intersection centre, the cross-street ones 18.8 m.
Signals
    Fixed-time two-phase plans, common 90 s cycle, offsets 0/4/1/6 s, arterial green
    49/47/52/49 s; yellow 3.6/3.2/4.0/3.5 s and all-red 1.5/1.0/2.0/1.2 s at intersections 1-4
    (both phases). Lefts are permissive during their phase's green.
Demand
    Poisson arrivals, 1250 veh/h per direction at each arterial end (``--demand-vph``) and
    250/350/200/250 veh/h per direction on the cross streets. An arterial vehicle turns left
    with 3 % and right with 4 % probability at each intersection; a cross-street vehicle turns
    onto the arterial with 15 % each way. 93 % cars, 5 % trucks (8-14 m), 2 % motorcycles.
Drivers (every vehicle has its own vType, parameters uniform within each range)
    ========== ===== ============ ============ ========= ========= =========== ================
    class      share speedFactor  decel m/s^2  tau s     sigma     afterYellow red runners
    ========== ===== ============ ============ ========= ========= =========== ================
    cautious   30 %  N(0.95,0.07) 3.4-4.6      1.3-1.9   0.3-0.5   0           none
    normal     50 %  N(1.02,0.08) 2.7-3.9      1.0-1.4   0.4-0.6   0-1.2 s     none
    aggressive 20 %  N(1.10,0.08) 2.5-3.3      0.7-1.1   0.5-0.7   0.8-2.2 s   50 %, 0.2-1.0 s
    ========== ===== ============ ============ ========= ========= =========== ================
    Acceleration is the vehicle class's (cars 2.2-3.0 m/s^2) scaled by 0.75-0.95 / 0.9-1.1 /
    1.05-1.3. SUMO decides at yellow: stop if the line can be reached braking at ``decel``
    (floor ``--tls.yellow.min-decel`` 2.5 m/s^2) unless still within jmDriveAfterYellowTime of
    the onset; red runners (jmDriveAfterRedTime >= 0) always go and may enter just after red.
    Cautious drivers therefore stop where they could have made it, aggressive ones go where
    they cannot quite make it -- a kinematic rule alone cannot predict them all.
Output
    Positions are the front-bumper centre (SUMO's vehicle position), Local frame in feet with
    the origin at the south end of the centre line; Global = Local + (6451000, 1873000) ft.
    Frame 1 is the first recorded step after a warm-up (default 180 s), Global_Time
    1118846980000 ms + 100 ms per frame. Zones: 1 south end, 2 north end of the arterial,
    10*k+1 / 10*k+2 west / east end of intersection k's cross street. ``drivers.csv``: each
    vehicle's driver class and SUMO parameters, and whether it is one of the red runners
    (``demand.DRIVER_COLUMNS``), for analysis only: which warnings a hidden attribute decides.

Yellow-light episodes (same definition as the dataset module): a vehicle on an arterial
through approach whose front bumper is 0-100 m upstream of the stop bar when that approach's
through signal turns yellow; STOP if at the end of the yellow it is more than 2 m before the
bar, PASS otherwise. :func:`count_yellow_episodes` counts them here for the summary/tuning.
"""

from __future__ import annotations

import itertools
import os
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from yieldpred_ros.core.errors import ConfigError, SimulationError
from yieldpred_ros.core.types import Direction, Movement
from yieldpred_ros.sumo.demand import DemandConfig, plan_demand, write_drivers, write_routes
from yieldpred_ros.sumo.network import (
    CorridorLayout,
    CorridorNetwork,
    build_network,
    other_layout,
    sumo_binary,
)
from yieldpred_ros.sumo.output import (
    TRACKER_NOISE,
    SignalChange,
    TrajectoryTable,
    add_tracker_noise,
    map_document,
    read_fcd,
    read_signal_changes,
    write_map,
    write_signals,
    write_trajectories,
)

OUTPUT_FILES = ("trajectories.csv", "signals.csv", "map.yaml", "trajectories_truth.csv", "drivers.csv")
#: With tracker noise, trajectories.csv is what the tracker reports and this the clean truth.
TRUTH_FILE = "trajectories_truth.csv"


@dataclass(frozen=True)
class SimulationConfig:
    """How SUMO is run (the corridor itself is in ``layout`` and ``demand``)."""

    layout: CorridorLayout = field(default_factory=CorridorLayout)
    """Geometry and signal timing."""
    demand: DemandConfig = field(default_factory=DemandConfig)
    """Volumes and driver/vehicle populations."""
    warmup_s: float = 180.0
    """Simulated time before recording starts, so the corridor is already loaded [s]."""
    step_length_s: float = 0.1
    """SUMO step = NGSIM frame period [s]."""
    yellow_min_decel_mps2: float = 2.5
    """--tls.yellow.min-decel: floor of the deceleration a driver accepts to stop for yellow."""
    ignore_junction_blocker_s: float = 20.0
    """--ignore-junction-blocker: keeps permissive lefts from gridlocking a box [s]."""
    time_to_teleport_s: float = 120.0
    """--time-to-teleport: last resort against deadlocks [s]."""


def corridor_config(name: str) -> SimulationConfig:
    """``yieldpred simulate --corridor``: ``lankershim`` (the default, what the shipped models are
    trained on) or ``other`` (``network.other_layout``: other geometry and signal timing,
    about the same volume per lane), to evaluate a model on a corridor it has never seen."""
    if name == "lankershim":
        return SimulationConfig()
    if name == "other":
        demand = DemandConfig(arterial_vph=850.0, cross_vph=(200.0, 250.0, 350.0, 200.0, 250.0))
        return SimulationConfig(layout=other_layout(), demand=demand)
    raise ConfigError(f"--corridor: {name!r} is not 'lankershim' or 'other'")


CORRIDOR_NAMES = ("lankershim", "other")


@dataclass(frozen=True)
class EpisodeStats:
    """Yellow-light episodes and how the paper's naive predictor does on them."""

    yellow_onsets: int
    """Arterial through-movement yellow onsets (NB and SB, all intersections) recorded."""
    episodes: int
    """Vehicles 0-100 m upstream of the stop bar at an onset."""
    stops: int
    """Episodes labelled STOP (more than 2 m before the bar at the end of the yellow)."""
    naive_point_accuracy: float
    """Share of yellow-time points (10 Hz) where the naive pass/stop rule matches the label."""
    naive_episode_accuracy: float
    """Share of episodes where the naive rule at the onset matches the label."""

    @property
    def passes(self) -> int:
        return self.episodes - self.stops

    @property
    def stop_share(self) -> float:
        return self.stops / self.episodes if self.episodes else float("nan")


@dataclass(frozen=True)
class SimulationSummary:
    """What one ``simulate_corridor`` run produced."""

    out_dir: Path
    minutes: float
    seed: int
    vehicles: int
    rows: int
    yellow_onsets: int
    episodes: int
    stops: int
    passes: int
    naive_point_accuracy: float
    naive_episode_accuracy: float
    emergency_stops: int
    """SUMO warnings of emergency braking/stops (unphysical decelerations) during the run."""
    teleports: int
    wall_time_s: float
    tracker_noise: str = "none"
    """The tracker-noise profile and what it did (counts are of the clean truth above)."""

    @property
    def stop_share(self) -> float:
        return self.stops / self.episodes if self.episodes else float("nan")

    def describe(self) -> str:
        return (
            f"{self.out_dir}: {self.minutes:g} min, seed {self.seed}: {self.vehicles} vehicles, "
            f"{self.rows} rows, {self.yellow_onsets} arterial yellow onsets, {self.episodes} yellow "
            f"episodes ({self.stops} stop / {self.passes} pass, stop share {self.stop_share:.0%}), "
            f"naive predictor accuracy {self.naive_point_accuracy:.1%} of points / "
            f"{self.naive_episode_accuracy:.1%} of episodes, {self.emergency_stops} emergency "
            f"brakings, {self.teleports} teleports, {self.wall_time_s:.1f} s wall time"
            + ("" if self.tracker_noise == "none" else f"; tracker noise {self.tracker_noise}")
        )


def _naive_reach_m(speed: np.ndarray, remaining_s: np.ndarray, accel: float, v_max: float) -> np.ndarray:
    """Distance covered in ``remaining_s`` accelerating at ``accel`` up to ``v_max``."""
    v = np.asarray(speed, dtype=np.float64)
    t1 = np.clip((v_max - v) / accel, 0.0, remaining_s)
    return v * t1 + 0.5 * accel * t1**2 + np.maximum(v, v_max) * (remaining_s - t1)


def count_yellow_episodes(
    table: TrajectoryTable,
    changes: list[SignalChange],
    network: CorridorNetwork,
    begin_s: float,
    *,
    zone_m: float = 100.0,
    stop_margin_m: float = 2.0,
    naive_accel_mps2: float = 2.0,
    naive_speed_cap: float = 1.2,
) -> EpisodeStats:
    """Yellow-light episodes by the dataset module's definition, plus the naive baseline."""
    layout = network.layout
    v_max = naive_speed_cap * layout.speed_limit_mps
    bars = {(b.intersection_id, b.direction): b for b in network.stop_bars}
    by_frame = np.argsort(table.frame, kind="stable")
    sorted_frames = table.frame[by_frame]
    onsets = stops = episodes = 0
    point_hits = point_total = episode_hits = 0
    for d in (Direction.NB, Direction.SB):
        along = 1.0 if d == Direction.NB else -1.0
        for k in range(1, layout.intersection_count + 1):
            bar_s = bars[(k, int(d))].left_xy[1] * along
            section = k if d == Direction.NB else k + 1
            key = (k, int(d), int(Movement.THROUGH))
            seq = [c for c in changes if (c.intersection_id, c.direction, c.movement) == key]
            for a, b in itertools.pairwise(seq):
                if a.state != "Y" or b.state != "R" or a.time_s <= begin_s:
                    continue
                onsets += 1
                f_y = round((a.time_s - begin_s) * 10.0) + 1
                f_r = round((b.time_s - begin_s) * 10.0) + 1
                lo, hi = np.searchsorted(sorted_frames, [f_y, f_y + 1])
                rows = by_frame[lo:hi]
                dist = table.y_m[rows] * along - bar_s
                on = (
                    (table.direction[rows] == d)
                    & (table.cross_street[rows] == 0)
                    & (table.int_id[rows] == 0)
                    & (table.section_id[rows] == section)
                    & (table.movement[rows] == Movement.THROUGH)
                    & (dist >= -zone_m)
                    & (dist < 0.0)
                )
                vids = table.vehicle_id[rows[on]]
                if vids.size == 0:
                    continue
                end_rows = table.row_of(vids, np.full(vids.size, f_r))
                end_dist = np.where(end_rows >= 0, table.y_m[end_rows] * along - bar_s, np.inf)
                label_stop = end_dist < -stop_margin_m
                episodes += int(vids.size)
                stops += int(label_stop.sum())
                for f in range(f_y, f_r):
                    r = table.row_of(vids, np.full(vids.size, f))
                    ok = r >= 0
                    dist_f = table.y_m[r[ok]] * along - bar_s
                    remaining = np.full(int(ok.sum()), (f_r - f) * 0.1)
                    reach = _naive_reach_m(table.speed_mps[r[ok]], remaining, naive_accel_mps2, v_max)
                    predict_pass = (dist_f >= 0.0) | (reach >= -dist_f)
                    hits = predict_pass != label_stop[ok]
                    point_hits += int(hits.sum())
                    point_total += int(ok.sum())
                    if f == f_y:
                        episode_hits += int(hits.sum())
    return EpisodeStats(
        yellow_onsets=onsets,
        episodes=episodes,
        stops=stops,
        naive_point_accuracy=point_hits / point_total if point_total else float("nan"),
        naive_episode_accuracy=episode_hits / episodes if episodes else float("nan"),
    )


_STEP = re.compile(rb"Step #(\d+(?:\.\d+)?)")


def _run_sumo(cmd: list[str], end_s: float, log: Path, progress: bool) -> None:
    """Run SUMO to ``end_s`` as a plain child process (no TraCI: SUMO's TraCI server listens on
    every network interface, and nothing here needs to steer the simulation); the progress bar
    follows SUMO's own step log on stdout; stderr -> ``log``."""
    from yieldpred_ros.core.progress import progress_bar

    t = 0.0
    with (
        log.open("w") as err,
        progress_bar(total=round(end_s), unit="sim s", desc="sumo", disable=not progress, leave=False) as bar,
    ):
        proc = subprocess.Popen([*cmd, "--step-log.period", "100"], stdout=subprocess.PIPE, stderr=err)
        assert proc.stdout is not None
        tail = b""
        for block in iter(lambda: proc.stdout.read1(4096), b""):  # type: ignore[union-attr,attr-defined]
            steps = _STEP.findall(tail + block)
            tail = block[-64:]
            if steps:
                t = float(steps[-1])
                bar.update(max(0, min(round(end_s), round(t)) - bar.n))
        code = proc.wait()
    if code != 0:
        text = log.read_text(errors="replace").strip()[-1500:] if log.exists() else ""
        raise SimulationError(f"SUMO stopped at t = {t:.1f} s with exit code {code}; SUMO said: {text}")


def _count_log(log: Path) -> tuple[int, int]:
    if not log.exists():
        return 0, 0
    text = log.read_text(errors="replace")
    return text.count("performs emergency"), text.count("Teleporting vehicle")


def _install(tmp: Path, out_dir: Path, overwrite: bool) -> None:
    """Move the finished files into ``out_dir`` with one rename, so no half output remains."""
    if out_dir.exists():
        existing = [f for f in OUTPUT_FILES if (out_dir / f).exists()]
        if existing and not overwrite:
            raise ConfigError(f"--out {out_dir}: already holds {', '.join(existing)} (use --force)")
        old = out_dir.with_name(f".{out_dir.name}.old-{os.getpid()}")
        out_dir.rename(old)
        tmp.rename(out_dir)
        for f in old.iterdir():
            if f.name not in OUTPUT_FILES and not (out_dir / f.name).exists():
                f.rename(out_dir / f.name)
        shutil.rmtree(old)
    else:
        tmp.rename(out_dir)


def simulate_corridor(
    out_dir: Path,
    minutes: float = 30.0,
    seed: int = 1,
    config: SimulationConfig | None = None,
    *,
    overwrite: bool = False,
    progress: bool = False,
    keep_sumo_files: Path | None = None,
    tracker_noise: str = "none",
) -> SimulationSummary:
    """Simulate ``minutes`` of recorded traffic and write the three NGSIM-shaped files.

    Example::

        summary = simulate_corridor(Path("out/sim"), minutes=3, seed=7)
        print(summary.describe())
    """
    started = time.monotonic()
    cfg = config or SimulationConfig()
    if tracker_noise not in TRACKER_NOISE:
        raise ConfigError(f"--tracker-noise {tracker_noise!r}: expected one of {', '.join(TRACKER_NOISE)}")
    if not minutes > 0 or not np.isfinite(minutes):
        raise ConfigError(f"--minutes must be a positive number of simulated minutes, got {minutes}")
    if minutes > 24 * 60:
        raise ConfigError(f"--minutes {minutes:g}: more than a day of traffic is not supported")
    if seed < 0 or seed >= 2**31:
        raise ConfigError(f"--seed must be in [0, 2**31), got {seed}")
    if cfg.demand.arterial_vph <= 0 or cfg.demand.arterial_vph > 2500:
        raise ConfigError(
            f"--demand-vph must be in (0, 2500] vehicles/hour per direction, got {cfg.demand.arterial_vph:g}"
        )
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"--out {out_dir}: exists and is not a directory")
    if not overwrite and out_dir.is_dir() and any((out_dir / f).exists() for f in OUTPUT_FILES):
        raise ConfigError(f"--out {out_dir}: already holds simulation output (use --force)")
    out_dir.parent.mkdir(parents=True, exist_ok=True)

    begin_s = cfg.warmup_s
    end_s = cfg.warmup_s + 60.0 * minutes
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.tmp-", dir=out_dir.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; the output is meant to be shared
    work = Path(tempfile.mkdtemp(prefix="yieldpred-sumo-"))
    try:
        network = build_network(cfg.layout, work)
        rng = np.random.default_rng(seed)
        planned = plan_demand(cfg.layout, cfg.demand, 0.0, end_s, rng)
        routes = work / "corridor.rou.xml"
        drivers = write_routes(planned, cfg.demand, rng, routes)
        tls_log = work / "tls_switches.xml"
        events = work / "events.add.xml"
        events.write_text(
            "<additional>"
            + "".join(
                f'<timedEvent type="SaveTLSSwitchStates" source="{tl}" dest="{tls_log}"/>'
                for tl in sorted(network.link_groups)
            )
            + "</additional>\n"
        )
        fcd = work / "fcd.csv"
        log = work / "sumo.log"
        cmd = [
            sumo_binary("sumo"),
            "--net-file",
            str(network.net_file),
            "--route-files",
            str(routes),
            "--additional-files",
            f"{network.tls_file},{events}",
            "--step-length",
            f"{cfg.step_length_s}",
            "--begin",
            "0",
            "--end",
            f"{end_s}",
            "--seed",
            str(seed),
            "--fcd-output",
            str(fcd),
            "--fcd-output.acceleration",
            "true",
            "--fcd-output.attributes",
            "x,y,speed,pos,lane,acceleration",
            "--device.fcd.begin",
            f"{begin_s}",
            "--tls.yellow.min-decel",
            f"{cfg.yellow_min_decel_mps2}",
            "--ignore-junction-blocker",
            f"{cfg.ignore_junction_blocker_s}",
            "--time-to-teleport",
            f"{cfg.time_to_teleport_s}",
            "--collision.action",
            "warn",
            "--duration-log.disable",
            "true",
        ]
        _run_sumo(cmd, end_s, log, progress)
        table = read_fcd(fcd, network, planned, begin_s)
        changes = read_signal_changes(tls_log, network, begin_s, end_s)
        stats = count_yellow_episodes(table, changes, network, begin_s)
        noise = TRACKER_NOISE[tracker_noise]
        noisy = None
        if noise is None:
            write_trajectories(table, planned, tmp / "trajectories.csv")
        else:  # the tracker's view as input, the clean trajectories kept as ground truth
            noisy = add_tracker_noise(table, noise, np.random.default_rng([seed, 0x7E]))
            write_trajectories(noisy.table, planned, tmp / "trajectories.csv", noisy.source_id)
            write_trajectories(table, planned, tmp / TRUTH_FILE)
        write_signals(changes, begin_s, tmp / "signals.csv")
        write_map(map_document(network), tmp / "map.yaml")
        write_drivers(drivers, tmp / "drivers.csv")
        emergency, teleports = _count_log(log)
        if keep_sumo_files is not None:
            shutil.copytree(work, keep_sumo_files, dirs_exist_ok=True)
        _install(tmp, out_dir, overwrite)
    finally:
        shutil.rmtree(work, ignore_errors=True)
        shutil.rmtree(tmp, ignore_errors=True)
    return SimulationSummary(
        out_dir=out_dir,
        minutes=minutes,
        seed=seed,
        vehicles=int(np.unique(table.vehicle_id).size),
        rows=len(table),
        yellow_onsets=stats.yellow_onsets,
        episodes=stats.episodes,
        stops=stats.stops,
        passes=stats.passes,
        naive_point_accuracy=stats.naive_point_accuracy,
        naive_episode_accuracy=stats.naive_episode_accuracy,
        emergency_stops=emergency,
        teleports=teleports,
        wall_time_s=time.monotonic() - started,
        tracker_noise="none" if noisy is None else f"{tracker_noise}: {noisy.describe()}",
    )
